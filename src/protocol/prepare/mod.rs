//! The paper's preparation of a static frictionless packing at a target pressure, in stages
//! (`Stage`):
//!
//! 0. `gas`: N spheres at random non-overlapping positions in a cubic periodic cell (phi_gas);
//! 1. `compress`: slow isotropic compression at a set strain rate to phi_stop, below random close
//!    packing, with the paper's viscous damping;
//! 2. `relax_below_rcp`: relaxation at fixed cell, recording that p and Z fall to ~0;
//! 3. `compress_past_rcp`: compression at a slower rate until the (dynamic) pressure first reaches
//!    a fraction of the target;
//! 4. `servo` (the paper's: the strain rate follows the pressure error, damped dynamics, until
//!    static equilibrium), `fire` (quasi-static cell scaling steps, each relaxed by FIRE at fixed
//!    cell, approaching the target from below) or `minimize` (from the gas, stages 1-3 passing it
//!    on unchanged: FIRE 2.0 on the grains and the cell strain under a pressure far above
//!    jamming, then under tenfold lower ones down to the target, then Newton steps with the exact
//!    solver's Hessian).
//!
//! Each stage ends with the grains at rest and writes its state atomically to `DIR/stages/`; the
//! next stage starts from that file, so a killed run resumes at the last finished stage and gives
//! the same bits as one that was never stopped. The FIRE stage, hours long at N = 10^5, also
//! writes checkpoints after each scaling step and inside long relaxations (`checkpoint`) and
//! goes on from the state read back from each, so it resumes there with the same bits.
//! Each stage and checkpoint lists the grains in Morton order of the state it starts from (ids
//! kept), so the files' rows are not in id order.
//!
//! This file runs the stages and resumes them; `settings` holds the job and its fingerprints,
//! `gas` the first stage, `damped` the damped stages (compressions, relaxation, servo), `fire`
//! the FIRE stage, `minimize` the minimisation stage, `checkpoint` the FIRE stage's checkpoints, `record` the stage records and the final
//! packing's metadata, `state` what every stage shares (loading, watching, time step, guards),
//! `progress` what it reports as it runs.

pub mod checkpoint;
mod damped;
mod fire;
mod gas;
mod minimize;
mod plane;
mod progress;
mod record;
mod settings;
mod skin;
mod state;

pub use record::StageRecord;
pub use settings::{Method, PrepareJob, PrepareSettings};
pub use state::estimated_dt_crit_for;

use crate::io::{Packing, PackingFile};
use crate::system::System;
use anyhow::anyhow;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// A stage of the preparation, in the order they run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Stage {
    /// Random non-overlapping positions.
    Gas,
    /// Damped compression to phi_stop, below random close packing.
    Compress,
    /// Damped relaxation at fixed cell below random close packing.
    RelaxBelowRcp,
    /// Damped compression past random close packing to a fraction of the target.
    CompressPastRcp,
    /// The method's stage to the target pressure (servo or FIRE).
    Target,
}

impl Stage {
    /// Every stage, in order.
    pub const ALL: [Stage; 5] = [
        Stage::Gas,
        Stage::Compress,
        Stage::RelaxBelowRcp,
        Stage::CompressPastRcp,
        Stage::Target,
    ];

    /// Its place in the order (0 to 4), as in its file name.
    pub const fn index(self) -> usize {
        self as usize
    }

    /// Its name (the last stage is named after the method).
    pub fn name(self, method: Method) -> &'static str {
        match self {
            Stage::Gas => "gas",
            Stage::Compress => "compress",
            Stage::RelaxBelowRcp => "relax_below_rcp",
            Stage::CompressPastRcp => "compress_past_rcp",
            Stage::Target => method.name(),
        }
    }

    /// Whether it depends on neither the target pressure nor the method (see `SHARED_STAGES`).
    pub fn is_shared(self) -> bool {
        self.index() <= SHARED_STAGES
    }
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
    Stage::ALL.map(|s| s.name(method))
}

/// Stage files in `dir/stages/`.
pub fn stage_path(dir: &Path, index: usize, name: &str) -> PathBuf {
    dir.join("stages").join(format!("{index}-{name}.csv"))
}

/// Stages up to this index do not depend on the target pressure or the method, so preparations
/// at several pressures can share them (copy their files into each folder).
pub const SHARED_STAGES: usize = Stage::RelaxBelowRcp.index();

/// Run (or resume) a preparation; `Ok(None)` when stopped early by `stop_after`. It runs inside
/// a rayon pool of the current thread count, so the many small parallel loops of a step run on the
/// pool's threads instead of waking them from outside at every loop.
pub fn prepare(job: &PrepareJob) -> anyhow::Result<Option<Prepared>> {
    crate::parallel::in_pool(|| prepare_here(job))
}

