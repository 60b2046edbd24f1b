//! What a preparation records: each stage's record in its file, and the final packing's metadata
//! (protocol, measured state, stages).

use super::state::{law, loaded};
use super::{Method, PrepareJob};
use crate::io::{Packing, PackingFile};
use crate::measure;
use crate::physics::Hertz;
use crate::system::{Contacts, System};
use anyhow::anyhow;
use serde::{Deserialize, Serialize};
use serde_json::{json, Map};
use std::path::Path;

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
    /// What the stage chose and did, where it says (`minimize`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub detail: Option<serde_json::Value>,
}

/// Stop the grains, re-evaluate forces, write the stage file and read it back; `run` is the
/// stage's name, steps, wall time (s) and detail.
pub(super) fn finish_stage(
    job: &PrepareJob,
    sys: &System,
    run: (&str, u64, f64, Option<serde_json::Value>),
    fingerprint: &str,
    path: &Path,
) -> anyhow::Result<(Packing, StageRecord)> {
    let (name, steps, wall_s, detail) = run;
    let (sys, c) = at_rest(job, sys);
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
        detail,
    };
    let mut meta = Map::new();
    meta.insert("job".into(), fingerprint.into());
    meta.insert("stage".into(), serde_json::to_value(&rec)?);
    sys.to_packing(meta)
        .write(path)
        .map_err(|e| anyhow!("{}: {e}", path.display()))?;
    let back = Packing::read(path)?;
    Ok((back, rec))
}

/// A copy of `sys` stopped, with its forces re-evaluated on a fresh list (as a stage file records
/// it).
fn at_rest(job: &PrepareJob, sys: &System) -> (System, Contacts<Hertz>) {
    let mut sys = sys.clone();
    let mut c = law(job);
    sys.vel.iter_mut().for_each(|v| v.fill(0.0));
    sys.compute_forces(&mut c, 0.0, false);
    (sys, c)
}

/// `sys` as the final packing will be read back from its stage file (written as [`finish_stage`]
/// writes it, loaded as [`final_packing`] loads it). Each wrap of the positions into the cell on
/// the way (a round trip through fractional coordinates) moves them by about eps L, which near
/// jamming moves the imbalance: a 10^4-grain packing at 0.1 MPa balanced to 7.3e-11 read back at
/// 1.19e-10.
pub(super) fn read_back(job: &PrepareJob, sys: &System) -> (System, Contacts<Hertz>) {
    let (sys, _) = at_rest(job, sys);
    let (back, c, _) = loaded(job, &sys.to_packing(Map::new()));
    (back, c)
}

/// The final packing with its sidecar: protocol, measured state and stages.
pub(super) fn final_packing(
    job: &PrepareJob,
    last: &Packing,
    stages: &[StageRecord],
) -> anyhow::Result<Packing> {
    let (sys, c, _) = loaded(job, last);
    let snap = measure::snapshot(&sys, &c);
    let s = &job.settings;
    let mut meta = Map::new();
    let protocol = if job.method == Method::Minimize {
        format!(
            "crossdem prepare: frictionless Hertz gas at phi {} jammed by FIRE on the grains and \
             the cell strain at a pressure far above jamming, relaxed so at tenfold lower \
             pressures in turn, then FIRE and Newton steps to p = {:e} Pa",
            s.phi_gas, job.pressure
        )
    } else {
        format!(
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
        )
    };
    meta.insert("protocol".into(), json!(protocol));
    meta.insert("method".into(), json!(job.method));
    meta.insert("n".into(), json!(job.n));
    meta.insert("seed".into(), json!(job.seed));
    meta.insert("radii".into(), json!(job.radii));
    meta.insert("material".into(), json!(job.material));
    if job.dim == 2 {
        // 2D: pressure and stress in N/m, phi the disks' area fraction
        meta.insert("dim".into(), json!(2));
    }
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
    if let Some(d) = stages.last().and_then(|s| s.detail.clone()) {
        meta.insert(job.method.name().into(), d);
    }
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
