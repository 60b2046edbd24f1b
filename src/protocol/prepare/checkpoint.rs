//! Checkpoints inside the FIRE stage of `prepare`, which runs for hours at N = 10^5: one after
//! each quasi-static scaling step (grains at rest) and one every `EVERY` FIRE steps inside a long
//! relaxation (with the velocities and FIRE's own state). Checkpoint K is
//! `stages/4-fire.after-K.csv` with its sidecar (the job's fingerprint and a `fire` record) and,
//! inside a relaxation, `4-fire.after-K.vel.csv`; the CSV is written last, so a checkpoint whose
//! CSV exists is whole, and the one before is removed once the next is written. The stage always
//! goes on from the state read back from its checkpoint, so a run resumed from one gives the same
//! bits as a run never stopped.

use super::fire::FireRun;
use super::settings::fingerprint;
use super::state::loaded;
use super::{PrepareJob, Stage};
use crate::dynamics::RelaxState;
use crate::io::{packing::sidecar_path, write_atomic, Packing, PackingFile};
use crate::physics::Hertz;
use crate::system::{Contacts, System};
use anyhow::anyhow;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// FIRE steps between checkpoints inside one relaxation.
pub const EVERY: u64 = 20_000;

/// Where the FIRE stage stands at a checkpoint: enough to go on from there.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FireProgress {
    /// Scaling steps done.
    pub scalings: u64,
    /// FIRE steps done before the current relaxation.
    pub steps: u64,
    /// Twice the strain of the last unjammed try (the target mean overlap before the first);
    /// grown by `unjam_growth` at each try.
    pub unjam_strain: f64,
    /// Wall time spent in the stage so far, s.
    pub wall_s: f64,
    /// Inside a relaxation: how far it got and FIRE's state (None right after a scaling step).
    #[serde(default)]
    pub relaxing: Option<RelaxState>,
}

/// A checkpoint read back: its index, the grains, their velocities (inside a relaxation) and the
/// progress record.
#[derive(Debug, Clone)]
pub struct Checkpoint {
    /// Its index K.
    pub index: u64,
    /// Positions, radii and cell.
    pub packing: Packing,
    /// Velocities in packing order, m/s (inside a relaxation).
    pub vel: Option<Vec<Vector3<f64>>>,
    /// Where the stage stood.
    pub progress: FireProgress,
}

fn csv_path(dir: &Path, index: u64) -> PathBuf {
    dir.join("stages").join(format!("4-fire.after-{index}.csv"))
}

fn vel_path(dir: &Path, index: u64) -> PathBuf {
    dir.join("stages")
        .join(format!("4-fire.after-{index}.vel.csv"))
}

/// The indices of the checkpoints in `dir/stages/`: of the whole ones (their CSV exists), or
/// with `parts`, of any file of one (a kill can leave a sidecar or velocities alone).
fn indices(dir: &Path, parts: bool) -> Vec<u64> {
    let Ok(entries) = std::fs::read_dir(dir.join("stages")) else {
        return Vec::new();
    };
    let mut v: Vec<u64> = entries
        .filter_map(|e| {
            let name = e.ok()?.file_name().into_string().ok()?;
            let rest = name.strip_prefix("4-fire.after-")?;
            let k = match rest.strip_suffix(".csv") {
                Some(k) if !k.ends_with(".vel") => k,
                _ if parts => rest.split('.').next()?,
                _ => return None,
            };
            k.parse::<u64>().ok()
        })
        .collect();
    v.sort_unstable();
    v.dedup();
    v
}

/// The latest checkpoint in `dir`, if any; an error if it belongs to another job.
pub fn latest(dir: &Path, fingerprint: &str) -> anyhow::Result<Option<Checkpoint>> {
    match indices(dir, false).into_iter().max() {
        Some(k) => read(dir, k, fingerprint).map(Some),
        None => Ok(None),
    }
}

fn read(dir: &Path, index: u64, fingerprint: &str) -> anyhow::Result<Checkpoint> {
    let path = csv_path(dir, index);
    let packing = Packing::read(&path)?;
    if packing.meta.get("job") != Some(&Value::String(fingerprint.to_string())) {
        return Err(anyhow!(
            "{} belongs to another preparation: use another --out or delete it",
            path.display()
        ));
    }
    let progress: FireProgress =
        serde_json::from_value(packing.meta.get("fire").cloned().unwrap_or(Value::Null))
            .map_err(|e| anyhow!("{}: unreadable FIRE progress: {e}", path.display()))?;
    let vel = match progress.relaxing {
        Some(_) => Some(read_vel(&vel_path(dir, index), packing.len())?),
        None => None,
    };
    Ok(Checkpoint {
        index,
        packing,
        vel,
        progress,
    })
}

/// Write checkpoint `index` (velocities only when `progress.relaxing` is set), remove the one
/// before, and return it as read back.
pub fn write(
    dir: &Path,
    index: u64,
    fingerprint: &str,
    packing: Packing,
    vel: &[Vector3<f64>],
    progress: &FireProgress,
) -> anyhow::Result<Checkpoint> {
    let mut meta = Map::new();
    meta.insert("job".into(), fingerprint.into());
    meta.insert("fire".into(), serde_json::to_value(progress)?);
    if packing.dim() == 2 {
        meta.insert("dim".into(), 2.into());
    }
    if progress.relaxing.is_some() {
        let path = vel_path(dir, index);
        write_atomic(&path, vel_csv(vel).as_bytes())
            .map_err(|e| anyhow!("{}: {e}", path.display()))?;
    }
    let path = csv_path(dir, index);
    Packing { meta, ..packing }
        .write(&path)
        .map_err(|e| anyhow!("{}: {e}", path.display()))?;
    for k in indices(dir, true).into_iter().filter(|&k| k < index) {
        remove(dir, k);
    }
    read(dir, index, fingerprint)
}

