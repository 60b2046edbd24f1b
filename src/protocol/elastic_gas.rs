//! An undamped elastic gas: frictionless Hertz spheres at random non-overlapping positions with
//! random velocities, integrated by velocity Verlet without damping. The total energy (kinetic
//! plus Hertz elastic) is conserved by the equations of motion, so its relative change measures the
//! integrator alone. Velocity Verlet's error per collision scales as dt^2.5 (the force's second
//! derivative is singular at contact onset): about 4e-7 of the pair's energy at t_c/400.

use crate::dynamics::{relax::find_blowup, verlet_step, Damping};
use crate::io::Packing;
use crate::material::Material;
use crate::measure::{kinetic_energy, normal_elastic_energy};
use crate::physics::Hertz;
use crate::space::Cell;
use crate::system::{Contacts, System};
use anyhow::anyhow;
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};

/// What to run.
#[derive(Debug, Clone, Copy)]
pub struct GasSettings {
    /// Number of grains (half of each of the paper's radii).
    pub n: usize,
    /// Packing fraction.
    pub phi: f64,
    /// Initial speed of every grain, m/s (random directions, zero total momentum).
    pub speed: f64,
    /// Time step as the Hertz contact time at an approach speed of four times `speed` (two small
    /// grains, the shortest contact) divided by this.
    pub steps_per_contact: f64,
    /// Steps to run.
    pub steps: u64,
    /// Seed of positions and velocities.
    pub seed: u64,
}

/// How the energy behaved.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GasRun {
    /// Time step, s.
    pub dt: f64,
    /// The contact time it was derived from, s.
    pub t_contact: f64,
    /// Steps run.
    pub steps: u64,
    /// Pairs that came into contact (collisions).
    pub collisions: u64,
    /// Largest |E(t) - E0| / E0 over the checks (every 100 steps).
    pub max_drift: f64,
    /// |E_end - E0| / E0.
    pub final_drift: f64,
}

/// Hertz contact time of a head-on collision at approach speed `v`:
/// t_c = 2.868 (m*^2 / (R* E*^2 v))^(1/5).
pub fn hertz_contact_time(m_star: f64, r_star: f64, e_star: f64, v: f64) -> f64 {
    2.868 * (m_star * m_star / (r_star * e_star * e_star * v)).powf(0.2)
}

/// Random non-overlapping positions (rejection, O(N^2): for small gases).
fn place(s: &GasSettings, radii: [f64; 2], rng: &mut impl Rng) -> anyhow::Result<Packing> {
    let radius: Vec<f64> = (0..s.n).map(|i| radii[i % 2]).collect();
    let vs: f64 = radius
        .iter()
        .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3))
        .sum();
    let l = (vs / s.phi).cbrt();
    let cell = Cell::orthorhombic([l, l, l])?;
    let mut pos: Vec<Vector3<f64>> = Vec::with_capacity(s.n);
    for (i, &ri) in radius.iter().enumerate() {
        let mut tries = 0;
        loop {
            let x = Vector3::new(rng.gen::<f64>(), rng.gen::<f64>(), rng.gen::<f64>()) * l;
            let free = pos
                .iter()
                .zip(&radius)
                .all(|(y, rj)| cell.min_image(&(x - y)).norm() > ri + rj);
            if free {
                pos.push(x);
                break;
            }
            tries += 1;
            if tries > 100_000 {
                return Err(anyhow!("could not place grain {i} at phi {}", s.phi));
            }
        }
    }
    Ok(Packing {
        ids: (1..=s.n as u64).collect(),
        pos,
        radius,
        cell,
        meta: serde_json::Map::new(),
    })
}

/// Touching pairs (sorted) from the current pair forces.
fn touching(sys: &System, c: &Contacts<Hertz>, out: &mut Vec<(u32, u32)>) {
    out.clear();
    for (p, f) in sys.nl.pairs.iter().zip(c.pair_forces()) {
        if f.norm_squared() > 0.0 {
            out.push((p.i, p.j()));
        }
    }
    out.sort_unstable();
}

/// Run the gas on one worker thread (a few hundred pairs: threads would only add overhead).
pub fn run_gas(s: &GasSettings, m: &Material) -> anyhow::Result<GasRun> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    pool.install(|| run_gas_here(s, m))
}

fn run_gas_here(s: &GasSettings, m: &Material) -> anyhow::Result<GasRun> {
    let radii = crate::material::PAPER_RADII;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(s.seed);
    let p = place(s, radii, &mut rng)?;
    let mut sys = System::from_packing(&p, m, 0.2 * radii[0].max(radii[1]));
    for v in sys.vel.iter_mut() {
        let dir = loop {
            let d = Vector3::new(
                rng.gen::<f64>() - 0.5,
                rng.gen::<f64>() - 0.5,
                rng.gen::<f64>() - 0.5,
            );
            let n = d.norm();
            if n > 0.05 && n < 0.5 {
                break d / n;
            }
        };
        *v = dir * s.speed;
    }
    let total_mass: f64 = sys.mass.iter().sum();
    let momentum: Vector3<f64> = sys.vel.iter().zip(&sys.mass).map(|(v, mi)| v * *mi).sum();
    let drift_v = momentum / total_mass;
    sys.vel.iter_mut().for_each(|v| *v -= drift_v);
    let r_small = radii[0].min(radii[1]);
    let m_small = m.density * 4.0 / 3.0 * std::f64::consts::PI * r_small.powi(3);
    let t_contact = hertz_contact_time(0.5 * m_small, 0.5 * r_small, m.e_star(), 4.0 * s.speed);
    let dt = t_contact / s.steps_per_contact;
    let mut c = Contacts::new(Hertz::from_material(m));
    sys.compute_forces(&mut c, dt, false);
    let energy = |sys: &System, c: &Contacts<Hertz>| {
        kinetic_energy(sys, false) + normal_elastic_energy(sys, c).0
    };
    let e0 = energy(&sys, &c);
    let (mut before, mut now) = (Vec::new(), Vec::new());
    touching(&sys, &c, &mut before);
    let (mut collisions, mut max_drift) = (0u64, 0.0f64);
    for step in 1..=s.steps {
        verlet_step(&mut sys, &mut c, dt, Damping::None);
        touching(&sys, &c, &mut now);
        collisions += now
            .iter()
            .filter(|p| before.binary_search(p).is_err())
            .count() as u64;
        std::mem::swap(&mut before, &mut now);
        if step % 100 == 0 || step == s.steps {
            if let Some(b) = find_blowup(&sys, step) {
                return Err(b.into());
            }
            max_drift = max_drift.max((energy(&sys, &c) / e0 - 1.0).abs());
        }
    }
    Ok(GasRun {
        dt,
        t_contact,
        steps: s.steps,
        collisions,
        max_drift,
        final_drift: (energy(&sys, &c) / e0 - 1.0).abs(),
    })
}
