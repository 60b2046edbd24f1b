//! Reading a finished LAMMPS run: the contact dumps, `results.txt` and `log.lammps`.

use anyhow::{anyhow, bail, Context};
use nalgebra::{Matrix3, Vector3};
use std::collections::HashMap;
use std::path::Path;

/// One contact as `compute pair/local` and `property/local` give it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    /// Ids of the two grains.
    pub ids: (u64, u64),
    /// Normal force, N (positive when the grains push apart).
    pub normal: f64,
    /// Tangential force on the first grain from the second, N.
    pub tangential: Vector3<f64>,
    /// Branch vector x_first - x_second, m.
    pub branch: Vector3<f64>,
}

/// Read a `dump local` of `c_ids[1] c_ids[2] c_pair[1..7]` (one snapshot).
pub fn read_contacts(path: &Path) -> anyhow::Result<Vec<Contact>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let lines: Vec<&str> = text.lines().collect();
    let at = |item: &str| lines.iter().position(|l| l.starts_with(item));
    let (Some(n_at), Some(rows_at)) = (at("ITEM: NUMBER OF ENTRIES"), at("ITEM: ENTRIES")) else {
        bail!("{}: not a LAMMPS local dump", path.display());
    };
    let count: usize = lines
        .get(n_at + 1)
        .and_then(|l| l.trim().parse().ok())
        .ok_or_else(|| anyhow!("{}: unreadable number of entries", path.display()))?;
    let mut out = Vec::with_capacity(count);
    for (k, l) in lines.iter().enumerate().skip(rows_at + 1) {
        let v: Vec<f64> = l
            .split_whitespace()
            .map(str::parse)
            .collect::<Result<_, _>>()
            .map_err(|e| anyhow!("{}:{}: {e}", path.display(), k + 1))?;
        if v.len() != 9 {
            bail!(
                "{}:{}: expected 9 columns, got {}",
                path.display(),
                k + 1,
                v.len()
            );
        }
        out.push(Contact {
            ids: (v[0] as u64, v[1] as u64),
            normal: v[2],
            tangential: Vector3::new(v[3], v[4], v[5]),
            branch: Vector3::new(v[6], v[7], v[8]),
        });
    }
    if out.len() != count {
        bail!(
            "{}: {} contacts listed, the header says {count}",
            path.display(),
            out.len()
        );
    }
    Ok(out)
}

impl Contact {
    /// Force on the first grain from the second (normal plus tangential), N.
    pub fn force(&self) -> Vector3<f64> {
        self.branch * (self.normal / self.branch.norm()) + self.tangential
    }
}

/// The full Love-Weber stress sum f (x) d / V, compression positive (not symmetrised).
pub fn love_weber(contacts: &[Contact], volume: f64) -> Matrix3<f64> {
    // the force on j from i is -force and d = x_j - x_i = -branch: the signs cancel
    let mut s = Matrix3::zeros();
    for c in contacts {
        s += c.force() * c.branch.transpose();
    }
    s / volume
}

/// One line of `results.txt`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Record {
    /// The time step at which the state was recorded.
    pub step: u64,
    /// Cell volume, m^3.
    pub volume: f64,
    /// Force-imbalance ratio.
    pub imbalance: f64,
    /// LAMMPS' virial stress xx yy zz xy xz yz (xy = sum del_x f_y / V, not symmetrised), Pa.
    pub virial: [f64; 6],
}

/// `results.txt` keyed by (run, stage).
pub fn read_results(path: &Path) -> anyhow::Result<HashMap<(String, String), Record>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut out = HashMap::new();
    for (k, l) in text.lines().enumerate() {
        if l.starts_with('#') || l.trim().is_empty() {
            continue;
        }
        let f: Vec<&str> = l.split_whitespace().collect();
        let bad = || anyhow!("{}:{}: unreadable record {l:?}", path.display(), k + 1);
        if f.len() != 11 {
            return Err(bad());
        }
        let x = |i: usize| f[i].parse::<f64>().map_err(|_| bad());
        let step = f[2].parse::<u64>().map_err(|_| bad())?;
        let rec = Record {
            step,
            volume: x(3)?,
            imbalance: x(4)?,
            virial: [x(5)?, x(6)?, x(7)?, x(8)?, x(9)?, x(10)?],
        };
        out.insert((f[0].to_string(), f[1].to_string()), rec);
    }
    Ok(out)
}

