//! The study over seeds and sizes: every pressure prepared with each seed of the scene
//! (`paper --seeds K`, `[study] seeds`), each seed's study a whole `crossdem paper` folder
//! (`seed<S>/`, resumed like one; with one seed the study is written to the output folder itself,
//! as before), the mean and standard error of every `results.csv` quantity in
//! `results_ensemble.csv`, and the finite-size scan of `[study] sizes` (`sizes/n<N>/seed<S>/`,
//! pressures only, no alpha scan) in `finite_size.csv`.

use crate::harness::paper::{
    results_row, run_paper, AlphaRow, PaperResult, PressureRow, RESULTS_COLUMNS,
};
use crate::harness::scene::Scene;
use crate::io::write_atomic;
use crate::progress::Reporter;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The mean of a sample and its standard error (sample standard deviation / sqrt(n); NaN for
/// fewer than two values). Non-finite values are left out.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stat {
    /// Mean.
    pub mean: f64,
    /// Standard error of the mean.
    pub sem: f64,
    /// Number of values.
    pub n: usize,
}

/// The [`Stat`] of `v`.
pub fn stat(v: &[f64]) -> Stat {
    let v: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    let n = v.len();
    let mean = v.iter().sum::<f64>() / n as f64;
    let sem = if n < 2 {
        f64::NAN
    } else {
        let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        (var / n as f64).sqrt()
    };
    Stat { mean, sem, n }
}

/// One size of the finite-size scan: per pressure, K/mu relaxed, Z and Z without rattlers.
#[derive(Debug, Clone)]
pub struct SizeRow {
    /// Number of grains.
    pub n: usize,
    /// Target pressures, Pa.
    pub p: Vec<f64>,
    /// K/mu relaxed per pressure.
    pub k_over_mu: Vec<Stat>,
    /// Z per pressure.
    pub z: Vec<Stat>,
    /// Z without rattlers per pressure.
    pub z_nr: Vec<Stat>,
}

/// The study over its seeds (and sizes).
#[derive(Debug, Clone)]
pub struct Ensemble {
    /// The seeds, in order.
    pub seeds: Vec<u64>,
    /// One study per seed.
    pub runs: Vec<PaperResult>,
    /// Each study's folder.
    pub dirs: Vec<PathBuf>,
    /// The finite-size scan (empty without `[study] sizes`).
    pub sizes: Vec<SizeRow>,
    /// Wall time of this invocation, s.
    pub wall_s: f64,
}

impl Ensemble {
    /// One study as an ensemble of one seed, its files in `dir`.
    pub fn single(scene: &Scene, r: PaperResult, dir: &Path) -> Ensemble {
        Ensemble {
            seeds: vec![scene.study.seed],
            wall_s: r.wall_s,
            runs: vec![r],
            dirs: vec![dir.to_path_buf()],
            sizes: Vec::new(),
        }
    }

    /// The first seed's study (the one the per-pressure tables of the report show).
    pub fn first(&self) -> &PaperResult {
        &self.runs[0]
    }

    /// Per pressure, the statistic of `f` over the seeds.
    pub fn by_pressure(&self, f: impl Fn(&PressureRow) -> f64) -> Vec<Stat> {
        (0..self.first().pressures.len())
            .map(|k| {
                stat(
                    &self
                        .runs
                        .iter()
                        .map(|r| f(&r.pressures[k]))
                        .collect::<Vec<_>>(),
                )
            })
            .collect()
    }

    /// Per alpha, the statistic of `f` over the seeds.
    pub fn by_alpha(&self, f: impl Fn(&AlphaRow) -> f64) -> Vec<Stat> {
        (0..self.first().alpha.len())
            .map(|k| stat(&self.runs.iter().map(|r| f(&r.alpha[k])).collect::<Vec<_>>()))
            .collect()
    }

    /// Per pressure, the statistic of column `col` of `results.csv` ([`RESULTS_COLUMNS`]).
    pub fn column(&self, scene: &Scene, col: usize) -> Vec<Stat> {
        self.by_pressure(|row| results_row(scene, row)[col])
    }

    /// Per pressure, the statistic of the column named `name`.
    pub fn named(&self, scene: &Scene, name: &str) -> Vec<Stat> {
        let col = RESULTS_COLUMNS.iter().position(|c| *c == name);
        self.column(scene, col.expect("a results.csv column"))
    }
}

