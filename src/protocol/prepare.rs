//! The paper's preparation of a static frictionless packing at a target pressure, in stages:
//!
//! 0. `gas`: N spheres at random non-overlapping positions in a cubic periodic cell (phi_gas);
//! 1. `compress`: slow isotropic compression at a set strain rate to phi_stop, below random close
//!    packing, with the paper's viscous damping;
//! 2. `relax_below_rcp`: relaxation at fixed cell, recording that p and Z fall to ~0;
//! 3. `compress_past_rcp`: compression at a slower rate until the (dynamic) pressure first reaches
//!    a fraction of the target;
//! 4. `servo` (the paper's: the strain rate follows the pressure error, damped dynamics, until
//!    static equilibrium) or `fire` (quasi-static cell scaling steps, each relaxed by FIRE at fixed
//!    cell, approaching the target from below).
//!
//! Each stage ends with the grains at rest and writes its state atomically to `DIR/stages/`; the
//! next stage starts from that file, so a killed run resumes at the last finished stage and gives
//! the same bits as one that was never stopped. The FIRE stage, hours long at N = 10^5, also
//! writes checkpoints after each scaling step and inside long relaxations (`fire_checkpoint`) and
//! goes on from the state read back from each, so it resumes there with the same bits.
//! Each stage and checkpoint lists the grains in Morton order of the state it starts from (ids
//! kept), so the files' rows are not in id order.

use crate::dynamics::verlet::{half_kick, kick_drift};
use crate::dynamics::{relax::find_blowup, Damping, Fire};
use crate::io::Packing;
use crate::material::Material;
use crate::measure;
use crate::physics::{timestep, Hertz};
use crate::protocol::fire_checkpoint::{self, Checkpoint, FireProgress, Relaxing};
use crate::protocol::jam::{frictionless_dt_crit, PAPER_RADII};
use crate::protocol::moduli::FIRE_DT_MAX;
use crate::space::order::morton_order;
use crate::space::Cell;
use crate::system::{Contacts, System};
use indicatif::{ProgressBar, ProgressStyle};
use nalgebra::{Matrix3, Vector3};
use rand::{Rng, SeedableRng};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use serde_json::{json, Map, Value};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// How the last stage reaches the target pressure.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// The paper's servo: strain rate from the pressure error, viscous damping.
    Servo,
    /// Quasi-static cell scaling steps, FIRE at fixed cell after each.
    Fire,
}

impl Method {
    /// The name used in files and reports.
    pub fn name(&self) -> &'static str {
        match self {
            Method::Servo => "servo",
            Method::Fire => "fire",
        }
    }
}

/// Rates, damping and tolerances of the preparation (the scene's `[prepare]` table).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PrepareSettings {
    /// Packing fraction of the initial gas.
    pub phi_gas: f64,
    /// Packing fraction of the stop below random close packing.
    pub phi_stop: f64,
    /// Compression past RCP fails above this packing fraction.
    pub phi_max: f64,
    /// Linear strain rate of the gas compression, 1/s.
    pub gas_rate: f64,
    /// Linear strain rate of the compression past RCP, 1/s.
    pub jam_rate: f64,
    /// The compression past RCP hands over when the pressure reaches this fraction of the target.
    pub handoff: f64,
    /// Viscous damping rate gamma (F -= gamma m v), 1/s.
    pub gamma: f64,
    /// The servo's largest strain rate, 1/s.
    pub servo_rate_max: f64,
    /// Steps over which the servo's strain closes the affine pressure error.
    pub servo_tau: f64,
    /// Target reached when |p - P| / P is below this.
    pub tol_pressure: f64,
    /// Static when the force-imbalance ratio is below this.
    pub tol_imbalance: f64,
    /// Static when the kinetic energy per grain is below this fraction of the mean elastic energy
    /// per contact.
    pub ke_fraction: f64,
    /// A pressure below this fraction of the target counts as zero.
    pub zero_pressure: f64,
    /// Time step as a fraction of the stable limit of the stiffest contact.
    pub dt_factor: f64,
    /// Step budget per stage.
    pub max_steps: u64,
    /// FIRE stage: each unjammed try compresses this many times as far as the last (the first by
    /// half this many target mean overlaps).
    pub unjam_growth: f64,
}

/// The default `unjam_growth`.
const UNJAM_GROWTH: f64 = 2.0;

impl Default for PrepareSettings {
    fn default() -> Self {
        PrepareSettings {
            phi_gas: 0.3,
            phi_stop: 0.62,
            phi_max: 0.75,
            gas_rate: 200.0,
            jam_rate: 20.0,
            handoff: 0.5,
            gamma: 2e5,
            servo_rate_max: 20.0,
            servo_tau: 100.0,
            tol_pressure: 1e-3,
            tol_imbalance: 1e-6,
            ke_fraction: 1e-6,
            zero_pressure: 1e-4,
            dt_factor: 0.5,
            max_steps: 5_000_000,
            unjam_growth: UNJAM_GROWTH,
        }
    }
}

