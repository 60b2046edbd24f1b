//! The moduli tests of the paper on a static packing: friction restored with tangential springs
//! at zero force; uniaxial, pure-shear and biaxial strain, each as an affine step (which loads the
//! tangential springs with the affine contact displacement) and a relaxation at fixed cell; central
//! differences over +e and -e, and the same at 2e for the linearity error.
//!
//! Strain is a tensor strain, compression positive (F = I - eps). Stress is the symmetric
//! Love-Weber stress, compression positive, with current volume and branch vectors.

use crate::compare::verdict::record_verdict;
use crate::compare::{Moduli, ModuliResult, TestResult, Tests, SCHEMA};
use crate::dynamics::fire::{FIRE_DT_MAX, FIRE_DT_MAX_FRICTIONAL};
use crate::dynamics::watch::Watch;
use crate::dynamics::{relax, Control, Damping, RelaxMethod, RelaxSettings};
use crate::io::Packing;
use crate::measure::{self, rows, symmetric};
use crate::physics::{ContactLaw, FullRadiusArm, WithLaw};
use crate::progress::Reporter;
use crate::spec::{Fault, TestSpec};
use crate::system::{Contacts, System};
use nalgebra::Matrix3;
use rayon::prelude::*;
use serde_json::{json, Map, Value};
use std::path::Path;
use std::time::Instant;

/// FIRE's largest step as a multiple of the base step `spec.dt`: [`FIRE_DT_MAX`] without
/// friction, [`FIRE_DT_MAX_FRICTIONAL`] x the stable limit with it (never below the base step).
pub fn fire_dt_max(frictional: bool, spec: &TestSpec) -> f64 {
    if frictional {
        (FIRE_DT_MAX_FRICTIONAL * spec.dt_crit / spec.dt).max(1.0)
    } else {
        FIRE_DT_MAX
    }
}

pub use crate::spec::TestKind;

/// How to relax after the affine step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RelaxChoice {
    /// The fastest that converges for the scene: FIRE for a frictionless law (damped dynamics
    /// needs 10^5 steps near jamming), Cundall local damping 0.7 with friction (FIRE stalls on
    /// some frictional packings: its restarts fight the path-dependent tangential springs).
    Auto,
    /// Damped velocity Verlet with the given damping.
    Damped(Damping),
    /// FIRE.
    Fire,
    /// No dynamics: the exact linear response from the stiffness matrix (`crate::linear`).
    Exact,
}

impl RelaxChoice {
    /// The dynamical method used for a law with (`frictional`) or without friction; `None` for
    /// the exact linear solve.
    pub fn resolve(&self, frictional: bool) -> Option<RelaxMethod> {
        match self {
            RelaxChoice::Auto if frictional => {
                Some(RelaxMethod::Damped(Damping::Local { coefficient: 0.7 }))
            }
            RelaxChoice::Auto | RelaxChoice::Fire => Some(RelaxMethod::Fire),
            RelaxChoice::Damped(d) => Some(RelaxMethod::Damped(*d)),
            RelaxChoice::Exact => None,
        }
    }
}

/// What to run.
#[derive(Debug, Clone)]
pub struct ModuliSettings {
    /// Law, strain, time step and stopping rule shared with the reference codes.
    pub spec: TestSpec,
    /// Relaxation method.
    pub relax: RelaxChoice,
    /// Also run +-2e for the linearity error.
    pub linearity: bool,
    /// Record the stress during the relaxation of this test at +e (the paper's Fig. 4b).
    pub record: Option<TestKind>,
    /// Where the probes report how many have finished.
    pub progress: Reporter,
}

impl ModuliSettings {
    /// The tests of `spec` relaxed by `relax`: no linearity runs, no recorded relaxation,
    /// reporting nothing.
    pub fn new(spec: TestSpec, relax: RelaxChoice) -> Self {
        ModuliSettings {
            spec,
            relax,
            linearity: false,
            record: None,
            progress: crate::progress::silent(),
        }
    }
}

