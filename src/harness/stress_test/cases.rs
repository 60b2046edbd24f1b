//! The cases of the stress test, each a function of the work folder returning its verdict and the
//! accuracy reached. Packings are prepared by the paper's protocol (`prepare`, FIRE method) in
//! the work folder, so a second run reuses them.

use super::dynamics::{list_after_motion, undamped_run};
use super::{peak_memory_mib, Outcome, StressOptions, Verdict};
use crate::compare::ModuliResult;
use crate::harness::paper::{label, mu_iso};
use crate::io::Packing;
use crate::material::Material;
use crate::measure::survey::survey;
use crate::physics::timestep::check_step;
use crate::progress::{silent, Reporter};
use crate::protocol::elastic_gas::{run_gas, GasSettings};
use crate::protocol::jam::{random_packing, relax_frictionless};
use crate::protocol::moduli::{run_moduli, ModuliSettings, RelaxChoice, TestKind};
use crate::protocol::prepare::{prepare, Method, PrepareJob, PrepareSettings};
use crate::protocol::strain_search::{contact_events, run_moduli_auto_strain};
use crate::spec::TestSpec;
use anyhow::Context;
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use serde_json::Map;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// A case: its name and what it runs in the work folder.
pub type Case = Box<dyn FnOnce(&Path) -> anyhow::Result<Outcome>>;

/// Grains of the quick cases.
const N_QUICK: usize = 250;

/// The cases, in table order; the long ones only with `o.long`.
pub fn list(o: &StressOptions) -> Vec<(String, Case)> {
    let mut v: Vec<(String, Case)> = vec![
        (
            "near_jamming_1kPa".into(),
            Box::new(|w| moduli_case(w, 1e3)),
        ),
        (
            "near_jamming_10kPa".into(),
            Box::new(|w| moduli_case(w, 1e4)),
        ),
        ("high_pressure_100MPa".into(), Box::new(high_pressure)),
    ];
    for f in [0.5, 0.9, 1.1, 2.0] {
        v.push((
            format!("dt_{f}x_critical"),
            Box::new(move |w| time_step(w, f)),
        ));
    }
    v.push(("dt_20x_forced_blowup".into(), Box::new(blowup_guard)));
    v.push(("alpha_0_shear_modulus".into(), Box::new(alpha_zero)));
    v.push((
        "size_ratio_1_to_3".into(),
        Box::new(|_| sizes(Sizes::Ratio3)),
    ));
    v.push((
        "polydisperse_uniform".into(),
        Box::new(|_| sizes(Sizes::Uniform)),
    ));
    v.push(("contacts_change_strain_auto".into(), Box::new(strain_auto)));
    v.push((
        "elastic_gas_1e6_steps".into(),
        Box::new(|_| elastic_gas(1_000_000)),
    ));
    if o.long {
        let progress = o.progress.clone();
        v.push((
            "n_1e5_prepare_and_moduli".into(),
            Box::new(move |w| large(w, &progress)),
        ));
    }
    v
}

/// A static frictionless packing of `n` grains at `pressure`, prepared (or reused) in `work`,
/// with the wall time its stages took (as recorded when they ran), s.
pub fn prepared(work: &Path, n: usize, pressure: f64) -> anyhow::Result<(Packing, PathBuf, f64)> {
    prepared_with(work, n, pressure, &silent(), PrepareSettings::default())
}

/// `prepared` with other preparation settings, reporting to `progress` (the FIRE stage reports
/// a line per scaling step).
pub fn prepared_with(
    work: &Path,
    n: usize,
    pressure: f64,
    progress: &Reporter,
    settings: PrepareSettings,
) -> anyhow::Result<(Packing, PathBuf, f64)> {
    let dir = work.join(format!("n{n}_p{}", label(pressure)));
    let mut job = PrepareJob::paper(n, pressure, 1, Method::Fire, dir);
    job.settings = settings;
    job.progress = progress.clone();
    let done = prepare(&job)?.context("preparation stopped early")?;
    let wall = done.stages.iter().map(|s| s.wall_s).sum();
    Ok((done.packing, done.path, wall))
}

/// Moduli settings for a packing: the shared spec (automatic strain), auto relaxation, linearity.
pub fn settings(p: &Packing, alpha: f64, tol: f64) -> ModuliSettings {
    let mut spec = TestSpec::for_packing(p, Material::default(), alpha, 0.3, None);
    spec.tol = tol;
    ModuliSettings {
        spec,
        relax: RelaxChoice::Auto,
        linearity: true,
        record: None,
        progress: silent(),
    }
}

