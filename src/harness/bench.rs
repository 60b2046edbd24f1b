//! The side-by-side benchmark: the identical scene (packing, initial velocities, law, time step,
//! neighbour skin, no damping) stepped by crossdem and by each installed reference code, plus one
//! affine step and relaxation (time to solution), and the preparation of a packing from a gas
//! (`bench_prepare`, time to solution). crossdem's rows call the engine's public functions (the
//! preparation library call for `prepare`) and time only the stepping; the codes' rows are timed
//! by each code's own loop timer.

use super::bench_prepare::{crossdem_prepare, prepare_scene};
use crate::codes::bench::{run_bench, BenchCode, BenchScene, CodeRun, Stage};
use crate::codes::{is_installed, TestSpec};
use crate::dynamics::fire::FIRE_DT_MAX;
use crate::dynamics::{relax, verlet_step, Control, Damping, RelaxSettings};
use crate::io::Packing;
use crate::material::Material;
use crate::measure::{kinetic_energy, stress_tensor};
use crate::physics::{ContactLaw, Hertz, HertzMindlin};
use crate::progress::Reporter;
use crate::protocol::moduli::{RelaxChoice, TestKind};
use crate::protocol::prepare::PrepareJob;
use crate::system::{Contacts, System};
use anyhow::Context;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// One measured stage: a row of bench.csv.
#[derive(Debug, Clone, serde::Serialize)]
pub struct BenchRow {
    /// `crossdem` or a reference code.
    pub code: String,
    /// `frictional`, `frictionless`, `affine_relax` or `prepare`.
    pub stage: String,
    /// Grains.
    pub n: usize,
    /// Worker threads.
    pub threads: usize,
    /// Processes.
    pub procs: usize,
    /// Steps timed (`affine_relax`, `prepare`: the steps taken to the solution).
    pub steps: u64,
    /// Wall time of the timed steps (`affine_relax`, `prepare`: time to solution), s.
    pub wall_s: f64,
    /// n * steps / wall_s.
    pub particle_steps_per_s: f64,
    /// Peak resident memory of the run (all its processes), bytes (0 when unknown).
    pub peak_rss_bytes: u64,
}

/// The state a run ended in: what makes "the identical scene" checkable.
#[derive(Debug, Clone, serde::Serialize)]
pub struct FinalState {
    /// `crossdem` or a reference code.
    pub code: String,
    /// The stage.
    pub stage: String,
    /// Worker threads.
    pub threads: usize,
    /// Processes.
    pub procs: usize,
    /// Love-Weber pressure at the end, Pa (compression positive).
    pub pressure: f64,
    /// `pressure` less the pressure of the packing as given, Pa: what the motion changed.
    pub pressure_change: f64,
    /// Translational kinetic energy at the end (full step), J; NaN for `affine_relax`.
    pub kinetic: f64,
    /// Force-imbalance ratio at the end of `affine_relax` and `prepare`; NaN for the stepping
    /// stages.
    pub imbalance: f64,
}

/// One measured run: its row and its final state.
#[derive(Debug, Clone)]
pub struct Measured {
    /// The bench.csv row.
    pub row: BenchRow,
    /// The final state.
    pub state: FinalState,
}

/// Peak resident set size of this process (VmHWM), bytes; 0 when /proc is not readable.
pub fn peak_rss_bytes() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines().find(|l| l.starts_with("VmHWM:")).and_then(|l| {
                l.split_whitespace()
                    .nth(1)
                    .and_then(|k| k.parse::<u64>().ok())
            })
        })
        .map(|kb| kb * 1024)
        .unwrap_or(0)
}

