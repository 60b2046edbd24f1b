//! Reading what `moduli.py` wrote: `key value...` lines with `%.17g` numbers, one file for the
//! reference state, one for its contacts and one per test and sign.

use crate::codes::{assemble_result, even_part_linearity, TestSpec};
use crate::compare::schema::Tensor;
use crate::compare::{ModuliResult, TestResult, Tests};
use crate::io::Packing;
use anyhow::{bail, Context};
use nalgebra::Matrix3;
use serde_json::{json, Map, Value};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// The tests in the order the input runs them, with their file stems.
pub const TESTS: [&str; 3] = ["uniaxial", "pure_shear", "biaxial"];

/// One `key value...` file.
struct KeyFile {
    path: PathBuf,
    map: HashMap<String, Vec<String>>,
}

impl KeyFile {
    fn read(path: &Path) -> anyhow::Result<KeyFile> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read {} (did YADE finish?)", path.display()))?;
        let mut map = HashMap::new();
        for line in text.lines() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let mut it = line.split_whitespace();
            let key = it.next().unwrap_or_default().to_string();
            map.insert(key, it.map(str::to_string).collect());
        }
        Ok(KeyFile {
            path: path.to_path_buf(),
            map,
        })
    }

    fn values(&self, key: &str) -> anyhow::Result<&[String]> {
        self.map
            .get(key)
            .map(|v| v.as_slice())
            .with_context(|| format!("{}: no `{key}` line", self.path.display()))
    }

    fn nums(&self, key: &str, n: usize) -> anyhow::Result<Vec<f64>> {
        let v = self.values(key)?;
        if v.len() != n {
            bail!(
                "{}: `{key}` has {} values, expected {n}",
                self.path.display(),
                v.len()
            );
        }
        v.iter()
            .map(|s| {
                s.parse::<f64>().with_context(|| {
                    format!("{}: `{key}`: not a number: {s:?}", self.path.display())
                })
            })
            .collect()
    }

    fn num(&self, key: &str) -> anyhow::Result<f64> {
        Ok(self.nums(key, 1)?[0])
    }

    fn int(&self, key: &str) -> anyhow::Result<u64> {
        let v = self.values(key)?;
        match v {
            [s] => s.parse::<u64>().with_context(|| {
                format!("{}: `{key}`: not an integer: {s:?}", self.path.display())
            }),
            _ => bail!("{}: `{key}` must have one value", self.path.display()),
        }
    }

    fn tensor(&self, key: &str) -> anyhow::Result<Tensor> {
        let v = self.nums(key, 9)?;
        let mut t = [[0.0; 3]; 3];
        for (k, x) in v.iter().enumerate() {
            t[k / 3][k % 3] = *x;
        }
        Ok(t)
    }
}

fn symmetric(t: &Tensor) -> Tensor {
    let mut s = [[0.0; 3]; 3];
    for (a, row) in s.iter_mut().enumerate() {
        for (b, x) in row.iter_mut().enumerate() {
            *x = 0.5 * (t[a][b] + t[b][a]);
        }
    }
    s
}

fn combine(a: &Tensor, b: &Tensor, ca: f64, cb: f64) -> Tensor {
    let mut s = [[0.0; 3]; 3];
    for (i, row) in s.iter_mut().enumerate() {
        for (j, x) in row.iter_mut().enumerate() {
            *x = ca * a[i][j] + cb * b[i][j];
        }
    }
    s
}

fn max_abs_diff(a: &Tensor, b: &Tensor) -> f64 {
    a.iter()
        .flatten()
        .zip(b.iter().flatten())
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

fn antisymmetric_max(t: &Tensor) -> f64 {
    let mut m: f64 = 0.0;
    for (a, row) in t.iter().enumerate() {
        for (b, x) in row.iter().enumerate() {
            m = m.max(0.5 * (x - t[b][a]).abs());
        }
    }
    m
}

/// The version line YADE prints at start-up (`Welcome to Yade 2023.02a`), if the log has one.
pub fn version_from_log(log: &Path) -> Option<String> {
    let text = std::fs::read_to_string(log).ok()?;
    text.lines().find_map(|l| {
        l.trim()
            .strip_prefix("Welcome to Yade ")
            .map(|v| v.trim().to_string())
    })
}

fn read_contacts(path: &Path, n: usize) -> anyhow::Result<Vec<(usize, usize)>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut pairs = Vec::new();
    for (k, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let ids: Vec<usize> = line
            .split_whitespace()
            .map(|s| s.parse::<usize>())
            .collect::<Result<_, _>>()
            .with_context(|| format!("{}:{}: not two body ids", path.display(), k + 1))?;
        match ids[..] {
            [i, j] if i < j && j < n => pairs.push((i, j)),
            _ => bail!(
                "{}:{}: expected two body ids i < j < {n}",
                path.display(),
                k + 1
            ),
        }
    }
    Ok(pairs)
}