/// Worst of a per-test extension over the three tests (0 when absent).
fn worst(r: &ModuliResult, key: &str) -> f64 {
    [&r.tests.uniaxial, &r.tests.pure_shear, &r.tests.biaxial]
        .iter()
        .filter_map(|t| t.as_ref())
        .filter_map(|t| t.extra.get(key).and_then(|v| v.as_f64()))
        .fold(0.0, f64::max)
}

/// Relaxed K and isotropic mu, and the worst residual, linearity and +e/-e asymmetry.
struct Summary {
    k: f64,
    mu: f64,
    residual: f64,
    linearity: f64,
    direction: f64,
    converged: bool,
}

fn summary(r: &ModuliResult) -> Summary {
    let m = &r.moduli.relaxed;
    let get = |v: Option<f64>| v.unwrap_or(f64::NAN);
    let tests = [&r.tests.uniaxial, &r.tests.pure_shear, &r.tests.biaxial];
    Summary {
        k: get(m.k),
        mu: mu_iso(get(m.mu_pure_shear), get(m.mu_biaxial)),
        residual: tests
            .iter()
            .filter_map(|t| t.as_ref())
            .map(|t| t.residual)
            .fold(0.0, f64::max),
        linearity: worst(r, "linearity_relaxed"),
        direction: worst(r, "direction_relaxed"),
        converged: tests.iter().all(|t| {
            t.as_ref()
                .and_then(|t| t.extra.get("converged"))
                .and_then(|v| v.as_bool())
                .unwrap_or(false)
        }),
    }
}

/// Relative accuracy bound a moduli case must reach: linearity and +e/-e asymmetry below 1e-2.
const MODULI_ACCURACY: f64 = 1e-2;

fn judge_moduli(s: &Summary, tol: f64) -> Verdict {
    if !(s.k.is_finite() && s.mu.is_finite() && s.k > 0.0 && s.mu > 0.0) {
        Verdict::Fail(format!(
            "moduli not positive and finite: K {:e}, mu {:e}",
            s.k, s.mu
        ))
    } else if !s.converged {
        Verdict::Fail(format!(
            "relaxation stopped at residual {:.1e} > tol {tol:e}",
            s.residual
        ))
    } else if s.linearity.max(s.direction) > MODULI_ACCURACY {
        Verdict::Fail(format!(
            "linearity {:.1e} or +e/-e asymmetry {:.1e} above {MODULI_ACCURACY:e}",
            s.linearity, s.direction
        ))
    } else {
        Verdict::Pass
    }
}

/// Prepare at `pressure`, then the moduli with the automatic strain search.
fn moduli_case(work: &Path, pressure: f64) -> anyhow::Result<Outcome> {
    let (p, path, prep_s) = prepared(work, N_QUICK, pressure)?;
    let sv = survey(&p, &Material::default(), 1.0);
    let s = settings(&p, 1.0, 1e-8);
    let (run, search) = run_moduli_auto_strain(&p, &path, &s)?;
    let sm = summary(&run.result);
    let acc =
        format!(
        "p {:.3e} Pa, delta/d {:.1e}; K {:.3e} Pa, mu {:.3e} Pa; linearity {:.1e}, +e/-e {:.1e}, \
         residual {:.1e}; strain {:.2e} ({} halvings, {}); prepare {prep_s:.1} s",
        run.result.pressure,
        sv.mean_overlap_ratio,
        sm.k,
        sm.mu,
        sm.linearity,
        sm.direction,
        sm.residual,
        search.chosen,
        search.tried.len() - 1,
        if search.clean { "no contact changed" } else { "contacts still change" },
    );
    Ok((judge_moduli(&sm, s.spec.tol), acc))
}

/// 100 MPa: the moduli, plus the cell list against brute force after a large strain.
fn high_pressure(work: &Path) -> anyhow::Result<Outcome> {
    let (verdict, acc) = moduli_case(work, 1e8)?;
    let (p, _, _) = prepared(work, N_QUICK, 1e8)?;
    let eps = TestKind::PureShear.strain(1e-3);
    let lc = list_after_motion(&p, &Material::default(), &eps, 20_000);
    let list_ok = lc.mismatched == 0 && lc.force_error < 1e-9;
    let acc = format!(
        "{acc}; list vs brute force after 1e-3 shear: {} / {} contacts, {} mismatched, force error \
         {:.1e}, {} rebuilds",
        lc.list_contacts, lc.brute_contacts, lc.mismatched, lc.force_error, lc.builds
    );
    let verdict = match verdict {
        Verdict::Pass if !list_ok => {
            Verdict::Fail("the cell list disagrees with the brute-force search".into())
        }
        v => v,
    };
    Ok((verdict, acc))
}

