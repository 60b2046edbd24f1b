//! Reading a finished LIGGGHTS run directory: the per-contact dumps (the stress is summed here,
//! symmetric, from forces and minimum-image branch vectors), the per-grain dumps (the final
//! force-imbalance ratio), the status files and the log (version, loop times).

use super::emit::frictional;
use super::{Case, Test, CASES, LOG, PURE_SHEAR_UNAVAILABLE};
use crate::codes::{assemble_result, even_part_linearity, TestSpec};
use crate::compare::{ModuliResult, TestResult, Tests};
use crate::io::Packing;
use anyhow::{bail, Context};
use nalgebra::{Matrix3, Vector3};
use serde_json::{json, Map, Value};
use std::collections::HashMap;
use std::path::Path;

/// One row of `compute pair/gran/local pos id force delta`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ContactRow {
    /// Position of i (wrapped).
    pub xi: Vector3<f64>,
    /// Owner position of j (wrapped, not the image that touches i).
    pub xj: Vector3<f64>,
    /// Atom ids.
    pub ids: (u64, u64),
    /// Force on i from j, N.
    pub force_i: Vector3<f64>,
    /// Overlap, m.
    pub delta: f64,
}

fn numbers(line: &str, want: usize, path: &Path, lineno: usize) -> anyhow::Result<Vec<f64>> {
    let v: Vec<f64> = line
        .split_whitespace()
        .map(|t| t.parse::<f64>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("{}:{lineno}: not a number in {line:?}", path.display()))?;
    if v.len() != want {
        bail!(
            "{}:{lineno}: {} values, expected {want}",
            path.display(),
            v.len()
        );
    }
    Ok(v)
}

/// The rows of a LAMMPS-style dump with one snapshot: header `ITEM: ...` lines, the count after
/// `ITEM: NUMBER OF ...`, then the rows after the last `ITEM:` line.
fn dump_rows(path: &Path, cols: usize) -> anyhow::Result<Vec<Vec<f64>>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let lines: Vec<&str> = text.lines().collect();
    let count_at = lines
        .iter()
        .position(|l| l.starts_with("ITEM: NUMBER OF"))
        .with_context(|| format!("{}: no ITEM: NUMBER OF line", path.display()))?;
    let count: usize = lines
        .get(count_at + 1)
        .and_then(|l| l.trim().parse().ok())
        .with_context(|| format!("{}: unreadable row count", path.display()))?;
    let start = lines
        .iter()
        .rposition(|l| l.starts_with("ITEM: ENTRIES") || l.starts_with("ITEM: ATOMS"))
        .with_context(|| format!("{}: no ITEM: ENTRIES/ATOMS line", path.display()))?
        + 1;
    let rows: Vec<Vec<f64>> = lines[start..]
        .iter()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(k, l)| numbers(l, cols, path, start + k + 1))
        .collect::<anyhow::Result<_>>()?;
    if rows.len() != count {
        bail!(
            "{}: {} rows, the header says {count}",
            path.display(),
            rows.len()
        );
    }
    Ok(rows)
}

/// Read a contact dump.
pub(crate) fn read_contacts(path: &Path) -> anyhow::Result<Vec<ContactRow>> {
    let v3 = |r: &[f64]| Vector3::new(r[0], r[1], r[2]);
    Ok(dump_rows(path, 13)?
        .into_iter()
        .map(|r| ContactRow {
            xi: v3(&r[0..3]),
            xj: v3(&r[3..6]),
            ids: (r[6] as u64, r[7] as u64),
            force_i: v3(&r[9..12]),
            delta: r[12],
        })
        .collect())
}

/// The minimum image of a separation in an orthorhombic cell of edges `l`.
fn min_image(d: Vector3<f64>, l: &[f64; 3]) -> Vector3<f64> {
    Vector3::new(
        d.x - l[0] * (d.x / l[0]).round(),
        d.y - l[1] * (d.y / l[1]).round(),
        d.z - l[2] * (d.z / l[2]).round(),
    )
}

/// The full Love-Weber stress (1/V) sum f_c (x) d_c, compression positive, with f_c the force on
/// j from i and d_c = x_j - x_i (minimum image) in a cell of edges `l`.
pub(crate) fn love_weber(rows: &[ContactRow], l: &[f64; 3]) -> Matrix3<f64> {
    let mut s = Matrix3::zeros();
    for c in rows {
        let d = min_image(c.xj - c.xi, l);
        s += (-c.force_i) * d.transpose();
    }
    s / (l[0] * l[1] * l[2])
}