impl PrepareSettings {
    /// Check ranges; the error is (key, message).
    pub fn validate(&self) -> Result<(), (String, String)> {
        let check = |k: &str, v: f64, lo: f64, hi: f64| {
            if v.is_finite() && v > lo && v < hi {
                Ok(())
            } else {
                Err((k.to_string(), format!("must be in ({lo}, {hi}), got {v}")))
            }
        };
        check("phi_gas", self.phi_gas, 0.0, 0.45)?;
        check("phi_stop", self.phi_stop, self.phi_gas, 0.64)?;
        check("phi_max", self.phi_max, 0.64, 0.9)?;
        check("gas_rate", self.gas_rate, 0.0, 1e6)?;
        check("jam_rate", self.jam_rate, 0.0, 1e6)?;
        check("handoff", self.handoff, 0.0, 1.0)?;
        check("gamma", self.gamma, 0.0, 1e12)?;
        check("servo_rate_max", self.servo_rate_max, 0.0, 1e6)?;
        check("servo_tau", self.servo_tau, 1.0, 1e9)?;
        check("tol_pressure", self.tol_pressure, 0.0, 0.5)?;
        check("tol_imbalance", self.tol_imbalance, 0.0, 1.0)?;
        check("ke_fraction", self.ke_fraction, 0.0, 1.0)?;
        check("zero_pressure", self.zero_pressure, 0.0, 0.1)?;
        check("dt_factor", self.dt_factor, 0.0, 1.0 + 1e-12)?;
        check("unjam_growth", self.unjam_growth, 1.0, 100.0)?;
        if self.max_steps == 0 {
            return Err(("max_steps".into(), "must be > 0".into()));
        }
        Ok(())
    }
}

/// One preparation to run.
#[derive(Debug, Clone)]
pub struct PrepareJob {
    /// Number of grains.
    pub n: usize,
    /// Target pressure, Pa.
    pub pressure: f64,
    /// Seed of the gas.
    pub seed: u64,
    /// Method of the last stage.
    pub method: Method,
    /// Grain material.
    pub material: Material,
    /// The two radii, m.
    pub radii: [f64; 2],
    /// Rates, damping and tolerances.
    pub settings: PrepareSettings,
    /// Output folder: `packing.csv/.json` and `stages/`.
    pub dir: PathBuf,
    /// Show progress bars.
    pub progress: bool,
    /// Stop after this stage index (tests of resumption).
    pub stop_after: Option<usize>,
    /// FIRE steps between checkpoints inside a relaxation (`fire_checkpoint::EVERY`; smaller in
    /// tests of resumption).
    pub checkpoint_every: u64,
}

impl PrepareJob {
    /// The paper's grains (glass, radii 0.105/0.095 mm) with the default settings, no progress
    /// bars, run to the end.
    pub fn paper(n: usize, pressure: f64, seed: u64, method: Method, dir: PathBuf) -> PrepareJob {
        PrepareJob {
            n,
            pressure,
            seed,
            method,
            material: Material::default(),
            radii: PAPER_RADII,
            settings: PrepareSettings::default(),
            dir,
            progress: false,
            stop_after: None,
            checkpoint_every: fire_checkpoint::EVERY,
        }
    }
}

/// What one stage did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StageRecord {
    /// Stage name.
    pub name: String,
    /// Steps taken.
    pub steps: u64,
    /// Wall time, s.
    pub wall_s: f64,
    /// Packing fraction at its end.
    pub phi: f64,
    /// Pressure at its end (grains at rest, forces re-evaluated), Pa.
    pub pressure: f64,
    /// Coordination number at its end.
    pub z: f64,
    /// Force-imbalance ratio at its end (none with no contacts).
    pub imbalance: Option<f64>,
    /// Whether this run read it from a finished stage file instead of running it.
    pub resumed: bool,
}

/// A finished preparation.
#[derive(Debug, Clone)]
pub struct Prepared {
    /// The final packing (with its sidecar metadata).
    pub packing: Packing,
    /// Where it was written.
    pub path: PathBuf,
    /// Every stage.
    pub stages: Vec<StageRecord>,
}

/// The stage names, in order; the last is the method's.
pub fn stage_names(method: Method) -> [&'static str; 5] {
    [
        "gas",
        "compress",
        "relax_below_rcp",
        "compress_past_rcp",
        method.name(),
    ]
}

/// Stage files in `dir/stages/`.
pub fn stage_path(dir: &Path, index: usize, name: &str) -> PathBuf {
    dir.join("stages").join(format!("{index}-{name}.csv"))
}

/// Run (or resume) a preparation; `Ok(None)` when stopped early by `stop_after`. It runs inside
/// a rayon pool of the current thread count, so the many small parallel loops of a step run on the
/// pool's threads instead of waking them from outside at every loop.
pub fn prepare(job: &PrepareJob) -> Result<Option<Prepared>, String> {
    crate::parallel::in_pool(|| prepare_here(job))
}