/// Undamped dynamics at `factor` times the stable limit: refused above 1 (the forced run's
/// outcome is reported), energy bounded below it.
fn time_step(work: &Path, factor: f64) -> anyhow::Result<Outcome> {
    let (p, _, _) = prepared(work, N_QUICK, 1e4)?;
    let run = undamped_run(&p, &Material::default(), factor, 20_000);
    let refusal = check_step(factor * run.dt_crit, run.dt_crit).err();
    let what = if refusal.is_some() {
        "forced run"
    } else {
        "run"
    };
    let outcome = match &run.blowup {
        Some(b) => format!("{what}: {b}"),
        None => format!(
            "{what}: {} undamped steps, max |dE|/E {:.1e}",
            run.steps, run.max_energy_error
        ),
    };
    let acc = format!("dt_crit {:.3e} s; {outcome}", run.dt_crit);
    if let Some(reason) = refusal {
        return Ok((Verdict::Refused(reason.to_string()), acc));
    }
    let verdict = match &run.blowup {
        Some(b) => Verdict::Fail(b.clone()),
        None if run.max_energy_error > 1e-3 => Verdict::Fail(format!(
            "energy error {:.1e} above 1e-3 below the stable limit",
            run.max_energy_error
        )),
        None => Verdict::Pass,
    };
    Ok((verdict, acc))
}

/// Far above the limit, forced: the guard must stop the run within the budget, naming the step
/// and the grain.
fn blowup_guard(work: &Path) -> anyhow::Result<Outcome> {
    let (p, _, _) = prepared(work, N_QUICK, 1e4)?;
    let run = undamped_run(&p, &Material::default(), 20.0, 2_000);
    Ok(match run.blowup {
        Some(b) if b.contains("grain id") && run.steps <= 2_000 => (Verdict::Pass, b),
        Some(b) => (
            Verdict::Fail(format!("guard message lacks the grain: {b}")),
            b,
        ),
        None => (
            Verdict::Fail("no blow-up detected at 20x the stable limit".into()),
            format!("max |dE|/E {:.1e}", run.max_energy_error),
        ),
    })
}

/// One shear test's relaxed modulus and its uncertainty (strain size, direction, residual), Pa.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShearUncertainty {
    /// mu of the test at the strain chosen, tol 1e-8.
    pub mu: f64,
    /// |mu(2e) - mu(e)|.
    pub strain: f64,
    /// |mu+ - mu-| / 2 over the one-sided moduli.
    pub direction: f64,
    /// |mu(tol 1e-8) - mu(tol 1e-10)|.
    pub residual: f64,
}

impl ShearUncertainty {
    /// The three terms added in quadrature.
    pub fn total(&self) -> f64 {
        (self.strain.powi(2) + self.direction.powi(2) + self.residual.powi(2)).sqrt()
    }
}

/// The relaxed pure-shear and biaxial moduli at alpha = 0 with their uncertainties, from a run at
/// tol 1e-8 (strain search on) and a rerun at the same strain at tol 1e-10; also the result.
pub fn alpha_zero_moduli(
    p: &Packing,
    path: &Path,
) -> anyhow::Result<([ShearUncertainty; 2], ModuliResult)> {
    let s = settings(p, 0.0, 1e-8);
    let (run, search) = run_moduli_auto_strain(p, path, &s)?;
    let mut tight = s.clone();
    tight.spec.tol = 1e-10;
    tight.spec.strain = search.chosen;
    let run2 = run_moduli(p, path, &tight)?;
    let r = &run.result;
    let one = |t: &Option<crate::compare::TestResult>, mu: Option<f64>, mu2: Option<f64>| {
        let ext = |k: &str| {
            t.as_ref()
                .and_then(|t| t.extra.get(k))
                .and_then(|v| v.as_f64())
                .unwrap_or(f64::NAN)
        };
        let mu = mu.unwrap_or(f64::NAN);
        ShearUncertainty {
            mu,
            strain: ext("linearity_relaxed") * mu.abs(),
            direction: ext("direction_relaxed") * mu.abs(),
            residual: (mu - mu2.unwrap_or(f64::NAN)).abs(),
        }
    };
    let (m, m2) = (&r.moduli.relaxed, &run2.result.moduli.relaxed);
    Ok((
        [
            one(&r.tests.pure_shear, m.mu_pure_shear, m2.mu_pure_shear),
            one(&r.tests.biaxial, m.mu_biaxial, m2.mu_biaxial),
        ],
        run.result,
    ))
}