fn symmetric(m: &Matrix3<f64>) -> Matrix3<f64> {
    (m + m.transpose()) * 0.5
}

fn rows_of(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]))
}

/// A pass's status file: relaxation steps, the script's imbalance, cell edges.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Status {
    /// Relaxation steps.
    pub steps: u64,
    /// The imbalance the script stopped on (mean contact force of the reference state).
    pub script_imbalance: f64,
    /// Cell edges, m.
    pub l: [f64; 3],
}

fn read_status(path: &Path) -> anyhow::Result<Status> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let line = text
        .lines()
        .find(|l| !l.trim().is_empty())
        .unwrap_or_default();
    let v = numbers(line, 5, path, 1)?;
    Ok(Status {
        steps: v[0] as u64,
        script_imbalance: v[1],
        l: [v[2], v[3], v[4]],
    })
}

/// Final force-imbalance ratio from the per-grain dump and the contacts: mean |net force| / mean
/// |contact force|, and with friction the larger of that and mean |torque| / (mean contact force
/// x mean radius).
fn residual(
    grains: &Path,
    rows: &[ContactRow],
    mean_radius: f64,
    fric: bool,
) -> anyhow::Result<f64> {
    let g = dump_rows(grains, 7)?;
    let fc = rows.iter().map(|c| c.force_i.norm()).sum::<f64>() / rows.len().max(1) as f64;
    if fc == 0.0 {
        return Ok(f64::INFINITY);
    }
    let n = g.len().max(1) as f64;
    let f = g
        .iter()
        .map(|r| Vector3::new(r[1], r[2], r[3]).norm())
        .sum::<f64>()
        / n;
    let t = g
        .iter()
        .map(|r| Vector3::new(r[4], r[5], r[6]).norm())
        .sum::<f64>()
        / n;
    let mut r = f / fc;
    if fric {
        r = r.max(t / (fc * mean_radius));
    }
    Ok(r)
}

/// The code's version from the first line of its log: `LIGGGHTS (Version X, compiled ...)`.
pub(crate) fn version(log: &str) -> Option<String> {
    let line = log.lines().find(|l| l.starts_with("LIGGGHTS ("))?;
    let rest = line.split_once("Version ")?.1;
    Some(rest.split([',', ')']).next()?.trim().to_string())
}

/// Wall time of each pass: the sum of LIGGGHTS's own `Loop time of T` lines between the pass's
/// begin and end markers (setup and output between runs are not counted).
pub(crate) fn loop_times(log: &str) -> HashMap<String, f64> {
    let mut out = HashMap::new();
    let mut current: Option<String> = None;
    for line in log.lines() {
        let l = line.trim();
        if let Some(rest) = l.strip_prefix("crossdem case ") {
            if let Some(name) = rest.strip_suffix(" begin") {
                current = Some(name.to_string());
                out.insert(name.to_string(), 0.0);
            } else if rest.ends_with(" end") {
                current = None;
            }
        } else if let (Some(c), Some(rest)) = (&current, l.strip_prefix("Loop time of ")) {
            if let Some(t) = rest
                .split_whitespace()
                .next()
                .and_then(|t| t.parse::<f64>().ok())
            {
                *out.entry(c.clone()).or_insert(0.0) += t;
            }
        }
    }
    out
}

/// What one signed pass measured.
pub(crate) struct Pass {
    /// Love-Weber stress after the affine step, Pa.
    pub affine: Matrix3<f64>,
    /// Love-Weber stress after the relaxation, Pa.
    pub relaxed: Matrix3<f64>,
    /// The status file.
    pub status: Status,
    /// Final force-imbalance ratio.
    pub residual: f64,
    /// Loop time of the pass, s.
    pub wall: f64,
    /// Contacts after the affine step and after relaxation.
    pub contacts: (usize, usize),
}