fn prepare_here(job: &PrepareJob) -> Result<Option<Prepared>, String> {
    job.settings
        .validate()
        .map_err(|(k, m)| format!("{k}: {m}"))?;
    let names = stage_names(job.method);
    let mut stages: Vec<StageRecord> = Vec::new();
    let mut current: Option<Packing> = None;
    for (k, name) in names.iter().enumerate() {
        let fingerprint = fingerprint(job, k);
        let path = stage_path(&job.dir, k, name);
        let done = if path.exists() {
            let p = Packing::read(&path).map_err(|e| e.to_string())?;
            if p.meta.get("job") != Some(&Value::String(fingerprint.clone())) {
                return Err(format!(
                    "{} belongs to another preparation (different N, pressure, seed, method or \
                     settings): use another --out or delete {}",
                    path.display(),
                    job.dir.join("stages").display()
                ));
            }
            let mut rec: StageRecord =
                serde_json::from_value(p.meta.get("stage").cloned().unwrap_or(Value::Null))
                    .map_err(|e| format!("{}: unreadable stage record: {e}", path.display()))?;
            rec.resumed = true;
            Some((p, rec))
        } else {
            None
        };
        let (packing, rec) = match done {
            Some(x) => x,
            None => {
                let t0 = Instant::now();
                let (sys, steps, earlier_s) = match current.as_ref() {
                    None => (gas(job)?, 0, 0.0),
                    Some(prev) => run_stage(job, k, prev)?,
                };
                let wall_s = earlier_s + t0.elapsed().as_secs_f64();
                let (p, rec) = finish_stage(job, &sys, name, steps, wall_s, &fingerprint, &path)?;
                if k == 4 {
                    fire_checkpoint::remove_all(&job.dir);
                }
                (p, rec)
            }
        };
        stages.push(rec);
        current = Some(packing);
        if job.stop_after == Some(k) {
            return Ok(None);
        }
    }
    let last = current.expect("five stages ran");
    let path = job.dir.join("packing.csv");
    let packing = final_packing(job, &last, &stages)?;
    packing
        .write(&path)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(Some(Prepared {
        packing,
        path,
        stages,
    }))
}

/// Stages up to this index do not depend on the target pressure or the method, so preparations
/// at several pressures can share them (copy their files into each folder).
pub const SHARED_STAGES: usize = 2;

/// A string naming everything that determines stage `k`'s result, stored in its file.
fn fingerprint(job: &PrepareJob, k: usize) -> String {
    let mut settings = json!(job.settings);
    if k < 4 || job.settings.unjam_growth == UNJAM_GROWTH {
        // a setting of the FIRE stage alone leaves the earlier stages' files valid, and at its
        // default it leaves the files written before it existed valid
        settings
            .as_object_mut()
            .expect("settings are a JSON object")
            .remove("unjam_growth");
    }
    let mut v = json!({
        "n": job.n, "seed": job.seed, "material": job.material, "radii": job.radii,
        "settings": settings,
    });
    if k > SHARED_STAGES {
        v["pressure"] = json!(job.pressure);
    }
    if k == 4 {
        v["method"] = json!(job.method);
        // a checkpoint changes the last bits (the stage goes on from the state read back), so a
        // cadence other than the default is part of the job; the default is left out, which
        // keeps the fingerprints of stages written before checkpoints existed
        if job.checkpoint_every != fire_checkpoint::EVERY {
            v["checkpoint_every"] = json!(job.checkpoint_every);
        }
    }
    v.to_string()
}

fn law(job: &PrepareJob) -> Contacts<Hertz> {
    Contacts::new(Hertz {
        e_star: job.material.e_star(),
    })
}

fn skin(job: &PrepareJob) -> f64 {
    0.1 * job.radii[0].max(job.radii[1])
}

/// Stop the grains, re-evaluate forces, write the stage file and read it back.
fn finish_stage(
    job: &PrepareJob,
    sys: &System,
    name: &str,
    steps: u64,
    wall_s: f64,
    fingerprint: &str,
    path: &Path,
) -> Result<(Packing, StageRecord), String> {
    let mut sys = sys.clone();
    let mut c = law(job);
    sys.vel.iter_mut().for_each(|v| v.fill(0.0));
    sys.compute_forces(&mut c, 0.0, false);
    let snap = measure::snapshot(&sys, &c);
    let rec = StageRecord {
        name: name.to_string(),
        steps,
        wall_s,
        phi: snap.phi,
        pressure: snap.pressure,
        z: snap.z,
        imbalance: Some(snap.imbalance).filter(|x| x.is_finite()),
        resumed: false,
    };
    let mut meta = Map::new();
    meta.insert("job".into(), fingerprint.into());
    meta.insert(
        "stage".into(),
        serde_json::to_value(&rec).map_err(|e| e.to_string())?,
    );
    sys.to_packing(meta)
        .write(path)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    let back = Packing::read(path).map_err(|e| e.to_string())?;
    Ok((back, rec))
}