/// One point of a recorded relaxation: step, time (s) and the symmetric stress (Pa).
#[derive(Debug, Clone, Copy)]
pub struct SeriesPoint {
    /// Step.
    pub step: u64,
    /// Nominal time since the affine step: steps x the base time step, s (FIRE varies its step).
    pub time: f64,
    /// Symmetric stress, Pa, compression positive.
    pub stress: [[f64; 3]; 3],
}

/// A finished moduli run.
#[derive(Debug, Clone)]
pub struct ModuliRun {
    /// The result in the schema.
    pub result: ModuliResult,
    /// The recorded relaxation, if asked for.
    pub series: Vec<SeriesPoint>,
    /// Runs that did not reach the tolerance: (test, amplitude, steps, residual).
    pub unconverged: Vec<Unconverged>,
}

/// One strained copy of the reference state: the affine and relaxed stress and how it went.
#[derive(Debug, Clone)]
struct Probe {
    affine: Matrix3<f64>,
    relaxed: Matrix3<f64>,
    initial_imbalance: f64,
    steps: u64,
    residual: f64,
    converged: bool,
    drift: Option<String>,
    opened: usize,
    closed: usize,
    sliding: usize,
    wall_s: f64,
    series: Vec<SeriesPoint>,
}

/// Run the three tests on a packing.
pub fn run_moduli(
    packing: &Packing,
    packing_path: &Path,
    s: &ModuliSettings,
) -> anyhow::Result<ModuliRun> {
    crate::parallel::in_pool(|| run_moduli_here(packing, packing_path, s))
}

fn run_moduli_here(
    packing: &Packing,
    packing_path: &Path,
    s: &ModuliSettings,
) -> anyhow::Result<ModuliRun> {
    // alpha = 0 has no tangential force: the law's frictionless form, no history, no rotations.
    let (spec, run) = (
        &s.spec,
        Moduli3 {
            packing,
            packing_path,
            s,
        },
    );
    spec.law
        .with(&spec.material, spec.alpha, spec.friction, run)
}

/// [`run_with_law`] with the concrete law of the spec.
struct Moduli3<'a> {
    packing: &'a Packing,
    packing_path: &'a Path,
    s: &'a ModuliSettings,
}

impl WithLaw for Moduli3<'_> {
    type Out = anyhow::Result<ModuliRun>;
    fn run<L: ContactLaw + Copy + 'static>(self, law: L) -> Self::Out {
        let (p, path, s) = (self.packing, self.packing_path, self.s);
        // the planted fault `--plant lever-arm`: the same law with the lever arm r (only the
        // dynamics use it; the exact solve has its own lever arms, r - delta/2)
        match s.spec.fault {
            Some(Fault::LeverArm) if L::FRICTIONAL => run_with_law(FullRadiusArm(law), p, path, s),
            _ => run_with_law(law, p, path, s),
        }
    }
}

fn run_with_law<L: ContactLaw + Copy>(
    law: L,
    packing: &Packing,
    packing_path: &Path,
    s: &ModuliSettings,
) -> anyhow::Result<ModuliRun> {
    let Some(method) = s.relax.resolve(L::FRICTIONAL) else {
        let mut run = crate::protocol::exact::run_exact(law, packing, packing_path, s)?;
        record_verdict(&mut run.result, true, Vec::new());
        return Ok(run);
    };
    let start = Instant::now();
    let spec = &s.spec;
    let (base, c0) = reference_state(packing, spec, law);
    let snap = measure::snapshot(&base, &c0);
    let base_pairs = measure::contact_pairs(&base, &c0);
    let e = spec.strain;
    let amps: Vec<f64> = if s.linearity {
        vec![e, 2.0 * e]
    } else {
        vec![e]
    };
    let mut jobs = Vec::new();
    for t in TestKind::ALL {
        for &a in &amps {
            for sign in [1.0, -1.0] {
                jobs.push((t, a, sign));
            }
        }
    }
    let (reference_relaxed, probes_ok) = run_probes(&base, law, &base_pairs, &jobs, s, method)?;
    let mut tests = Tests {
        uniaxial: None,
        pure_shear: None,
        biaxial: None,
    };
    let mut unconverged = Vec::new();
    let mut drifts = Vec::new();
    let mut series = Vec::new();
    let done = Done {
        jobs: &jobs,
        probes: &probes_ok,
    };
    for t in TestKind::ALL {
        let tr = test_result(
            t,
            s,
            &done,
            &symmetric(&snap.stress),
            &reference_relaxed,
            (&mut unconverged, &mut drifts, &mut series),
        );
        match t {
            TestKind::Uniaxial => tests.uniaxial = Some(tr),
            TestKind::PureShear => tests.pure_shear = Some(tr),
            TestKind::Biaxial => tests.biaxial = Some(tr),
        }
    }
    let mut extra = Map::new();
    extra.insert("tol".into(), json!(spec.tol));
    extra.insert("dt".into(), json!(spec.dt));
    extra.insert("dt_crit".into(), json!(spec.dt_crit));
    let mut result = crossdem_result::<L>(
        (packing, packing_path),
        spec,
        &snap,
        tests,
        method.name(),
        extra,
        start.elapsed().as_secs_f64(),
    );
    record_verdict(&mut result, unconverged.is_empty(), drifts);
    Ok(ModuliRun {
        result,
        series,
        unconverged,
    })
}