/// alpha = 0 near isostaticity: mu with its uncertainty from the strain size (e against 2e), the
/// direction (+e against -e) and the residual (tol 1e-8 against 1e-10).
fn alpha_zero(work: &Path) -> anyhow::Result<Outcome> {
    let (p, path, _) = prepared(work, N_QUICK, 1e4)?;
    let ([ps, b], r) = alpha_zero_moduli(&p, &path)?;
    let mu = mu_iso(ps.mu, b.mu);
    let u = mu_iso(ps.total(), b.total());
    let mu_aff = mu_iso(
        r.moduli.affine.mu_pure_shear.unwrap_or(f64::NAN),
        r.moduli.affine.mu_biaxial.unwrap_or(f64::NAN),
    );
    let term = |x: &ShearUncertainty| {
        format!(
            "{:.3e} +- {:.1e} (strain {:.1e}, direction {:.1e}, residual {:.1e})",
            x.mu,
            x.total(),
            x.strain,
            x.direction,
            x.residual
        )
    };
    let acc = format!(
        "mu {mu:.3e} +- {u:.1e} Pa = affine x {:.1e}; mu_ps {}; mu_b {}; strain {:.2e}",
        mu / mu_aff,
        term(&ps),
        term(&b),
        r.strain
    );
    let verdict = if !(mu.is_finite() && u.is_finite()) {
        Verdict::Fail("non-finite shear modulus".into())
    } else if !summary(&r).converged {
        Verdict::Fail("relaxation did not converge".into())
    } else if u >= 0.5 * mu.abs() {
        Verdict::Fail(format!(
            "mu not resolved: uncertainty {u:.1e} Pa is half of it or more"
        ))
    } else {
        Verdict::Pass
    };
    Ok((verdict, acc))
}

/// The two size distributions.
#[derive(Debug, Clone, Copy)]
pub enum Sizes {
    /// Half the grains 0.05 mm, half 0.15 mm.
    Ratio3,
    /// Radii uniform in [0.05, 0.15] mm.
    Uniform,
}

/// `n` grains with radii of `sizes` at uniformly random positions at packing fraction `phi`.
pub fn sized_packing(sizes: Sizes, n: usize, phi: f64, seed: u64) -> Packing {
    let base = random_packing(n, phi, seed, [1.5e-4, 0.5e-4]);
    let radius: Vec<f64> = match sizes {
        Sizes::Ratio3 => return base,
        Sizes::Uniform => {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed + 1000);
            (0..n).map(|_| rng.gen_range(0.5e-4..1.5e-4)).collect()
        }
    };
    let vs: f64 = radius
        .iter()
        .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3))
        .sum();
    let l = (vs / phi).cbrt();
    let scale = l / base.cell.matrix()[(0, 0)];
    Packing {
        pos: base
            .pos
            .iter()
            .map(|x| x * scale)
            .collect::<Vec<Vector3<f64>>>(),
        radius,
        cell: crate::space::Cell::orthorhombic([l, l, l]).expect("positive edge"),
        meta: Map::new(),
        ids: base.ids,
    }
}

/// A wide size distribution: jam it by FIRE, check the cell list against brute force after a
/// strain and a relaxation, and run the moduli.
fn sizes(sizes: Sizes) -> anyhow::Result<Outcome> {
    let m = Material::default();
    let start = sized_packing(sizes, 400, 0.68, 3);
    let (p, out) = relax_frictionless(&start, &m, 1e-8, 400_000)?;
    let eps = TestKind::Uniaxial.strain(1e-2);
    let lc = list_after_motion(&p, &m, &eps, 20_000);
    let mut s = settings(&p, 1.0, 1e-8);
    s.linearity = false;
    let run = run_moduli(&p, Path::new("<in memory>"), &s)?;
    let sm = summary(&run.result);
    let acc = format!(
        "jammed at p {:.3e} Pa (residual {:.1e}); list vs brute force: {} / {} contacts, {} \
         mismatched, force error {:.1e}, {} rebuilds after 1e-2 strain; K {:.3e} Pa, mu {:.3e} Pa",
        run.result.pressure,
        out.residual,
        lc.list_contacts,
        lc.brute_contacts,
        lc.mismatched,
        lc.force_error,
        lc.builds,
        sm.k,
        sm.mu
    );
    let verdict = if lc.mismatched > 0 || lc.force_error > 1e-9 {
        Verdict::Fail("the cell list disagrees with the brute-force search".into())
    } else if !out.converged || !sm.converged {
        Verdict::Fail("relaxation did not converge".into())
    } else if !(sm.k > 0.0 && sm.mu > 0.0) {
        Verdict::Fail("moduli not positive".into())
    } else {
        Verdict::Pass
    };
    Ok((verdict, acc))
}