/// Stage 0: random non-overlapping positions (random sequential addition on a bin grid).
fn gas(job: &PrepareJob) -> Result<System, String> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(job.seed);
    let radius: Vec<f64> = (0..job.n).map(|i| job.radii[i % 2]).collect();
    let vs: f64 = radius
        .iter()
        .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3))
        .sum();
    let l = (vs / job.settings.phi_gas).cbrt();
    let rmax = job.radii[0].max(job.radii[1]);
    let nb = ((l / (2.0 * rmax)).floor() as usize).max(1);
    let bin = |x: f64| ((x / l * nb as f64) as usize).min(nb - 1);
    let mut grid: Vec<Vec<usize>> = vec![Vec::new(); nb * nb * nb];
    let cell = Cell::orthorhombic([l, l, l])?;
    let mut pos: Vec<Vector3<f64>> = Vec::with_capacity(job.n);
    for (i, &ri) in radius.iter().enumerate() {
        let mut placed = false;
        for _ in 0..100_000 {
            let x = Vector3::new(rng.gen::<f64>(), rng.gen::<f64>(), rng.gen::<f64>()) * l;
            let b = [bin(x.x), bin(x.y), bin(x.z)];
            let mut free = true;
            'scan: for dx in 0..3 {
                for dy in 0..3 {
                    for dz in 0..3 {
                        let idx = |k: usize, d: usize| (b[k] + nb + d - 1) % nb;
                        let g = (idx(0, dx) * nb + idx(1, dy)) * nb + idx(2, dz);
                        for &j in &grid[g] {
                            let d = cell.min_image(&(pos[j] - x));
                            if d.norm() < ri + radius[j] {
                                free = false;
                                break 'scan;
                            }
                        }
                    }
                }
            }
            if free {
                grid[(b[0] * nb + b[1]) * nb + b[2]].push(i);
                pos.push(x);
                placed = true;
                break;
            }
        }
        if !placed {
            return Err(format!(
                "could not place grain {} of {} without overlap at phi_gas = {} (lower \
                 [prepare] phi_gas)",
                i + 1,
                job.n,
                job.settings.phi_gas
            ));
        }
    }
    let p = Packing {
        ids: (1..=job.n as u64).collect(),
        pos,
        radius,
        cell,
        meta: Map::new(),
    };
    Ok(System::from_packing(&p, &job.material, skin(job)))
}

/// Run stage `k` (1 to 4) from the previous stage's packing; returns the state, the steps and the
/// wall time of earlier, interrupted runs of the stage (resumed from a checkpoint), s.
fn run_stage(job: &PrepareJob, k: usize, prev: &Packing) -> Result<(System, u64, f64), String> {
    let (mut sys, mut c, _) = loaded(job, prev);
    let names = stage_names(job.method);
    let bar = stage_bar(job, k, names[k]);
    let s = &job.settings;
    let (steps, earlier_s) = match (k, job.method) {
        (1, _) => compress(
            job,
            &mut sys,
            &mut c,
            &bar,
            (s.gas_rate, SHARED_STEP_PRESSURE),
            |st| st.phi >= s.phi_stop,
        )
        .map(|n| (n, 0.0))?,
        (2, _) => (relax_below_rcp(job, &mut sys, &mut c, &bar)?, 0.0),
        (3, _) => compress(
            job,
            &mut sys,
            &mut c,
            &bar,
            (s.jam_rate, job.pressure),
            |st| st.pressure >= s.handoff * job.pressure,
        )
        .map(|n| (n, 0.0))?,
        (4, Method::Servo) => (servo(job, &mut sys, &mut c, &bar)?, 0.0),
        (4, Method::Fire) => fire_steps(job, &mut sys, &mut c, &bar)?,
        _ => unreachable!("five stages"),
    };
    bar.finish_and_clear();
    Ok((sys, steps, earlier_s))
}

fn stage_bar(job: &PrepareJob, k: usize, name: &str) -> ProgressBar {
    let bar = if job.progress {
        ProgressBar::new_spinner()
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{prefix} {spinner} {elapsed_precise} {pos} steps ({per_sec}) {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_spinner()),
    );
    bar.set_prefix(format!(
        "prepare p={:.3e} Pa stage {k}/4 {name}",
        job.pressure
    ));
    bar
}

/// What a stage watches, measured every few steps.
#[derive(Debug, Clone, Copy)]
struct Watch {
    phi: f64,
    pressure: f64,
    z: f64,
    overlap_ratio: f64,
    imbalance: f64,
    /// Kinetic energy per grain over mean elastic energy per contact (infinite with no contacts).
    ke_ratio: f64,
}

fn watch(sys: &System, c: &Contacts<Hertz>) -> Watch {
    let stress = measure::stress_tensor(sys, c);
    let (e_el, nc) = measure::normal_elastic_energy(sys, c);
    let ke = measure::kinetic_energy(sys, false) / sys.len() as f64;
    Watch {
        phi: measure::packing_fraction(sys),
        pressure: stress.trace() / 3.0,
        z: 2.0 * nc as f64 / sys.len() as f64,
        overlap_ratio: measure::mean_overlap_ratio(sys, c),
        imbalance: measure::imbalance(sys, c),
        ke_ratio: if nc > 0 && e_el > 0.0 {
            ke / (e_el / nc as f64)
        } else {
            f64::INFINITY
        },
    }
}

fn show(bar: &ProgressBar, steps: u64, w: &Watch) {
    bar.set_position(steps);
    bar.set_message(format!(
        "phi {:.4} p {:.3e} Pa Z {:.2} imbalance {:.1e}",
        w.phi, w.pressure, w.z, w.imbalance
    ));
}

/// The stable time step: `dt_factor` of the smaller of the current stiffest contact's limit and
/// the limit estimated for contacts carrying four times the mean force at the target pressure.
fn time_step(job: &PrepareJob, sys: &System, c: &Contacts<Hertz>, p: f64) -> f64 {
    step_for(job, frictionless_dt_crit(sys, c), p)
}

/// The stable time step for a current stable limit `dt_crit` (see `time_step`).
fn step_for(job: &PrepareJob, dt_crit: f64, p: f64) -> f64 {
    job.settings.dt_factor * dt_crit.min(estimated_dt_crit_for(p, &job.material, job.radii))
}

/// The pressure the shared stages size their time step for (they do not know the target), Pa.
const SHARED_STEP_PRESSURE: f64 = 1e6;