/// A run that did not reach its tolerance: test, signed strain, steps, residual.
pub type Unconverged = (String, f64, u64, f64);

/// One probe of the tests.
type Job = (TestKind, f64, f64);

/// Run every job (test, amplitude, sign) in parallel beside the reference relaxed at zero strain;
/// returns that reference's relaxed stress and the probes in job order.
fn run_probes<L: ContactLaw + Copy>(
    base: &System,
    law: L,
    base_pairs: &[(usize, usize)],
    jobs: &[Job],
    s: &ModuliSettings,
    method: RelaxMethod,
) -> anyhow::Result<(Matrix3<f64>, Vec<Probe>)> {
    let spec = &s.spec;
    let e = spec.strain;
    s.progress.start("moduli", Some(jobs.len() as u64), "runs");
    // the reference relaxed at zero strain: a leftover imbalance of the packing relaxes in every
    // run alike, which the central differences cancel but the one-sided ones (the direction
    // measure) do not, unless they start from this state's stress
    let (reference, probes): (anyhow::Result<Probe>, Vec<anyhow::Result<Probe>>) = rayon::join(
        || {
            probe(
                base,
                law,
                base_pairs,
                &Matrix3::zeros(),
                spec,
                method,
                false,
            )
        },
        || {
            jobs.par_iter()
                .map(|&(t, a, sign)| {
                    let record = s.record == Some(t) && a == e && sign > 0.0;
                    let p = probe(
                        base,
                        law,
                        base_pairs,
                        &t.strain(a * sign),
                        spec,
                        method,
                        record,
                    );
                    s.progress.inc(1);
                    p
                })
                .collect()
        },
    );
    s.progress.finish();
    let mut probes_ok = Vec::with_capacity(probes.len());
    for p in probes {
        probes_ok.push(p?);
    }
    Ok((reference?.relaxed, probes_ok))
}

/// The finished probes, looked up by job.
struct Done<'a> {
    jobs: &'a [Job],
    probes: &'a [Probe],
}

impl Done<'_> {
    fn find(&self, t: TestKind, a: f64, sign: f64) -> &Probe {
        let k = self
            .jobs
            .iter()
            .position(|j| j.0 == t && j.1 == a && j.2 == sign)
            .expect("every job ran");
        &self.probes[k]
    }
}