/// Run the study for each seed of the scene (and the finite-size scan) into `out`, and write
/// `results_ensemble.csv` (and `finite_size.csv`).
pub fn run_ensemble(scene: &Scene, out: &Path, progress: &Reporter) -> anyhow::Result<Ensemble> {
    let t0 = Instant::now();
    let seeds = scene.seeds();
    let (runs, dirs) = run_seeds(scene, &seeds, out, progress)?;
    let mut e = Ensemble {
        seeds: seeds.clone(),
        runs,
        dirs,
        sizes: Vec::new(),
        wall_s: 0.0,
    };
    write_ensemble_csv(scene, &e, &out.join("results_ensemble.csv"))?;
    for &n in &scene.study.sizes {
        let runs = if n == scene.grains.n {
            e.runs.clone()
        } else {
            let mut s = scene.clone();
            s.grains.n = n;
            s.study.alpha = vec![1.0];
            let dir = out.join("sizes").join(format!("n{n}"));
            let (runs, _) = run_seeds(&s, &seeds, &dir, progress)?;
            runs
        };
        e.sizes.push(size_row(n, &runs));
    }
    if !e.sizes.is_empty() {
        write_sizes_csv(&e.sizes, &out.join("finite_size.csv"))?;
    }
    e.wall_s = t0.elapsed().as_secs_f64();
    Ok(e)
}

/// The study per seed: in `out` itself for one seed, else in `out/seed<S>/`.
fn run_seeds(
    scene: &Scene,
    seeds: &[u64],
    out: &Path,
    progress: &Reporter,
) -> anyhow::Result<(Vec<PaperResult>, Vec<PathBuf>)> {
    let (mut runs, mut dirs) = (Vec::new(), Vec::new());
    for &seed in seeds {
        let mut s = scene.clone();
        s.study.seed = seed;
        let dir = if seeds.len() == 1 {
            out.to_path_buf()
        } else {
            out.join(format!("seed{seed}"))
        };
        runs.push(run_paper(&s, &dir, progress)?);
        dirs.push(dir);
    }
    Ok((runs, dirs))
}

fn size_row(n: usize, runs: &[PaperResult]) -> SizeRow {
    let e = Ensemble {
        seeds: Vec::new(),
        runs: runs.to_vec(),
        dirs: Vec::new(),
        sizes: Vec::new(),
        wall_s: 0.0,
    };
    let kmu = |r: &PressureRow| {
        let [_, l] = crate::harness::paper::moduli_of(&r.moduli);
        l[0] / crate::harness::paper::mu_iso(l[1], l[2])
    };
    SizeRow {
        n,
        p: runs[0].pressures.iter().map(|r| r.target).collect(),
        k_over_mu: e.by_pressure(kmu),
        z: e.by_pressure(|r| r.moduli.z),
        z_nr: e.by_pressure(|r| r.moduli.z_no_rattlers),
    }
}

/// `results_ensemble.csv`: per pressure its target, the number of seeds, and for each column
/// of `results.csv` but `wall_s` its mean and standard error (`<column>_mean, <column>_sem`).
fn write_ensemble_csv(scene: &Scene, e: &Ensemble, path: &Path) -> anyhow::Result<()> {
    let cols: Vec<(usize, &str)> = RESULTS_COLUMNS
        .iter()
        .enumerate()
        .filter(|(_, c)| **c != "wall_s")
        .map(|(k, c)| (k, *c))
        .collect();
    let mut s = String::from("p_target,n_seeds");
    for (_, c) in &cols {
        let _ = write!(s, ",{c}_mean,{c}_sem");
    }
    s.push('\n');
    let stats: Vec<Vec<Stat>> = cols.iter().map(|(k, _)| e.column(scene, *k)).collect();
    for (k, row) in e.first().pressures.iter().enumerate() {
        let _ = write!(s, "{:e},{}", row.target, e.runs.len());
        for st in &stats {
            let _ = write!(s, ",{:e},{:e}", st[k].mean, st[k].sem);
        }
        s.push('\n');
    }
    write_atomic(path, s.as_bytes()).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
}

fn write_sizes_csv(sizes: &[SizeRow], path: &Path) -> anyhow::Result<()> {
    let mut s = String::from(
        "n,p_target,n_seeds,k_over_mu_rel_mean,k_over_mu_rel_sem,z_mean,z_sem,z_nr_mean,z_nr_sem\n",
    );
    for r in sizes {
        for k in 0..r.p.len() {
            let (a, b, c) = (r.k_over_mu[k], r.z[k], r.z_nr[k]);
            let _ = writeln!(
                s,
                "{},{:e},{},{:e},{:e},{:e},{:e},{:e},{:e}",
                r.n, r.p[k], a.n, a.mean, a.sem, b.mean, b.sem, c.mean, c.sem
            );
        }
    }
    write_atomic(path, s.as_bytes()).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_and_standard_error() {
        let s = stat(&[1.0, 2.0, 3.0, f64::NAN]);
        assert_eq!((s.mean, s.n), (2.0, 3));
        // sample sd 1, over sqrt(3)
        assert!((s.sem - 1.0 / 3f64.sqrt()).abs() < 1e-15);
        assert!(stat(&[5.0]).sem.is_nan());
    }
}