/// The stable limit at the target pressure: mean contact force f = (4/3) pi r^2 p / (Z phi) with
/// Z = 6, phi = 0.64 (from p = Z phi f d / (6 V_grain)), times four for the stiffest contact.
pub fn estimated_dt_crit_for(p: f64, m: &Material, radii: [f64; 2]) -> f64 {
    let (rs, rl) = (radii[0].min(radii[1]), radii[0].max(radii[1]));
    let f = 4.0 * 4.0 / 3.0 * std::f64::consts::PI * rl * rl * p / (6.0 * 0.64);
    let r_star = 0.5 * rl;
    let delta = (f / (4.0 / 3.0 * m.e_star() * r_star.sqrt())).powf(2.0 / 3.0);
    let kn = 2.0 * m.e_star() * (r_star * delta).sqrt();
    let mass = m.density * 4.0 / 3.0 * std::f64::consts::PI * rs.powi(3);
    timestep::critical_step(timestep::contact_omega(kn, 0.0, mass, mass))
}

/// Isotropic affine scaling by linear strain `s` (compression positive): x -> (1 - s) x, cell too.
fn scale(sys: &mut System, s: f64) -> Result<(), String> {
    let f = Matrix3::identity() * (1.0 - s);
    sys.pos.par_iter_mut().for_each(|x| *x = f * *x);
    sys.cell.deform(&f)
}

/// One damped velocity-Verlet step during which the cell (and the grains with it) is scaled by
/// linear strain `s`; forces are current on entry and on exit.
fn strained_step(
    sys: &mut System,
    c: &mut Contacts<Hertz>,
    dt: f64,
    damping: Damping,
    s: f64,
) -> Result<(), String> {
    kick_drift::<Hertz>(sys, dt, damping);
    if s != 0.0 {
        scale(sys, s)?;
    }
    sys.compute_forces(c, dt, true);
    half_kick::<Hertz>(sys, dt, damping);
    Ok(())
}

const CHECK_EVERY: u64 = 10;
const DT_EVERY: u64 = 200;

fn damping(job: &PrepareJob) -> Damping {
    Damping::Viscous {
        gamma: job.settings.gamma,
    }
}

fn over_budget(job: &PrepareJob, what: &str, steps: u64, w: &Watch) -> String {
    format!(
        "{what}: no end after {steps} steps (phi {:.4}, p {:.3e} Pa, imbalance {:.2e}); raise \
         prepare.max_steps or change the rates",
        w.phi, w.pressure, w.imbalance
    ) + &format!(" [target {:.3e} Pa]", job.pressure)
}

/// A damped stage: checks every `CHECK_EVERY` steps, where `next` sees the watched state, the
/// steps so far and the time step, and says the linear strain per step until the next check, or
/// `None` when the stage is done. The time step follows the stiffest contact at pressure `p_step`
/// (refreshed every `DT_EVERY` steps) and the blow-up guard runs at every check.
fn damped_stage(
    job: &PrepareJob,
    sys: &mut System,
    c: &mut Contacts<Hertz>,
    bar: &ProgressBar,
    p_step: f64,
    mut next: impl FnMut(&Watch, u64, f64) -> Result<Option<f64>, String>,
) -> Result<u64, String> {
    let mut steps = 0;
    let mut dt = time_step(job, sys, c, p_step);
    loop {
        let w = watch(sys, c);
        show(bar, steps, &w);
        let Some(strain) = next(&w, steps, dt)? else {
            return Ok(steps);
        };
        for _ in 0..CHECK_EVERY {
            strained_step(sys, c, dt, damping(job), strain)?;
        }
        steps += CHECK_EVERY;
        guard(sys, steps)?;
        if steps % DT_EVERY == 0 {
            dt = time_step(job, sys, c, p_step);
        }
    }
}

/// Damped compression at a constant strain rate until `done`.
fn compress(
    job: &PrepareJob,
    sys: &mut System,
    c: &mut Contacts<Hertz>,
    bar: &ProgressBar,
    (rate, p_step): (f64, f64),
    done: impl Fn(&Watch) -> bool,
) -> Result<u64, String> {
    damped_stage(job, sys, c, bar, p_step, |w, steps, dt| {
        if done(w) {
            return Ok(None);
        }
        if w.phi > job.settings.phi_max {
            return Err(format!(
                "compression passed phi_max = {} without reaching {:.3e} Pa (raise [prepare] \
                 phi_max or lower handoff)",
                job.settings.phi_max,
                job.settings.handoff * job.pressure
            ));
        }
        if steps >= job.settings.max_steps {
            return Err(over_budget(job, "compression", steps, w));
        }
        Ok(Some(rate * dt))
    })
}

fn guard(sys: &System, steps: u64) -> Result<(), String> {
    match find_blowup(sys, steps) {
        Some(b) => Err(b.to_string()),
        None => Ok(()),
    }
}

/// Damped relaxation at fixed cell below RCP until the pressure is ~0 or the state is static.
fn relax_below_rcp(
    job: &PrepareJob,
    sys: &mut System,
    c: &mut Contacts<Hertz>,
    bar: &ProgressBar,
) -> Result<u64, String> {
    let s = &job.settings;
    damped_stage(job, sys, c, bar, SHARED_STEP_PRESSURE, |w, steps, _| {
        let zero = w.pressure < s.zero_pressure * job.pressure;
        let done = zero || w.imbalance < s.tol_imbalance || steps >= s.max_steps;
        Ok((!done).then_some(0.0))
    })
}