/// What `log.lammps` tells: the version line and the loop time of each run, s.
#[derive(Debug, Clone, PartialEq)]
pub struct Log {
    /// The version as LAMMPS states it on its first line, e.g. `29 Sep 2021 - Update 2`.
    pub version: String,
    /// Summed `Loop time` of the runs and minimizations of each crossdem run (by name).
    pub loop_time: HashMap<String, f64>,
}

/// Read `log.lammps`: the runs are marked by `crossdem run NAME` lines printed by the input.
pub fn read_log(path: &Path) -> anyhow::Result<Log> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let first = text.lines().next().unwrap_or_default();
    let version = first
        .strip_prefix("LAMMPS (")
        .and_then(|s| s.strip_suffix(')'))
        .ok_or_else(|| {
            anyhow!(
                "{}: first line {first:?} is not `LAMMPS (VERSION)`",
                path.display()
            )
        })?
        .to_string();
    let mut loop_time = HashMap::new();
    let mut current: Option<String> = None;
    for l in text.lines() {
        if let Some(name) = l.strip_prefix("crossdem run ") {
            current = Some(name.trim().to_string());
        } else if let Some(rest) = l.strip_prefix("Loop time of ") {
            let t: f64 = rest
                .split_whitespace()
                .next()
                .and_then(|s| s.parse().ok())
                .ok_or_else(|| anyhow!("{}: unreadable line {l:?}", path.display()))?;
            if let Some(c) = &current {
                *loop_time.entry(c.clone()).or_insert(0.0) += t;
            }
        }
    }
    Ok(Log { version, loop_time })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_dump_local_is_read_and_summed() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("c.txt");
        std::fs::write(
            &p,
            "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ENTRIES\n2\nITEM: BOX BOUNDS xy xz yz pp pp pp\n\
             0 1 0\n0 1 0\n0 1 0\nITEM: ENTRIES c_ids[1] c_ids[2] c_pair[1] c_pair[2] c_pair[3] \
             c_pair[4] c_pair[5] c_pair[6] c_pair[7]\n\
             1 2 2 0 0 0.5 -1 0 0\n3 1 1 0 0 0 0 2 0\n",
        )
        .unwrap();
        let c = read_contacts(&p).unwrap();
        assert_eq!(c.len(), 2);
        assert_eq!(c[0].ids, (1, 2));
        assert_eq!(c[0].force(), Vector3::new(-2.0, 0.0, 0.5));
        let s = love_weber(&c, 2.0);
        // contact 1: (-2, 0, 0.5) (x) (-1, 0, 0) / 2; contact 2: (0, 1, 0) (x) (0, 2, 0) / 2
        assert_eq!(s[(0, 0)], 1.0);
        assert_eq!(s[(2, 0)], -0.25);
        assert_eq!(s[(1, 1)], 1.0);
        assert_eq!(s[(0, 2)], 0.0);
    }

    #[test]
    fn the_log_gives_version_and_loop_times_per_run() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("log.lammps");
        std::fs::write(
            &p,
            "LAMMPS (29 Sep 2021 - Update 2)\ncrossdem run reference\n\
             Loop time of 1.5e-06 on 1 procs for 0 steps with 108 atoms\n\
             crossdem run uniaxial_plus\nLoop time of 0.25 on 1 procs for 10 steps with 108 atoms\n\
             Loop time of 0.5 on 1 procs for 100 steps with 108 atoms\n",
        )
        .unwrap();
        let l = read_log(&p).unwrap();
        assert_eq!(l.version, "29 Sep 2021 - Update 2");
        assert_eq!(l.loop_time["uniaxial_plus"], 0.75);
        std::fs::write(&p, "hello\n").unwrap();
        assert!(read_log(&p).is_err());
    }
}