/// Read one signed pass of a finished run directory.
pub(crate) fn read_pass(
    dir: &Path,
    case: &Case,
    times: &HashMap<String, f64>,
    mean_radius: f64,
    fric: bool,
) -> anyhow::Result<Pass> {
    let file = |suffix: &str| dir.join(format!("{}.{suffix}", case.name));
    let status = read_status(&file("status"))?;
    let affine_rows = read_contacts(&file("affine.contacts"))?;
    let affine = love_weber(&affine_rows, &status.l);
    let relaxed_rows = read_contacts(&file("relaxed.contacts"))?;
    let relaxed = love_weber(&relaxed_rows, &status.l);
    let residual = residual(&file("relaxed.grains"), &relaxed_rows, mean_radius, fric)?;
    let wall = *times
        .get(case.name)
        .with_context(|| format!("{LOG} has no pass {}", case.name))?;
    Ok(Pass {
        affine,
        relaxed,
        status,
        residual,
        wall,
        contacts: (affine_rows.len(), relaxed_rows.len()),
    })
}

fn antisymmetric_max(m: &Matrix3<f64>) -> f64 {
    let a = (m - m.transpose()) * 0.5;
    a.iter().fold(0.0f64, |x, v| x.max(v.abs()))
}

fn test_result(plus: &Pass, minus: &Pass, reference: &Matrix3<f64>, spec: &TestSpec) -> TestResult {
    let half = |a: &Matrix3<f64>, b: &Matrix3<f64>| rows_of(&((symmetric(a) - symmetric(b)) * 0.5));
    let mut extra = Map::new();
    extra.insert("relax_steps_plus".into(), json!(plus.status.steps));
    extra.insert("relax_steps_minus".into(), json!(minus.status.steps));
    extra.insert("residual_plus".into(), json!(plus.residual));
    extra.insert("residual_minus".into(), json!(minus.residual));
    extra.insert("wall_s_plus".into(), json!(plus.wall));
    extra.insert("wall_s_minus".into(), json!(minus.wall));
    extra.insert(
        "affine_antisymmetric_max_pa".into(),
        json!(antisymmetric_max(&plus.affine).max(antisymmetric_max(&minus.affine))),
    );
    extra.insert(
        "linearity_affine".into(),
        json!(even_part_linearity(&plus.affine, &minus.affine, reference)),
    );
    extra.insert(
        "linearity_relaxed".into(),
        json!(even_part_linearity(
            &plus.relaxed,
            &minus.relaxed,
            reference
        )),
    );
    for (sign, p) in [("plus", plus), ("minus", minus)] {
        extra.insert(format!("contacts_affine_{sign}"), json!(p.contacts.0));
        extra.insert(format!("contacts_relaxed_{sign}"), json!(p.contacts.1));
    }
    extra.insert(
        "converged".into(),
        json!(plus.residual < spec.tol && minus.residual < spec.tol),
    );
    TestResult {
        affine_dstress: half(&plus.affine, &minus.affine),
        relaxed_dstress: half(&plus.relaxed, &minus.relaxed),
        relax_steps: plus.status.steps.max(minus.status.steps),
        residual: plus.residual.max(minus.residual),
        extra,
    }
}