/// The two signs of one test, read.
struct Signs {
    plus: KeyFile,
    minus: KeyFile,
}

impl Signs {
    fn read(dir: &Path, test: &str) -> anyhow::Result<Signs> {
        Ok(Signs {
            plus: KeyFile::read(&dir.join(format!("{test}_plus.txt")))?,
            minus: KeyFile::read(&dir.join(format!("{test}_minus.txt")))?,
        })
    }

    fn both(&self) -> [(&'static str, &KeyFile); 2] {
        [("plus", &self.plus), ("minus", &self.minus)]
    }
}

/// Central difference, linearity error and per-sign facts of one test.
fn test_result(s: &Signs, reference: &Tensor) -> anyhow::Result<TestResult> {
    let mut extra = Map::new();
    let mut dstress = Vec::new();
    for stage in ["affine", "relaxed"] {
        let key = format!("{stage}_stress");
        let p = symmetric(&s.plus.tensor(&key)?);
        let m = symmetric(&s.minus.tensor(&key)?);
        let d = combine(&p, &m, 0.5, -0.5);
        let matrix = |t: &Tensor| Matrix3::from_fn(|a, b| t[a][b]);
        let lin = even_part_linearity(&matrix(&p), &matrix(&m), &matrix(reference));
        extra.insert(format!("linearity_{stage}"), json!(lin));
        dstress.push(d);
    }
    let (mut steps, mut residual) = (0u64, 0.0f64);
    for (sign, f) in s.both() {
        let st = f.int("relax_steps")?;
        let r = f.num("residual")?;
        steps = steps.max(st);
        residual = if r.is_nan() || residual.is_nan() {
            f64::NAN
        } else {
            residual.max(r)
        };
        extra.insert(format!("relax_steps_{sign}"), json!(st));
        extra.insert(format!("residual_{sign}"), json!(r));
        extra.insert(format!("converged_{sign}"), json!(f.int("converged")? == 1));
        for key in [
            "residual_force",
            "residual_torque",
            "wall_s",
            "relax_wall_s",
        ] {
            extra.insert(format!("{key}_{sign}"), json!(f.num(key)?));
        }
        for key in [
            "affine_contacts",
            "relaxed_contacts",
            "affine_sliding",
            "relaxed_sliding",
            "alpha_new_contacts",
            "alpha_missed",
        ] {
            extra.insert(format!("{key}_{sign}"), json!(f.int(key)?));
        }
        extra.insert(
            format!("affine_shear_ratio_{sign}"),
            json!(f.num("affine_shear_ratio")?),
        );
    }
    Ok(TestResult {
        affine_dstress: dstress[0],
        relaxed_dstress: dstress[1],
        relax_steps: steps,
        residual,
        extra,
    })
}

/// Read a finished YADE run directory.
pub fn parse(
    dir: &Path,
    packing: &Packing,
    packing_path: &Path,
    spec: &TestSpec,
) -> anyhow::Result<ModuliResult> {
    let reference = KeyFile::read(&dir.join("reference.txt"))?;
    let n = reference.int("n")? as usize;
    if n != packing.len() {
        bail!(
            "{}: YADE ran {n} grains, the packing has {}",
            dir.display(),
            packing.len()
        );
    }
    let pairs = read_contacts(&dir.join("contacts.txt"), n)?;
    if pairs.len() as u64 != reference.int("contacts")? {
        bail!(
            "{}: contacts.txt lists {} pairs, reference.txt says {}",
            dir.display(),
            pairs.len(),
            reference.int("contacts")?
        );
    }
    let raw_ref = reference.tensor("stress")?;
    let stress = symmetric(&raw_ref);
    let version = match version_from_log(&dir.join("log.txt")) {
        Some(v) => v,
        None => reference.values("version")?.join(" "),
    };
    let signs = TESTS
        .iter()
        .map(|t| Signs::read(dir, t))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let results = signs
        .iter()
        .map(|s| test_result(s, &stress))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let mut it = results.into_iter();
    let tests = Tests {
        uniaxial: it.next(),
        pure_shear: it.next(),
        biaxial: it.next(),
    };
    // Checks of the measurement itself: our Love-Weber sum against -utils.getStress(), and how
    // far from torque balance the affine states are.
    let scale = raw_ref.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()));
    let mut mismatch = max_abs_diff(&raw_ref, &reference.tensor("getstress")?) / scale;
    let (mut antisym, mut cell_error, mut repeat) = (0.0f64, 0.0f64, 0.0f64);
    for s in &signs {
        for (_, f) in s.both() {
            let a = f.tensor("affine_stress")?;
            mismatch = mismatch.max(max_abs_diff(&a, &f.tensor("affine_getstress")?) / scale);
            antisym = antisym.max(antisymmetric_max(&a));
            cell_error = cell_error
                .max(f.num("affine_cell_error")?)
                .max(f.num("affine_position_error")?);
            repeat = repeat.max(f.num("reference_repeat_error")?);
        }
    }
    let mut extra = Map::new();
    extra.insert(
        "relax_method".into(),
        json!("damped dynamics: NewtonIntegrator(damping=0.7), Cundall local damping"),
    );
    extra.insert(
        "yade_avoid_granular_ratcheting".into(),
        json!(spec.yade_ratcheting),
    );
    extra.insert("dt".into(), json!(spec.dt));
    extra.insert("affine_steps".into(), json!(spec.affine_steps));
    extra.insert("stress_antisymmetric".into(), json!(antisym));
    extra.insert("getstress_mismatch".into(), json!(mismatch));
    extra.insert("affine_map_error".into(), json!(cell_error));
    extra.insert("reference_repeat_error".into(), json!(repeat));
    extra.insert("branch_error".into(), json!(reference.num("branch_error")?));
    let converged = signs.iter().all(|s| {
        s.both()
            .iter()
            .all(|(_, f)| f.int("converged").map(|c| c == 1).unwrap_or(false))
    });
    extra.insert("converged".into(), Value::Bool(converged));
    Ok(assemble_result(
        "yade",
        version,
        packing_path,
        packing,
        &pairs,
        stress,
        tests,
        spec,
        Map::new(),
        extra,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_files_name_the_file_and_key_at_fault() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("uniaxial_plus.txt");
        std::fs::write(
            &p,
            "# comment\nrelax_steps 12\nresidual 9.5e-09\nstress 1 2 3 4 5 6 7 8 x\n",
        )
        .unwrap();
        let f = KeyFile::read(&p).unwrap();
        assert_eq!(f.int("relax_steps").unwrap(), 12);
        assert_eq!(f.num("residual").unwrap(), 9.5e-9);
        let e = f.tensor("stress").unwrap_err().to_string();
        assert!(e.contains("uniaxial_plus.txt") && e.contains("`stress`: not a number"));
        let e = f.num("wall_s").unwrap_err().to_string();
        assert!(e.contains("no `wall_s` line"));
        let e = KeyFile::read(&d.path().join("absent.txt")).err().unwrap();
        assert!(e.to_string().contains("did YADE finish?"));
    }

    #[test]
    fn tensors_are_read_row_major_and_symmetrised_from_both_halves() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("t.txt");
        std::fs::write(&p, "s 1 2 3 4 5 6 7 8 9\n").unwrap();
        let t = KeyFile::read(&p).unwrap().tensor("s").unwrap();
        assert_eq!(t[0], [1.0, 2.0, 3.0]);
        assert_eq!(t[1][0], 4.0);
        let s = symmetric(&t);
        assert_eq!(s[0][1], 3.0);
        assert_eq!(s[1][0], 3.0);
        assert_eq!(antisymmetric_max(&t), 2.0);
    }

    #[test]
    fn version_comes_from_the_start_up_banner() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("log.txt");
        std::fs::write(
            &p,
            "Welcome to Yade 2023.02a \nUsing python version: 3.11\n",
        )
        .unwrap();
        assert_eq!(version_from_log(&p).as_deref(), Some("2023.02a"));
        assert_eq!(version_from_log(&d.path().join("none.txt")), None);
    }
}