fn prepare_here(job: &PrepareJob) -> anyhow::Result<Option<Prepared>> {
    job.settings
        .validate_in(job.dim)
        .map_err(|(k, m)| anyhow!("{k}: {m}"))?;
    let mut stages: Vec<StageRecord> = Vec::new();
    let mut current: Option<Packing> = None;
    for stage in Stage::ALL {
        let name = stage.name(job.method);
        let fingerprint = settings::fingerprint(job, stage);
        let path = stage_path(&job.dir, stage.index(), name);
        let (packing, rec) = match finished(job, &path, &fingerprint)? {
            Some(x) => x,
            None => {
                let t0 = Instant::now();
                let (sys, steps, earlier_s, detail) = match current.as_ref() {
                    None => (gas::gas(job)?, 0, 0.0, None),
                    Some(prev) => run_stage(job, stage, prev)?,
                };
                let wall_s = earlier_s + t0.elapsed().as_secs_f64();
                let (p, rec) = record::finish_stage(
                    job,
                    &sys,
                    (name, steps, wall_s, detail),
                    &fingerprint,
                    &path,
                )?;
                if stage == Stage::Target {
                    checkpoint::remove_all(&job.dir);
                }
                (p, rec)
            }
        };
        stages.push(rec);
        current = Some(packing);
        if job.stop_after == Some(stage) {
            return Ok(None);
        }
    }
    let last = current.expect("five stages ran");
    let path = job.dir.join("packing.csv");
    let packing = record::final_packing(job, &last, &stages)?;
    packing
        .write(&path)
        .map_err(|e| anyhow!("{}: {e}", path.display()))?;
    Ok(Some(Prepared {
        packing,
        path,
        stages,
    }))
}

/// The stage file at `path` and its record, marked resumed, when an earlier run finished it; an
/// error when it belongs to another job.
fn finished(
    job: &PrepareJob,
    path: &Path,
    fingerprint: &str,
) -> anyhow::Result<Option<(Packing, StageRecord)>> {
    if !path.exists() {
        return Ok(None);
    }
    let p = Packing::read(path)?;
    if p.meta.get("job") != Some(&Value::String(fingerprint.to_string())) {
        return Err(anyhow!(
            "{} belongs to another preparation (different N, pressure, seed, method or \
             settings): use another --out or delete {}",
            path.display(),
            job.dir.join("stages").display()
        ));
    }
    let mut rec: StageRecord =
        serde_json::from_value(p.meta.get("stage").cloned().unwrap_or(Value::Null))
            .map_err(|e| anyhow!("{}: unreadable stage record: {e}", path.display()))?;
    rec.resumed = true;
    Ok(Some((p, rec)))
}

/// What a stage run returns: the state, the steps, the wall time of earlier, interrupted runs of
/// the stage (resumed from a checkpoint), s, and what the stage chose and did (`minimize`).
type StageRun = (System, u64, f64, Option<Value>);

/// Run a stage after the gas from the previous stage's packing.
fn run_stage(job: &PrepareJob, stage: Stage, prev: &Packing) -> anyhow::Result<StageRun> {
    let (mut sys, mut c, _) = state::loaded(job, prev);
    progress::start_stage(job, stage.index(), stage.name(job.method));
    let s = &job.settings;
    let (steps, earlier_s) = match (stage, job.method) {
        (Stage::Gas, _) => unreachable!("the gas is made, not run from a packing"),
        // the minimisation starts from the gas: stages 1-3 pass it on
        (_, Method::Minimize) if stage != Stage::Target => (0, 0.0),
        (Stage::Compress, _) => damped::compress(
            job,
            &mut sys,
            &mut c,
            (s.gas_rate, state::shared_step_pressure(job)),
            |st| st.phi >= s.phi_stop,
        )
        .map(|n| (n, 0.0))?,
        (Stage::RelaxBelowRcp, _) => (damped::relax_below_rcp(job, &mut sys, &mut c)?, 0.0),
        (Stage::CompressPastRcp, _) => {
            damped::compress(job, &mut sys, &mut c, (s.jam_rate, job.pressure), |st| {
                st.pressure >= s.handoff * job.pressure
            })
            .map(|n| (n, 0.0))?
        }
        (Stage::Target, Method::Servo) => (damped::servo(job, &mut sys, &mut c)?, 0.0),
        (Stage::Target, Method::Fire) => fire::fire_steps(job, &mut sys, &mut c)?,
        (Stage::Target, Method::Minimize) => {
            let (steps, detail) = minimize::minimize(job, &mut sys, &mut c)?;
            job.progress.finish();
            return Ok((sys, steps, 0.0, Some(serde_json::to_value(detail)?)));
        }
    };
    job.progress.finish();
    Ok((sys, steps, earlier_s, None))
}
