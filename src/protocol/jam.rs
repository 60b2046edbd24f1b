//! Quick jammed packings for tests and examples: spheres at random positions in a cubic periodic
//! cell at a packing fraction above jamming, relaxed frictionless by FIRE at fixed cell. (The
//! paper's servo protocol is `prepare`; this is the shortcut the engine tests use.)

use crate::dynamics::{relax, Control, RelaxMethod, RelaxOutcome, RelaxSettings};
use crate::io::Packing;
use crate::material::Material;
use crate::measure::{self, frictionless_dt_crit};
use crate::physics::{ContactLaw, Law, WithLaw};
use crate::space::Cell;
use crate::system::{Contacts, System};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};

/// `n` grains (alternating the two radii) at uniformly random positions in a cube sized for packing
/// fraction `phi`. Seeded: the same seed gives the same bits.
pub fn random_packing(n: usize, phi: f64, seed: u64, radii: [f64; 2]) -> Packing {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let radius: Vec<f64> = (0..n).map(|i| radii[i % 2]).collect();
    let vs: f64 = radius
        .iter()
        .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3))
        .sum();
    let l = (vs / phi).cbrt();
    let pos = (0..n)
        .map(|_| {
            Vector3::new(
                rng.gen::<f64>() * l,
                rng.gen::<f64>() * l,
                rng.gen::<f64>() * l,
            )
        })
        .collect();
    let mut meta = serde_json::Map::new();
    meta.insert(
        "generator".into(),
        format!("crossdem random_packing n={n} phi={phi} seed={seed}").into(),
    );
    Packing {
        ids: (1..=n as u64).collect(),
        pos,
        radius,
        cell: Cell::orthorhombic([l, l, l]).expect("positive edge"),
        meta,
    }
}

/// Relax a packing frictionless by FIRE at fixed cell until the imbalance ratio is below `tol`.
pub fn relax_frictionless(
    p: &Packing,
    m: &Material,
    tol: f64,
    max_steps: u64,
) -> anyhow::Result<(Packing, RelaxOutcome)> {
    relax_frictionless_law(p, m, &Law::HertzMindlin, tol, max_steps)
}

/// [`relax_frictionless`] under the normal part of `law` (Hertz or Hooke): a packing at rest
/// under that law.
pub fn relax_frictionless_law(
    p: &Packing,
    m: &Material,
    law: &Law,
    tol: f64,
    max_steps: u64,
) -> anyhow::Result<(Packing, RelaxOutcome)> {
    crate::parallel::in_pool(|| {
        law.with_normal(
            m,
            Relaxed {
                p,
                m,
                tol,
                max_steps,
            },
        )
    })
}

struct Relaxed<'a> {
    p: &'a Packing,
    m: &'a Material,
    tol: f64,
    max_steps: u64,
}

impl WithLaw for Relaxed<'_> {
    type Out = anyhow::Result<(Packing, RelaxOutcome)>;
    fn run<L: ContactLaw + Copy + 'static>(self, law: L) -> Self::Out {
        relax_here(self.p, self.m, law, self.tol, self.max_steps)
    }
}

fn relax_here<L: ContactLaw + Copy>(
    p: &Packing,
    m: &Material,
    law: L,
    tol: f64,
    max_steps: u64,
) -> anyhow::Result<(Packing, RelaxOutcome)> {
    let mut sys = System::from_packing(p, m, 0.1 * p.max_radius());
    let mut c = Contacts::new(law);
    let mut total = RelaxOutcome {
        steps: 0,
        residual: f64::INFINITY,
        converged: false,
    };
    // The step shrinks as overlaps relax away from a random start: re-derive it in rounds.
    while total.steps < max_steps {
        sys.compute_forces(&mut c, 0.0, false);
        let dt = 0.5 * frictionless_dt_crit(&sys, &c);
        if !dt.is_finite() {
            return Err(anyhow::anyhow!(
                "no contacts left: the packing fraction is below jamming"
            ));
        }
        let s = RelaxSettings {
            method: RelaxMethod::Fire,
            tol,
            max_steps: (max_steps - total.steps).min(20_000),
            dt,
            fire_dt_max: crate::dynamics::fire::FIRE_DT_MAX,
            check_every: 10,
        };
        let out = relax(&mut sys, &mut c, &s, |_| Control::Go)?;
        total = RelaxOutcome {
            steps: total.steps + out.steps,
            residual: out.residual,
            converged: out.converged,
        };
        if out.converged {
            break;
        }
    }
    sys.vel.iter_mut().for_each(|v| v.fill(0.0));
    let mut meta = p.meta.clone();
    let snap = measure::snapshot(&sys, &c);
    meta.insert("pressure".into(), snap.pressure.into());
    meta.insert("imbalance".into(), snap.imbalance.into());
    meta.insert("z".into(), snap.z.into());
    Ok((sys.to_packing(meta), total))
}