/// Whether a watched state is the static target.
fn at_target(job: &PrepareJob, w: &Watch) -> bool {
    let s = &job.settings;
    ((w.pressure - job.pressure) / job.pressure).abs() < s.tol_pressure
        && w.imbalance < s.tol_imbalance
        && w.ke_ratio < s.ke_fraction
}

/// The paper's servo: each check sets the strain rate from the pressure error (the strain that
/// would close it affinely, spread over `servo_tau` steps, capped at `servo_rate_max`).
fn servo(
    job: &PrepareJob,
    sys: &mut System,
    c: &mut Contacts<Hertz>,
    bar: &ProgressBar,
) -> Result<u64, String> {
    let s = &job.settings;
    damped_stage(job, sys, c, bar, job.pressure, |w, steps, dt| {
        if at_target(job, w) {
            return Ok(None);
        }
        if steps >= s.max_steps {
            return Err(over_budget(job, "servo", steps, w));
        }
        let err = (job.pressure - w.pressure) / job.pressure;
        let cap = s.servo_rate_max * dt;
        Ok(Some(if w.overlap_ratio > 0.0 {
            (err * w.overlap_ratio / (1.5 * s.servo_tau)).clamp(-cap, cap)
        } else {
            cap
        }))
    })
}

/// How a FIRE relaxation at fixed cell ended.
#[derive(Debug, Clone, Copy, PartialEq)]
enum FireEnd {
    Static,
    Unjammed,
}

/// FIRE checks the pressure (an unjammed state) only every this many checks of the imbalance: a
/// stress pass costs several force steps, and an unjamming found 100 steps late loses nothing.
const PRESSURE_EVERY: u64 = 10;

/// The FIRE stage as it runs: its progress, the index of its last checkpoint and its clock.
struct FireRun {
    at: FireProgress,
    index: u64,
    t0: Instant,
    earlier_s: f64,
    /// Neighbour-list builds of the systems replaced at checkpoints in this run.
    builds_before: u64,
    /// Largest FIRE step over the stable limit of the current stiffest contact at the checks
    /// since the last scaling step (as the step was before the check capped it).
    step_over_limit: f64,
    beat: Beat,
}

/// Where the last heartbeat line left the run.
struct Beat {
    at: Instant,
    steps: u64,
    builds: u64,
}

/// Seconds between heartbeat lines inside a long relaxation.
const BEAT_S: f64 = 60.0;

impl FireRun {
    /// Wall time of the stage so far, interrupted runs included, s.
    fn wall_s(&self) -> f64 {
        self.earlier_s + self.t0.elapsed().as_secs_f64()
    }

    /// Neighbour-list builds and FIRE steps per second since the last heartbeat line, which
    /// this starts anew; `steps` counts the stage's FIRE steps so far.
    fn beat(&mut self, sys: &System, steps: u64) -> String {
        let builds = self.builds_before + sys.nl.builds;
        let s = self.beat.at.elapsed().as_secs_f64();
        let line = format!(
            "{} list builds, {:.0} steps/s since the last line",
            builds - self.beat.builds,
            (steps - self.beat.steps) as f64 / s.max(1e-9)
        );
        self.beat = Beat {
            at: Instant::now(),
            steps,
            builds,
        };
        line
    }
}

/// FIRE at fixed cell until static or unjammed, from rest or from where a checkpoint caught the
/// relaxation; returns the end and the steps of the relaxation.
fn fire_relax(
    job: &PrepareJob,
    sys: &mut System,
    c: &mut Contacts<Hertz>,
    bar: &ProgressBar,
    run: &mut FireRun,
) -> Result<(FireEnd, u64), String> {
    let s = &job.settings;
    let (mut fire, mut steps) = match run.at.relaxing.take() {
        Some(r) => (r.fire, r.steps),
        None => {
            sys.vel.iter_mut().for_each(|v| v.fill(0.0));
            sys.compute_forces(c, 0.0, false);
            let dt = time_step(job, sys, c, job.pressure);
            (Fire::new(dt, dt * FIRE_DT_MAX), 0)
        }
    };
    loop {
        let imbalance = measure::imbalance(sys, c);
        if imbalance < s.tol_imbalance {
            return Ok((FireEnd::Static, steps));
        }
        // contacts stiffen as the relaxation goes: FIRE's largest step follows the stable limit
        // (at N = 1e5 a step fixed at the start reached 3.4x the limit of the stiffest contact,
        // and single grains oscillated at 10 m/s, rebuilding the neighbour list every step)
        let dt_crit = frictionless_dt_crit(sys, c);
        run.step_over_limit = run.step_over_limit.max(fire.dt / dt_crit);
        fire.dt_max = FIRE_DT_MAX * step_for(job, dt_crit, job.pressure);
        fire.dt = fire.dt.min(fire.dt_max);
        if steps % (PRESSURE_EVERY * CHECK_EVERY) == 0 {
            let p = measure::stress_tensor(sys, c).trace() / 3.0;
            if p < s.zero_pressure * job.pressure {
                return Ok((FireEnd::Unjammed, steps));
            }
        }
        if run.at.steps + steps >= s.max_steps {
            return Err(over_budget(
                job,
                "FIRE relaxation",
                run.at.steps + steps,
                &watch(sys, c),
            ));
        }
        for _ in 0..CHECK_EVERY {
            fire.step(sys, c);
        }
        steps += CHECK_EVERY;
        guard(sys, run.at.steps + steps)?;
        let at_checkpoint = steps % job.checkpoint_every == 0;
        if at_checkpoint {
            run.at.relaxing = Some(Relaxing { steps, fire });
            checkpoint(job, sys, c, run)?;
            let r = run.at.relaxing.take().expect("a relaxation's checkpoint");
            (fire, steps) = (r.fire, r.steps);
        }
        if job.progress && (at_checkpoint || run.beat.at.elapsed().as_secs_f64() >= BEAT_S) {
            let beat = run.beat(sys, run.at.steps + steps);
            let which = if at_checkpoint {
                format!(" (checkpoint {})", run.index)
            } else {
                String::new()
            };
            say(
                job,
                bar,
                format!(
                    "relaxing after scaling step {}: {steps} FIRE steps, imbalance \
                     {imbalance:.1e}, {beat}, {:.0} s{which}",
                    run.at.scalings,
                    run.wall_s()
                ),
            );
        }
    }
}