/// Contacts that change: at 1000 times the automatic strain they are counted; the automatic
/// strain search must end at a strain where none does.
fn strain_auto(work: &Path) -> anyhow::Result<Outcome> {
    let (p, path, _) = prepared(work, N_QUICK, 1e4)?;
    let mut big = settings(&p, 1.0, 1e-8);
    big.linearity = false;
    big.spec.strain *= 1000.0;
    let events_big = contact_events(&run_moduli(&p, &path, &big)?.result);
    let (_, search) = run_moduli_auto_strain(&p, &path, &settings(&p, 1.0, 1e-8))?;
    let tried: Vec<String> = search
        .tried
        .iter()
        .map(|(e, n)| format!("{e:.2e}: {n}"))
        .collect();
    let acc = format!(
        "{events_big} contact events at strain {:.2e}; auto search (strain: events) {}",
        big.spec.strain,
        tried.join(", ")
    );
    let verdict = if events_big == 0 {
        Verdict::Fail("no contact changed at 1000x the automatic strain: nothing was tested".into())
    } else if !search.clean {
        Verdict::Fail("contacts still change at the floor strain".into())
    } else {
        Verdict::Pass
    };
    Ok((verdict, acc))
}

/// The undamped elastic gas: relative energy drift below 1e-6 over `steps`, with enough
/// collisions for the figure to mean something.
pub fn elastic_gas(steps: u64) -> anyhow::Result<Outcome> {
    let s = GasSettings {
        n: 64,
        phi: 0.2,
        speed: 1.0,
        steps_per_contact: 400.0,
        steps,
        seed: 2,
    };
    let g = run_gas(&s, &Material::default())?;
    let acc = format!(
        "N {}, {} steps at dt = t_c/{} = {:.2e} s, {} collisions; max |dE|/E {:.1e}, final {:.1e}",
        s.n, g.steps, s.steps_per_contact, g.dt, g.collisions, g.max_drift, g.final_drift
    );
    let verdict = if g.max_drift >= 1e-6 {
        Verdict::Fail(format!("energy drift {:.1e} >= 1e-6", g.max_drift))
    } else if g.collisions < 100 {
        Verdict::Fail(format!(
            "only {} collisions: not a test of the integrator",
            g.collisions
        ))
    } else {
        Verdict::Pass
    };
    Ok((verdict, acc))
}

/// N = 10^5 at 1 MPa: preparation and moduli wall time and peak memory.
fn large(work: &Path, progress: &Reporter) -> anyhow::Result<Outcome> {
    // compressions across jamming that grow threefold, not twofold, land deeper past it, where
    // FIRE finds a static state sooner at N = 10^5 (docs/hard_cases.md, "The long case")
    let prep = PrepareSettings {
        unjam_growth: 3.0,
        ..PrepareSettings::default()
    };
    let (p, path, prep_s) = prepared_with(work, 100_000, 1e6, progress, prep)?;
    let t0 = Instant::now();
    let mut s = settings(&p, 1.0, 1e-8);
    s.linearity = false;
    let run = run_moduli(&p, &path, &s)?;
    let sm = summary(&run.result);
    let mem = peak_memory_mib().map_or("unknown".to_string(), |m| format!("{m:.0} MiB"));
    let acc = format!(
        "prepare {prep_s:.0} s, moduli {:.0} s on {} threads, peak memory {mem}; K {:.3e} Pa, \
         mu {:.3e} Pa, residual {:.1e}",
        t0.elapsed().as_secs_f64(),
        rayon::current_num_threads(),
        sm.k,
        sm.mu,
        sm.residual
    );
    let verdict = if sm.converged && sm.k > 0.0 && sm.mu > 0.0 {
        Verdict::Pass
    } else {
        Verdict::Fail("moduli did not converge to positive values".into())
    };
    Ok((verdict, acc))
}