/// Reset this process's VmHWM to its current resident size (Linux `clear_refs` 5), so that the
/// next [`peak_rss_bytes`] is the peak of what runs in between; ignored where not permitted.
pub fn reset_peak_rss() {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

pub use crate::codes::bench::initial_velocities;

/// The benchmark scene of a packing under Hertz-Mindlin with a material, alpha and friction
/// (the command's defaults: the paper's glass, alpha = 1, friction 0.3), the moduli runs' time
/// step (half the stable limit), skin (0.1 r_max), strain and tolerance.
pub fn scene_for(
    packing: Packing,
    material: Material,
    (alpha, friction): (f64, f64),
    (warmup, steps): (u64, u64),
) -> BenchScene {
    let spec = TestSpec::for_packing(&packing, material, alpha, friction, None);
    BenchScene {
        packing,
        spec,
        warmup,
        steps,
        prepare: None,
    }
}

fn measured(
    code: &str,
    stage: Stage,
    n: usize,
    (procs, threads): (usize, usize),
    run: CodeRun,
) -> Measured {
    let t = run.timing;
    Measured {
        row: BenchRow {
            code: code.into(),
            stage: stage.name().into(),
            n,
            threads,
            procs,
            steps: t.steps,
            wall_s: t.loop_s,
            particle_steps_per_s: (n as u64 * t.steps) as f64 / t.loop_s,
            peak_rss_bytes: run.peak_rss_bytes,
        },
        state: FinalState {
            code: code.into(),
            stage: stage.name().into(),
            threads,
            procs,
            pressure: t.pressure,
            pressure_change: f64::NAN,
            kinetic: t.kinetic,
            imbalance: t.imbalance,
        },
    }
}

/// Reads the scene's packing for one of crossdem's stages.
type Load<'a> = &'a (dyn Fn() -> anyhow::Result<Packing> + Sync);

/// The System of a stage, built from a packing that is dropped before the stage's memory is
/// measured, and the initial velocities.
fn stage_system(
    load: Load,
    spec: &TestSpec,
) -> anyhow::Result<(System, Vec<nalgebra::Vector3<f64>>)> {
    let packing = load()?;
    let sys = System::from_packing(&packing, &spec.material, spec.skin);
    let vel = initial_velocities(&packing, spec.dt);
    Ok((sys, vel))
}

fn step_stage<L: ContactLaw>(
    scene: &BenchScene,
    load: Load,
    law: L,
    stage: Stage,
) -> anyhow::Result<CodeRun> {
    let spec = scene.spec_for(stage);
    let (mut sys, vel) = stage_system(load, &spec)?;
    sys.vel = vel;
    let mut c = Contacts::new(law);
    sys.compute_forces(&mut c, spec.dt, false);
    reset_peak_rss();
    for _ in 0..scene.warmup {
        verlet_step(&mut sys, &mut c, spec.dt, Damping::None);
    }
    let t = Instant::now();
    for _ in 0..scene.steps {
        verlet_step(&mut sys, &mut c, spec.dt, Damping::None);
    }
    let loop_s = t.elapsed().as_secs_f64();
    Ok(CodeRun {
        timing: crate::codes::bench::CodeTiming {
            loop_s,
            steps: scene.steps,
            pressure: stress_tensor(&sys, &c).trace() / 3.0,
            kinetic: kinetic_energy(&sys, false),
            imbalance: f64::NAN,
        },
        peak_rss_bytes: peak_rss_bytes(),
    })
}

/// crossdem's `affine_relax`: the moduli tests' uniaxial +e affine step (tangential springs
/// loaded with the affine displacement) and relaxation by the default method (local damping 0.7
/// with friction), timed together.
fn affine_relax_stage(scene: &BenchScene, load: Load) -> anyhow::Result<CodeRun> {
    let spec = scene.spec_for(Stage::AffineRelax);
    let m = &spec.material;
    let law = HertzMindlin::from_material(m, spec.alpha, spec.friction);
    let (mut sys, _) = stage_system(load, &spec)?;
    let mut c = Contacts::new(law);
    sys.compute_forces(&mut c, spec.dt, false);
    reset_peak_rss();
    let t = Instant::now();
    sys.affine_strain(&mut c, &TestKind::Uniaxial.strain(spec.strain))?;
    let settings = RelaxSettings {
        method: RelaxChoice::Auto
            .resolve(true)
            .context("no dynamical relaxation")?,
        tol: spec.tol,
        max_steps: spec.max_steps,
        dt: spec.dt,
        fire_dt_max: FIRE_DT_MAX,
        check_every: 10,
    };
    let out = relax(&mut sys, &mut c, &settings, |_| Control::Go)?;
    let loop_s = t.elapsed().as_secs_f64();
    Ok(CodeRun {
        timing: crate::codes::bench::CodeTiming {
            loop_s,
            steps: out.steps,
            pressure: stress_tensor(&sys, &c).trace() / 3.0,
            kinetic: f64::NAN,
            imbalance: out.residual,
        },
        peak_rss_bytes: peak_rss_bytes(),
    })
}

/// crossdem's `stages` on the current rayon pool, each on the packing `load` gives (of `n`
/// grains); `prepare` runs `job` from the scene's gas in `work_dir/crossdem_prepare_p1_tT`
/// (skipped without a job or a gas).
fn bench_engine(
    scene: &BenchScene,
    (load, n): (Load, usize),
    stages: &[Stage],
    job: Option<&PrepareJob>,
    work_dir: &Path,
) -> anyhow::Result<Vec<Measured>> {
    let m = &scene.spec.material;
    let threads = rayon::current_num_threads();
    let mut out = Vec::new();
    for &stage in stages {
        let run = match (stage, job, &scene.prepare) {
            (Stage::Frictional, ..) => {
                let fr = HertzMindlin::from_material(m, scene.spec.alpha, scene.spec.friction);
                step_stage(scene, load, fr, stage)?
            }
            (Stage::Frictionless, ..) => step_stage(scene, load, Hertz::from_material(m), stage)?,
            (Stage::AffineRelax, ..) => affine_relax_stage(scene, load)?,
            (Stage::Prepare, Some(job), Some(ps)) => {
                let dir = work_dir.join(format!("crossdem_prepare_p1_t{threads}"));
                crossdem_prepare(job, ps, &dir)?
            }
            (Stage::Prepare, ..) => continue,
        };
        out.push(measured(
            "crossdem",
            stage,
            stage_n(scene, n, stage),
            (1, threads),
            run,
        ));
    }
    Ok(out)
}

/// The grains of a stage's runs: the gas's for `prepare`, the packing's (`n`) otherwise.
fn stage_n(scene: &BenchScene, n: usize, stage: Stage) -> usize {
    match (stage, &scene.prepare) {
        (Stage::Prepare, Some(ps)) => ps.gas.len(),
        _ => n,
    }
}

/// Reads a benchmark scene's packing again from its file, the same bits as the scene's.
pub type Reload = Box<dyn Fn() -> anyhow::Result<Packing> + Sync>;

/// What [`bench_side_by_side`] runs.
pub struct BenchSettings {
    /// The scene.
    pub scene: BenchScene,
    /// The stages to run, in order.
    pub stages: Vec<Stage>,
    /// crossdem's preparation of the scene's packing (the bench's own), whose gas and target the
    /// `prepare` stage starts from and aims at; without it `prepare` is not run.
    pub prepare: Option<PrepareJob>,
    /// crossdem runs with 1..=threads threads; the codes' configurations go up to it.
    pub threads: usize,
    /// Reference codes to run (those not installed are reported, not run).
    pub codes: Vec<&'static dyn BenchCode>,
    /// Where the codes' run directories go (`CODE_STAGE_pP_tT`).
    pub work_dir: PathBuf,
    /// Time limit of one code run.
    pub timeout: Duration,
    /// Where each code run is announced as it starts.
    pub progress: Reporter,
    /// Reads the scene's packing again (from its file, the same bits): the scene lets go of its
    /// packing while crossdem's stages run, each stage reads it and drops it once its System is
    /// built, so that their memory is the System's alone (the packing is 40 bytes per grain).
    pub reload: Reload,
}

/// Everything measured.
pub struct BenchReport {
    /// One per (code, stage, procs, threads), crossdem first.
    pub measured: Vec<Measured>,
    /// Codes asked for but not installed: (name, apt package).
    pub skipped: Vec<(&'static str, &'static str)>,
    /// Pressure of the packing as given, Pa (the stepping stages start there).
    pub initial_pressure: f64,
    /// Translational kinetic energy of the initial velocities, J.
    pub initial_kinetic: f64,
}

/// Run crossdem and every installed code in `s.codes` on the scene.
pub fn bench_side_by_side(s: BenchSettings) -> anyhow::Result<BenchReport> {
    let mut scene = s.scene;
    if let (Some(job), true) = (&s.prepare, s.stages.contains(&Stage::Prepare)) {
        scene.prepare = Some(prepare_scene(job)?);
    }
    let n = scene.packing.len();
    // read again after crossdem's stages (the codes write their inputs from it)
    scene.packing = Packing {
        ids: Vec::new(),
        pos: Vec::new(),
        radius: Vec::new(),
        cell: scene.packing.cell,
        meta: Default::default(),
    };
    let mut all = Vec::new();
    for t in 1..=s.threads {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(t).build()?;
        all.extend(pool.install(|| {
            bench_engine(
                &scene,
                (s.reload.as_ref(), n),
                &s.stages,
                s.prepare.as_ref(),
                &s.work_dir,
            )
        })?);
    }
    scene.packing = (s.reload)()?;
    let scene = &scene;
    let mut skipped = Vec::new();
    for &code in &s.codes {
        if !is_installed(code) {
            skipped.push((code.name(), code.apt_package()));
            continue;
        }
        for &stage in &s.stages {
            if !code.supports(stage) || (stage == Stage::Prepare && scene.prepare.is_none()) {
                continue;
            }
            for cfg in code.configurations(s.threads) {
                let dir = s.work_dir.join(format!(
                    "{}_{}_p{}_t{}",
                    code.name(),
                    stage.name(),
                    cfg.0,
                    cfg.1
                ));
                s.progress.line(&format!(
                    "bench: {} {} with {} process(es), {} thread(s)...",
                    code.name(),
                    stage.name(),
                    cfg.0,
                    cfg.1
                ));
                let run = run_bench(code, scene, stage, cfg, &dir, s.timeout)?;
                all.push(measured(
                    code.name(),
                    stage,
                    stage_n(scene, n, stage),
                    cfg,
                    run,
                ));
            }
        }
    }
    let spec = &scene.spec;
    let mut sys = System::from_packing(&scene.packing, &spec.material, spec.skin);
    let mut c = Contacts::new(Hertz::from_material(&spec.material));
    sys.compute_forces(&mut c, spec.dt, false);
    let initial_pressure = stress_tensor(&sys, &c).trace() / 3.0;
    for m in &mut all {
        m.state.pressure_change = m.state.pressure - initial_pressure;
    }
    sys.vel = scene.velocities();
    Ok(BenchReport {
        measured: all,
        skipped,
        initial_pressure,
        initial_kinetic: kinetic_energy(&sys, false),
    })
}