/// Write the next checkpoint and go on from it as read back (progress included).
fn checkpoint(
    job: &PrepareJob,
    sys: &mut System,
    c: &mut Contacts<Hertz>,
    run: &mut FireRun,
) -> Result<(), String> {
    run.index += 1;
    run.at.wall_s = run.wall_s();
    run.builds_before += sys.nl.builds;
    let ck = fire_checkpoint::write(
        &job.dir,
        run.index,
        &fingerprint(job, 4),
        sys.to_packing(Map::new()),
        &sys.vel,
        &run.at,
    )?;
    restore(job, sys, c, &ck);
    run.at = ck.progress;
    Ok(())
}

/// The grains, velocities (at rest after a scaling step) and forces of a checkpoint.
/// (The frictionless Hertz law does not read velocities, so they are set after the forces.)
fn restore(job: &PrepareJob, sys: &mut System, c: &mut Contacts<Hertz>, ck: &Checkpoint) {
    let order;
    (*sys, *c, order) = loaded(job, &ck.packing);
    if let Some(v) = &ck.vel {
        sys.vel = order.iter().map(|&i| v[i]).collect();
    }
}

/// A packing as a system at rest, with its contacts and forces evaluated, and the order in which
/// the system lists the packing's grains: Morton order, so that grains near in space are near in
/// memory (1.4x faster FIRE steps at N = 1e5 than in the order of the random gas).
fn loaded(job: &PrepareJob, p: &Packing) -> (System, Contacts<Hertz>, Vec<usize>) {
    let order = morton_order(&p.cell, &p.pos);
    let mut sys = System::from_packing(&p.reordered(&order), &job.material, skin(job));
    let mut c = law(job);
    sys.compute_forces(&mut c, 0.0, false);
    (sys, c, order)
}

/// A line on stderr about the FIRE stage (with `progress`), so a long stage shows where it stands
/// even where no progress bar is drawn.
fn say(job: &PrepareJob, bar: &ProgressBar, what: String) {
    if !job.progress {
        return;
    }
    let line = format!("prepare p={:.3e} Pa stage 4/4 fire: {what}", job.pressure);
    if bar.is_hidden() {
        eprintln!("{line}");
    } else {
        bar.println(line);
    }
}

/// Quasi-static scaling steps: relax by FIRE, then scale the cell by the strain that would bring
/// the static pressure to the target affinely (Hertz: p ~ delta^(3/2)), capped at one mean overlap
/// either way; an unjammed state is compressed by half `unjam_growth` target mean overlaps, and
/// each further unjammed try by `unjam_growth` times the last. Checkpoints after each scaling
/// step and inside long relaxations (`fire_checkpoint`) let a killed stage resume where it was.
/// Returns the FIRE steps and the wall time of earlier, interrupted runs of the stage.
fn fire_steps(
    job: &PrepareJob,
    sys: &mut System,
    c: &mut Contacts<Hertz>,
    bar: &ProgressBar,
) -> Result<(u64, f64), String> {
    let s = &job.settings;
    let mut run = FireRun {
        at: FireProgress {
            scalings: 0,
            steps: 0,
            unjam_strain: target_overlap_ratio(job),
            wall_s: 0.0,
            relaxing: None,
        },
        index: 0,
        t0: Instant::now(),
        earlier_s: 0.0,
        builds_before: 0,
        step_over_limit: 0.0,
        beat: Beat {
            at: Instant::now(),
            steps: 0,
            builds: 0,
        },
    };
    if let Some(ck) = fire_checkpoint::latest(&job.dir, &fingerprint(job, 4))? {
        restore(job, sys, c, &ck);
        run.index = ck.index;
        run.earlier_s = ck.progress.wall_s;
        run.at = ck.progress;
        run.beat.steps = run.at.steps + run.at.relaxing.as_ref().map_or(0, |r| r.steps);
    }
    loop {
        let (end, n) = fire_relax(job, sys, c, bar, &mut run)?;
        run.at.steps += n;
        run.at.wall_s = run.wall_s();
        sys.vel.iter_mut().for_each(|v| v.fill(0.0));
        let w = watch(sys, c);
        show(bar, run.at.steps, &w);
        let beat = run.beat(sys, run.at.steps);
        let at = &run.at;
        say(
            job,
            bar,
            format!(
                "scaling step {}, {} FIRE steps (+{n}), {beat}, FIRE step up to {:.3} x the \
                 stable limit, {:.0} s: phi {:.5} p {:.4e} Pa Z {:.3} imbalance {:.1e}",
                at.scalings,
                at.steps,
                run.step_over_limit,
                at.wall_s,
                w.phi,
                w.pressure,
                w.z,
                w.imbalance
            ),
        );
        run.step_over_limit = 0.0;
        if end == FireEnd::Static
            && ((w.pressure - job.pressure) / job.pressure).abs() < s.tol_pressure
        {
            return Ok((run.at.steps, run.earlier_s));
        }
        let strain = if end == FireEnd::Unjammed || w.pressure <= 0.0 {
            // each unjammed try compresses `unjam_growth` times as far as the last
            run.at.unjam_strain *= s.unjam_growth;
            0.5 * run.at.unjam_strain
        } else {
            let r = w.overlap_ratio;
            (r * ((job.pressure / w.pressure).powf(2.0 / 3.0) - 1.0)).clamp(-r, r)
        };
        scale(sys, strain)?;
        run.at.scalings += 1;
        checkpoint(job, sys, c, &mut run)?;
    }
}