/// One test's central differences and extras from its probes; its unconverged runs, drifts and
/// recorded series go to `out`.
fn test_result(
    t: TestKind,
    s: &ModuliSettings,
    done: &Done,
    base_stress: &Matrix3<f64>,
    reference_relaxed: &Matrix3<f64>,
    out: (
        &mut Vec<Unconverged>,
        &mut Vec<String>,
        &mut Vec<SeriesPoint>,
    ),
) -> TestResult {
    let (unconverged, drifts, series) = out;
    let e = s.spec.strain;
    let (jobs, probes_ok) = (done.jobs, done.probes);
    let find = |t: TestKind, a: f64, sign: f64| done.find(t, a, sign);
    let (p, m) = (find(t, e, 1.0), find(t, e, -1.0));
    let aff = (p.affine - m.affine) * 0.5;
    let rel = (p.relaxed - m.relaxed) * 0.5;
    let mut extra = Map::new();
    if s.linearity {
        let (p2, m2) = (find(t, 2.0 * e, 1.0), find(t, 2.0 * e, -1.0));
        let aff2 = (p2.affine - m2.affine) * 0.5;
        let rel2 = (p2.relaxed - m2.relaxed) * 0.5;
        let lin = |d1: &Matrix3<f64>, d2: &Matrix3<f64>| {
            let (s1, s2) = (t.signal(d1), t.signal(d2) / 2.0);
            ((s2 - s1) / s1).abs()
        };
        extra.insert("linearity_affine".into(), json!(lin(&aff, &aff2)));
        extra.insert("linearity_relaxed".into(), json!(lin(&rel, &rel2)));
    }
    let runs: Vec<&Probe> = jobs
        .iter()
        .zip(probes_ok)
        .filter(|(j, _)| j.0 == t)
        .map(|(_, p)| p)
        .collect();
    for (j, pr) in jobs.iter().zip(probes_ok).filter(|(j, _)| j.0 == t) {
        if !pr.converged {
            unconverged.push((t.key().to_string(), j.1 * j.2, pr.steps, pr.residual));
        }
        if let Some(why) = &pr.drift {
            drifts.push(format!("{} at strain {:e}: {why}", t.key(), j.1 * j.2));
        }
    }
    extra.insert(
        "direction_affine".into(),
        json!(direction(t, &p.affine, &m.affine, base_stress)),
    );
    extra.insert(
        "direction_relaxed".into(),
        json!(direction(t, &p.relaxed, &m.relaxed, reference_relaxed)),
    );
    extra.insert(
        "initial_imbalance".into(),
        json!(p.initial_imbalance.min(m.initial_imbalance)),
    );
    extra.insert("relax_steps_each".into(), json!([p.steps, m.steps]));
    extra.insert("residual_each".into(), json!([p.residual, m.residual]));
    extra.insert(
        "converged".into(),
        json!(runs.iter().all(|r| r.converged && r.drift.is_none())),
    );
    extra.insert(
        "contacts_opened".into(),
        json!(runs.iter().map(|r| r.opened).max().unwrap_or(0)),
    );
    extra.insert(
        "contacts_closed".into(),
        json!(runs.iter().map(|r| r.closed).max().unwrap_or(0)),
    );
    extra.insert(
        "contacts_slid".into(),
        json!(runs.iter().map(|r| r.sliding).max().unwrap_or(0)),
    );
    extra.insert(
        "wall_s".into(),
        json!(runs.iter().map(|r| r.wall_s).sum::<f64>()),
    );
    if !p.series.is_empty() {
        *series = p.series.clone();
    }
    TestResult {
        affine_dstress: rows(&symmetric(&aff)),
        relaxed_dstress: rows(&symmetric(&rel)),
        relax_steps: p.steps.max(m.steps),
        residual: p.residual.max(m.residual),
        extra,
    }
}

/// The packing as given, at rest, with its forces evaluated once (no history advanced): the
/// reference state of every test.
pub fn reference_state<L: ContactLaw>(
    packing: &Packing,
    spec: &TestSpec,
    law: L,
) -> (System, Contacts<L>) {
    let mut base = System::from_packing(packing, &spec.material, spec.skin);
    let mut c0 = Contacts::new(law);
    base.compute_forces(&mut c0, spec.dt, false);
    (base, c0)
}

