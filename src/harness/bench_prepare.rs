//! The bench's `prepare` stage on crossdem's side: the gas of the bench's own preparation, the
//! scene the reference codes get from it, and crossdem's preparation library call from that gas
//! to the final packing, timed (time to solution).

use super::bench::{peak_rss_bytes, reset_peak_rss};
use crate::codes::bench::{CodeRun, CodeTiming, PrepareScene};
use crate::io::{Packing, PackingFile};
use crate::measure::{imbalance, stress_tensor};
use crate::physics::Hertz;
use crate::progress::silent;
use crate::protocol::prepare::{
    estimated_dt_crit_for, prepare, stage_path, Method, PrepareJob, Stage,
};
use crate::system::{Contacts, System};
use anyhow::{anyhow, Context};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The method of the bench's preparations (its own packing and crossdem's `prepare` row):
/// FIRE with the cell under the target pressure, then Newton steps; measured against `fire` and
/// `servo` at N = 300 to 2000 (1 MPa), the fastest of the three at N >= 1000 and as fast at 300.
pub const METHOD: Method = Method::Minimize;

/// The pressure below which the reference codes' time step is sized for 1 MPa, as the shared
/// stages of crossdem's preparation size theirs (they pass through such dynamic pressures).
const STEP_PRESSURE: f64 = 1e6;

/// The gas file of `job` (its stage 0).
fn gas_path(job: &PrepareJob) -> PathBuf {
    stage_path(&job.dir, Stage::Gas.index(), Stage::Gas.name(job.method))
}

/// The `prepare` stage's scene of `job`: its gas (made in `job.dir` when not there yet), target
/// and tolerances (`[prepare]` `tol_pressure`, `tol_imbalance`), rates and damping.
pub fn prepare_scene(job: &PrepareJob) -> anyhow::Result<PrepareScene> {
    let mut gas_only = job.clone();
    gas_only.stop_after = Some(Stage::Gas);
    prepare(&gas_only)?;
    let path = gas_path(job);
    let gas = Packing::read(&path).with_context(|| format!("the gas {}", path.display()))?;
    let s = &job.settings;
    Ok(PrepareScene {
        gas,
        pressure: job.pressure,
        tol_pressure: s.tol_pressure,
        tol_imbalance: s.tol_imbalance,
        dt: s.dt_factor
            * estimated_dt_crit_for(job.pressure.max(STEP_PRESSURE), &job.material, job.radii),
        gamma: s.gamma,
        gas_rate: s.gas_rate,
        phi_stop: s.phi_stop,
        servo_steps: s.servo_tau,
        max_steps: s.max_steps,
    })
}

/// crossdem's `prepare` row: `job` run in `dir` (emptied first) from the scene's gas to the final
/// packing on the current rayon pool; the time is the library call's, the steps those of every
/// stage after the gas, the final state measured on the packing it wrote.
pub fn crossdem_prepare(
    job: &PrepareJob,
    ps: &PrepareScene,
    dir: &Path,
) -> anyhow::Result<CodeRun> {
    let _ = std::fs::remove_dir_all(dir);
    let mut j = job.clone();
    j.dir = dir.to_path_buf();
    j.stop_after = None;
    j.progress = silent();
    let gas = gas_path(&j);
    std::fs::create_dir_all(gas.parent().expect("a stage file is in stages/"))
        .with_context(|| format!("cannot create {}", dir.display()))?;
    ps.gas
        .write(&gas)
        .map_err(|e| anyhow!("{}: {e}", gas.display()))?;
    reset_peak_rss();
    let t = Instant::now();
    let done = prepare(&j)?.ok_or_else(|| anyhow!("the preparation stopped early"))?;
    let loop_s = t.elapsed().as_secs_f64();
    let p = &done.packing;
    let mut sys = System::from_packing(p, &j.material, 0.1 * p.max_radius());
    let mut c = Contacts::new(Hertz::from_material(&j.material));
    sys.compute_forces(&mut c, 0.0, false);
    Ok(CodeRun {
        timing: CodeTiming {
            loop_s,
            steps: done.stages.iter().skip(1).map(|s| s.steps).sum(),
            pressure: stress_tensor(&sys, &c).trace() / 3.0,
            kinetic: f64::NAN,
            imbalance: imbalance(&sys, &c),
        },
        peak_rss_bytes: peak_rss_bytes(),
    })
}