/// Remove every checkpoint in `dir` (the stage is finished).
pub fn remove_all(dir: &Path) {
    for k in indices(dir, true) {
        remove(dir, k);
    }
}

/// Remove checkpoint `index`, its CSV first (so what is left is never taken for whole).
fn remove(dir: &Path, index: u64) {
    let csv = csv_path(dir, index);
    let _ = std::fs::remove_file(&csv);
    let _ = std::fs::remove_file(sidecar_path(&csv));
    let _ = std::fs::remove_file(vel_path(dir, index));
}

fn vel_csv(vel: &[Vector3<f64>]) -> String {
    let mut s = String::with_capacity(72 * vel.len() + 12);
    s.push_str("vx,vy,vz\n");
    for v in vel {
        let _ = writeln!(s, "{:e},{:e},{:e}", v.x, v.y, v.z);
    }
    s
}

fn read_vel(path: &Path, n: usize) -> anyhow::Result<Vec<Vector3<f64>>> {
    let text = std::fs::read_to_string(path).map_err(|e| anyhow!("{}: {e}", path.display()))?;
    let mut lines = text.lines();
    if lines.next() != Some("vx,vy,vz") {
        return Err(anyhow!(
            "{}: line 1: expected header vx,vy,vz",
            path.display()
        ));
    }
    let vel: Vec<Vector3<f64>> = lines
        .enumerate()
        .map(|(i, l)| {
            let v: Vec<f64> = l
                .split(',')
                .map(|x| x.parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|e| anyhow!("{}: line {}: {e}", path.display(), i + 2))?;
            match v[..] {
                [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok(Vector3::new(x, y, z)),
                _ => Err(anyhow!(
                    "{}: line {}: expected three finite velocities",
                    path.display(),
                    i + 2
                )),
            }
        })
        .collect::<Result<_, _>>()?;
    if vel.len() != n {
        return Err(anyhow!(
            "{}: {} velocities for {n} grains",
            path.display(),
            vel.len()
        ));
    }
    Ok(vel)
}

/// Write the next checkpoint and go on from it as read back (progress included).
pub(super) fn take(
    job: &PrepareJob,
    sys: &mut System,
    c: &mut Contacts<Hertz>,
    run: &mut FireRun,
) -> anyhow::Result<()> {
    run.index += 1;
    run.at.wall_s = run.wall_s();
    run.builds_before += sys.nl.builds;
    let ck = write(
        &job.dir,
        run.index,
        &fingerprint(job, Stage::Target),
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
pub(super) fn restore(
    job: &PrepareJob,
    sys: &mut System,
    c: &mut Contacts<Hertz>,
    ck: &Checkpoint,
) {
    let order;
    (*sys, *c, order) = loaded(job, &ck.packing);
    if let Some(v) = &ck.vel {
        sys.vel = order.iter().map(|&i| v[i]).collect();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::Fire;
    use crate::space::Cell;

    #[test]
    fn a_checkpoint_reads_back_bit_for_bit_and_replaces_the_one_before() {
        let dir = tempfile::tempdir().unwrap();
        let n = 5;
        let x = |i: usize, k: f64| (i as f64 + 0.1 * k).sqrt() * 1e-4 / 3.0;
        let packing = Packing {
            ids: (1..=n as u64).collect(),
            pos: (0..n)
                .map(|i| Vector3::new(x(i, 1.0), x(i, 2.0), x(i, 3.0)))
                .collect(),
            radius: vec![1.05e-4; n],
            cell: Cell::orthorhombic([1e-3, 1.1e-3, 1.2e-3]).unwrap(),
            meta: Map::new(),
        };
        let vel: Vec<Vector3<f64>> = (0..n)
            .map(|i| Vector3::new(-x(i, 4.0), x(i, 5.0) / 7.0, 1e-300 * x(i, 6.0)))
            .collect();
        let mut fire = Fire::new(1.0 / 3.0e7, 4.0 / 3.0e7);
        fire.alpha = 0.1 * 0.99f64.powi(17);
        fire.restarts = 3;
        let at = FireProgress {
            scalings: 2,
            steps: 12_340,
            unjam_strain: 1.0 / 3.0 * 1e-3,
            wall_s: 12.5,
            relaxing: Some(RelaxState { steps: 500, fire }),
        };
        let rest = FireProgress {
            relaxing: None,
            ..at.clone()
        };
        write(dir.path(), 1, "job A", packing.clone(), &vel, &rest).unwrap();
        let back = write(dir.path(), 2, "job A", packing.clone(), &vel, &at).unwrap();
        let got = latest(dir.path(), "job A").unwrap().unwrap();
        for ck in [&back, &got] {
            assert_eq!(ck.index, 2);
            assert_eq!(ck.progress, at);
            assert_eq!(ck.packing.pos, packing.pos);
            assert_eq!(ck.vel.as_deref(), Some(&vel[..]));
        }
        // only the latest is kept; it belongs to one job; a finished stage removes it
        assert_eq!(indices(dir.path(), false), [2]);
        // parts a kill left behind are not taken for a checkpoint, and are removed with the rest
        let orphan = vel_path(dir.path(), 1);
        std::fs::write(&orphan, "vx,vy,vz\n").unwrap();
        assert_eq!(indices(dir.path(), false), [2]);
        assert_eq!(indices(dir.path(), true), [1, 2]);
        assert!(latest(dir.path(), "job B")
            .unwrap_err()
            .to_string()
            .contains("another preparation"));
        remove_all(dir.path());
        assert!(std::fs::read_dir(dir.path().join("stages"))
            .unwrap()
            .next()
            .is_none());
        assert!(latest(dir.path(), "job A").unwrap().is_none());
    }
}