/// Mean overlap ratio delta / (r_i + r_j) expected at the target pressure (Z = 6, phi = 0.64).
fn target_overlap_ratio(job: &PrepareJob) -> f64 {
    let r = 0.5 * (job.radii[0] + job.radii[1]);
    let f = 4.0 / 3.0 * std::f64::consts::PI * r * r * job.pressure / (6.0 * 0.64);
    let delta = (f / (4.0 / 3.0 * job.material.e_star() * (0.5 * r).sqrt())).powf(2.0 / 3.0);
    delta / (2.0 * r)
}

/// The final packing with its sidecar: protocol, measured state and stages.
fn final_packing(
    job: &PrepareJob,
    last: &Packing,
    stages: &[StageRecord],
) -> Result<Packing, String> {
    let (sys, c, _) = loaded(job, last);
    let snap = measure::snapshot(&sys, &c);
    let s = &job.settings;
    let mut meta = Map::new();
    meta.insert(
        "protocol".into(),
        json!(format!(
            "crossdem prepare: frictionless Hertz gas at phi {} compressed at {} 1/s to phi {} \
             (below RCP), relaxed, compressed at {} 1/s past RCP to {} of the target, then {} \
             to p = {:e} Pa (viscous damping gamma = {:e} 1/s)",
            s.phi_gas,
            s.gas_rate,
            s.phi_stop,
            s.jam_rate,
            s.handoff,
            job.method.name(),
            job.pressure,
            s.gamma
        )),
    );
    meta.insert("method".into(), json!(job.method));
    meta.insert("n".into(), json!(job.n));
    meta.insert("seed".into(), json!(job.seed));
    meta.insert("radii".into(), json!(job.radii));
    meta.insert("material".into(), json!(job.material));
    meta.insert("target_pressure".into(), json!(job.pressure));
    meta.insert("settings".into(), json!(s));
    meta.insert("phi".into(), json!(snap.phi));
    meta.insert("z".into(), json!(snap.z));
    meta.insert("z_no_rattlers".into(), json!(snap.z_no_rattlers));
    meta.insert("rattlers".into(), json!(snap.rattlers));
    meta.insert("contacts".into(), json!(snap.contacts));
    meta.insert("pressure".into(), json!(snap.pressure));
    meta.insert("stress".into(), json!(measure::rows(&snap.stress)));
    meta.insert("imbalance".into(), json!(snap.imbalance));
    meta.insert("stages".into(), json!(stages));
    meta.insert(
        "steps_total".into(),
        json!(stages.iter().map(|s| s.steps).sum::<u64>()),
    );
    meta.insert(
        "wall_s".into(),
        json!(stages.iter().map(|s| s.wall_s).sum::<f64>()),
    );
    Ok(Packing {
        meta,
        ..last.clone()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn job(settings: PrepareSettings) -> PrepareJob {
        let mut j = PrepareJob::paper(100, 1e6, 1, Method::Fire, PathBuf::from("unused"));
        j.settings = settings;
        j
    }

    #[test]
    fn unjam_growth_is_a_setting_of_the_fire_stage_alone() {
        let plain = job(PrepareSettings::default());
        let grown = job(PrepareSettings {
            unjam_growth: 3.0,
            ..PrepareSettings::default()
        });
        for k in 0..4 {
            assert_eq!(fingerprint(&plain, k), fingerprint(&grown, k), "stage {k}");
        }
        assert_ne!(fingerprint(&plain, 4), fingerprint(&grown, 4));
        // at its default the key is left out, so files written before it existed stay valid
        assert!(!fingerprint(&plain, 4).contains("unjam_growth"));
        assert!(serde_json::to_string(&plain.settings)
            .unwrap()
            .contains("\"unjam_growth\":2.0"));
        assert!(fingerprint(&grown, 4).contains("\"unjam_growth\":3.0"));
        let bad = PrepareSettings {
            unjam_growth: 1.0,
            ..PrepareSettings::default()
        };
        assert_eq!(bad.validate().unwrap_err().0, "unjam_growth");
        assert!(grown.settings.validate().is_ok());
    }
}