/// A crossdem result around `tests`: the reference state from `snap`, the moduli from the tests,
/// and the extras every crossdem run reports (relaxation method, law, stress asymmetry, imbalance,
/// threads) after the caller's own `extra`.
pub fn crossdem_result<L: ContactLaw>(
    (packing, packing_path): (&Packing, &Path),
    spec: &TestSpec,
    snap: &measure::Snapshot,
    tests: Tests,
    method: &str,
    own: Map<String, Value>,
    wall_s: f64,
) -> ModuliResult {
    let mut extra = Map::new();
    extra.insert("relax_method".into(), json!(method));
    extra.insert("law".into(), json!(spec.law.label(L::FRICTIONAL)));
    spec.record(&mut extra);
    extra.insert(
        "stress_antisymmetric".into(),
        json!(measure::antisymmetric_max(&snap.stress)),
    );
    extra.insert("imbalance".into(), json!(snap.imbalance));
    extra.extend(own);
    extra.insert("threads".into(), json!(rayon::current_num_threads()));
    let dim = packing.dim();
    if dim == 2 {
        extra.insert("dim".into(), json!(2));
    }
    let moduli = Moduli::from_tests_in(&tests, spec.strain, dim);
    ModuliResult {
        schema: SCHEMA.into(),
        code: "crossdem".into(),
        code_version: env!("CARGO_PKG_VERSION").into(),
        packing: packing_path.display().to_string(),
        n: packing.len(),
        contacts: snap.contacts,
        z: snap.z,
        z_no_rattlers: snap.z_no_rattlers,
        rattlers: snap.rattlers,
        phi: snap.phi,
        pressure: snap.pressure,
        stress: rows(&symmetric(&snap.stress)),
        alpha: spec.alpha,
        friction: spec.friction,
        strain: spec.strain,
        tests,
        moduli,
        wall_s,
        unavailable: Map::new(),
        extra,
    }
}

/// Relative difference of the one-sided moduli at +e and -e: |s+ - s-| / |s+ + s-| with
/// s+ = signal(sigma(+e) - sigma0) and s- = signal(sigma0 - sigma(-e)), sigma0 the reference's
/// stress (affine: as given; relaxed: relaxed at zero strain). Zero for a linear response; a
/// contact that opens on one side only, or a relaxation stopped early, shows here.
fn direction(t: TestKind, plus: &Matrix3<f64>, minus: &Matrix3<f64>, base: &Matrix3<f64>) -> f64 {
    let (sp, sm) = (t.signal(&(plus - base)), t.signal(&(base - minus)));
    ((sp - sm) / (sp + sm)).abs()
}

/// Strain a copy of the reference state affinely, then relax it at fixed cell.
fn probe<L: ContactLaw + Copy>(
    base: &System,
    law: L,
    base_pairs: &[(usize, usize)],
    eps: &Matrix3<f64>,
    spec: &TestSpec,
    method: RelaxMethod,
    record: bool,
) -> anyhow::Result<Probe> {
    let t0 = Instant::now();
    let mut sys = base.clone();
    let mut c = Contacts::new(law);
    sys.compute_forces(&mut c, spec.dt, false);
    let base_stress = symmetric(&measure::stress_tensor(&sys, &c));
    sys.affine_strain(&mut c, eps)?;
    sys.compute_forces(&mut c, spec.dt, false);
    let affine = symmetric(&measure::stress_tensor(&sys, &c));
    let initial_imbalance = measure::imbalance(&sys, &c);
    let settings = RelaxSettings {
        method,
        tol: spec.tol,
        max_steps: spec.max_steps,
        dt: spec.dt,
        fire_dt_max: fire_dt_max(L::FRICTIONAL, spec),
        check_every: 10,
    };
    let mut series = Vec::new();
    let mut watch = Watch::new(base_pairs);
    let out = relax(&mut sys, &mut c, &settings, |at| {
        watch.observe(at.sys, at.contacts);
        if record {
            let step = at.state.steps;
            series.push(SeriesPoint {
                step,
                time: step as f64 * spec.dt,
                stress: rows(&symmetric(&measure::stress_tensor(at.sys, at.contacts))),
            });
        }
        Control::Go
    })?;
    let relaxed = symmetric(&measure::stress_tensor(&sys, &c));
    // the affine step's second-order work, 1/2 eps : (sigma_affine - sigma_0) V: what the
    // relaxation has at most to release (stress compression positive, F = I - eps)
    let work = 0.5
        * (affine - base_stress).component_mul(eps).sum()
        * crate::plane::cell_measure(&sys.cell, sys.dim);
    Ok(Probe {
        affine,
        relaxed,
        initial_imbalance,
        steps: out.steps,
        residual: out.residual,
        converged: out.converged,
        drift: watch.drift(work),
        opened: watch.opened(),
        closed: watch.closed(),
        sliding: watch.slid(),
        wall_s: t0.elapsed().as_secs_f64(),
        series,
    })
}