/// Read a finished run directory into a result.
pub(crate) fn read_run(
    dir: &Path,
    packing: &Packing,
    packing_path: &Path,
    spec: &TestSpec,
) -> anyhow::Result<ModuliResult> {
    let log_path = dir.join(LOG);
    let log = std::fs::read_to_string(&log_path)
        .with_context(|| format!("cannot read {}", log_path.display()))?;
    if let Some(err) = log.lines().find(|l| l.starts_with("ERROR")) {
        bail!("LIGGGHTS stopped with {err:?} (see {})", log_path.display());
    }
    if !log.lines().any(|l| l.trim() == "crossdem all cases done") {
        bail!(
            "{} does not reach the end of the script: the run did not finish",
            log_path.display()
        );
    }
    let code_version = version(&log)
        .with_context(|| format!("{}: no LIGGGHTS version line", log_path.display()))?;
    let times = loop_times(&log);
    let index = crate::codes::id_index(packing);

    let reference = read_contacts(&dir.join("reference.contacts"))?;
    let ref_status = read_status(&dir.join("reference.status"))?;
    let mut pairs = Vec::with_capacity(reference.len());
    for c in reference.iter().filter(|c| c.delta > 0.0) {
        let (a, b) = (index.get(&c.ids.0), index.get(&c.ids.1));
        let (Some(&a), Some(&b)) = (a, b) else {
            bail!(
                "reference.contacts names an id pair {:?} not in the packing",
                c.ids
            );
        };
        pairs.push((a.min(b), a.max(b)));
    }
    pairs.sort_unstable();
    let ref_full = love_weber(&reference, &ref_status.l);

    let mean_radius = packing.radius.iter().sum::<f64>() / packing.len().max(1) as f64;
    let fric = frictional(spec);
    let mut passes: HashMap<&str, Pass> = HashMap::new();
    for case in CASES.iter().filter(|c| c.test.is_some()) {
        passes.insert(case.name, read_pass(dir, case, &times, mean_radius, fric)?);
    }
    let pick = |t: Test| {
        let name = |s: f64| {
            CASES
                .iter()
                .find(|c| c.test == Some((t, s)))
                .map(|c| c.name)
                .expect("every test has both signs")
        };
        test_result(&passes[name(1.0)], &passes[name(-1.0)], &ref_full, spec)
    };
    let tests = Tests {
        uniaxial: Some(pick(Test::Uniaxial)),
        pure_shear: None,
        biaxial: Some(pick(Test::Biaxial)),
    };
    let mut unavailable = Map::new();
    unavailable.insert("pure_shear".into(), Value::from(PURE_SHEAR_UNAVAILABLE));
    let mut extra = Map::new();
    extra.insert(
        "relax_method".into(),
        json!(format!(
            "damped dynamics: fix nve/sphere with viscous contact dampers at {} (normal) and \
             {} (tangential) of critical (gamman, gammat of model hertz/stiffness), checked \
             every {} steps",
            super::emit::DAMPING_RATIOS[0],
            super::emit::DAMPING_RATIOS[1],
            super::emit::CHECK_EVERY
        )),
    );
    extra.insert(
        "contact_law".into(),
        json!(
            "model hertz/stiffness tangential history: kn = 4/3 Y*, kt = alpha 8 G*; \
               tangential history is the total tangential displacement"
        ),
    );
    extra.insert(
        "stress_antisymmetric".into(),
        json!(antisymmetric_max(&ref_full)),
    );
    extra.insert(
        "reference_imbalance".into(),
        json!(ref_status.script_imbalance),
    );
    extra.insert("affine_steps".into(), json!(spec.affine_steps));
    extra.insert("dt".into(), json!(spec.dt));
    Ok(assemble_result(
        "liggghts",
        code_version,
        packing_path,
        packing,
        &pairs,
        rows_of(&symmetric(&ref_full)),
        tests,
        spec,
        unavailable,
        extra,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn version_and_loop_times_come_from_the_log() {
        let log = "LIGGGHTS (Version LIGGGHTS-PUBLIC 3.8.0, compiled 2022-01-26 by buildd)\n\
                   print \"crossdem case ${case} begin\"\n\
                   crossdem case uniaxial_plus begin\n\
                   Loop time of 0.5 on 1 procs for 10 steps with 108 atoms\n\
                   Loop time of 0.25 on 1 procs for 100 steps with 108 atoms\n\
                   crossdem case uniaxial_plus end\n\
                   Loop time of 9 on 1 procs for 0 steps with 108 atoms\n";
        assert_eq!(version(log).as_deref(), Some("LIGGGHTS-PUBLIC 3.8.0"));
        let t = loop_times(log);
        assert_eq!(t["uniaxial_plus"], 0.75);
        assert_eq!(t.len(), 1);
    }

    #[test]
    fn love_weber_uses_the_minimum_image_and_compression_is_positive() {
        // two grains touching across the x boundary of a cell of edge 1: i at 0.05, j at 0.95,
        // branch vector i -> j = -0.1 x; a repulsive force on i points away from j: +x.
        let row = ContactRow {
            xi: Vector3::new(0.05, 0.5, 0.5),
            xj: Vector3::new(0.95, 0.5, 0.5),
            ids: (1, 2),
            force_i: Vector3::new(2.0, 0.0, 0.0),
            delta: 1e-3,
        };
        let s = love_weber(&[row], &[1.0, 1.0, 1.0]);
        assert!((s[(0, 0)] - 0.2).abs() < 1e-15);
        assert_eq!(antisymmetric_max(&s), 0.0);
    }
}
