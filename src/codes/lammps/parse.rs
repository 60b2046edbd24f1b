//! Reading a finished LAMMPS run directory into a `crossdem.moduli.v1` result: each state's
//! contacts (full precision) give the symmetric Love-Weber stress, turned back into the protocol's
//! frame; LAMMPS' own virial is kept as a cross-check. Pa, compression positive.

use super::deform::{Case, LammpsDeformation};
use super::input;
use super::output::{self, love_weber, read_contacts, read_log, read_results, Log, Record};
use crate::codes::{assemble_result, TestSpec};
use crate::compare::quantity::{max_abs, max_abs_diff};
use crate::compare::tolerance::{KEY_LAW_AFFINE, KEY_LAW_RELAXED};
use crate::compare::{ModuliResult, TestResult, Tests};
use crate::io::Packing;
use crate::measure::survey::survey_law;
use crate::measure::{antisymmetric_max, rows, symmetric};
use crate::spec::Fault;
use crate::spec::TestKind;
use anyhow::anyhow;
use nalgebra::Matrix3;
use serde_json::{json, Map, Value};
use std::collections::HashMap;
use std::path::Path;

/// One recorded state of a run.
struct State {
    /// Full Love-Weber stress in the protocol's frame, Pa.
    stress: Matrix3<f64>,
    /// Its line of results.txt.
    record: Record,
    /// Touching pairs (packing indices, lower first), sorted.
    pairs: Vec<(usize, usize)>,
    /// Contacts at the Coulomb cap.
    sliding: usize,
}

/// The stress a result reports: the symmetric part of the full Love-Weber tensor; with the planted
/// fault `lammps-pxy`, the off-diagonal parts as `compute pressure` gives them (pxy = sum d_x f_y
/// / V, the tensor's yx part, copied to xy), unsymmetrised.
fn measured(spec: &TestSpec, t: &Matrix3<f64>) -> Matrix3<f64> {
    if spec.fault != Some(Fault::LammpsPxy) {
        return symmetric(t);
    }
    let mut m = *t;
    for (i, j) in [(0, 1), (0, 2), (1, 2)] {
        m[(i, j)] = t[(j, i)];
    }
    m
}

/// How many of the sorted pairs `a` are not in the sorted pairs `b`.
fn difference(a: &[(usize, usize)], b: &[(usize, usize)]) -> usize {
    a.iter().filter(|p| b.binary_search(p).is_err()).count()
}

/// A run directory's recorded states, read on demand.
struct RunFiles<'a> {
    dir: &'a Path,
    results: HashMap<(String, String), Record>,
    index: HashMap<u64, usize>,
    spec: &'a TestSpec,
    /// Largest relative difference between LAMMPS' virial and the Love-Weber stress so far.
    virial_rel: f64,
}

impl RunFiles<'_> {
    /// One recorded state, with its stress turned into the protocol's frame.
    fn state(
        &mut self,
        run: &str,
        stage: &str,
        turn: Option<&LammpsDeformation>,
    ) -> anyhow::Result<State> {
        let record = *self
            .results
            .get(&(run.to_string(), stage.to_string()))
            .ok_or_else(|| anyhow!("results.txt has no line for {run} {stage}"))?;
        let contacts = read_contacts(&self.dir.join(format!("contacts_{run}_{stage}.txt")))?;
        let s = love_weber(&contacts, record.volume);
        let lammps = [
            s[(0, 0)],
            s[(1, 1)],
            s[(2, 2)],
            s[(1, 0)],
            s[(2, 0)],
            s[(2, 1)],
        ];
        let scale = s.trace().abs() / 3.0;
        for (a, b) in lammps.iter().zip(&record.virial) {
            self.virial_rel = self.virial_rel.max((a - b).abs() / scale);
        }
        let mut pairs = Vec::with_capacity(contacts.len());
        for c in &contacts {
            let (a, b) = c.ids;
            let (i, j) = match (self.index.get(&a), self.index.get(&b)) {
                (Some(&i), Some(&j)) => (i, j),
                _ => return Err(anyhow!("contacts_{run}_{stage}.txt: unknown id {a} or {b}")),
            };
            pairs.push((i.min(j), i.max(j)));
        }
        pairs.sort_unstable();
        let at_cap = |c: &&output::Contact| {
            self.spec.friction > 0.0
                && c.tangential.norm() >= (1.0 - 1e-9) * self.spec.friction * c.normal
        };
        let sliding = if input::frictionless(self.spec) {
            0
        } else {
            contacts.iter().filter(at_cap).count()
        };
        Ok(State {
            stress: turn.map_or(s, |d| d.unrotate(&s)),
            record,
            pairs,
            sliding,
        })
    }
}

/// One test's result from its +e and -e runs.
fn test_result(
    files: &mut RunFiles,
    log: &Log,
    packing: &Packing,
    reference: &State,
    (test, overlap): (TestKind, f64),
) -> anyhow::Result<TestResult> {
    let spec = files.spec;
    let mut affine = Vec::new();
    let mut relaxed = Vec::new();
    let mut extra = Map::new();
    let (mut opened, mut closed, mut slid) = (0usize, 0usize, 0usize);
    for sign in [1i8, -1] {
        let case = Case { test, sign };
        let name = case.name();
        let d = LammpsDeformation::new(packing.cell.matrix(), &case.gradient(spec.strain));
        let a = files.state(&name, "affine", Some(&d))?;
        let r = files.state(&name, "relaxed", Some(&d))?;
        let steps = r.record.step - a.record.step;
        let tag = if sign > 0 { "plus" } else { "minus" };
        extra.insert(format!("relax_steps_{tag}"), json!(steps));
        extra.insert(format!("residual_{tag}"), json!(r.record.imbalance));
        extra.insert(
            format!("initial_imbalance_{tag}"),
            json!(a.record.imbalance),
        );
        extra.insert(
            format!("affine_antisymmetric_{tag}"),
            json!(antisymmetric_max(&a.stress)),
        );
        let wall = log.loop_time.get(&name).copied().unwrap_or(0.0);
        extra.insert(format!("loop_time_s_{tag}"), json!(wall));
        opened = opened.max(difference(&reference.pairs, &r.pairs));
        closed = closed.max(difference(&r.pairs, &reference.pairs));
        slid = slid.max(r.sliding);
        affine.push((measured(spec, &a.stress), a.record.imbalance));
        relaxed.push((measured(spec, &r.stress), r.record.imbalance, steps));
    }
    let initial = affine.iter().map(|a| a.1).fold(0.0, f64::max);
    let residual = relaxed.iter().map(|r| r.1).fold(0.0, f64::max);
    let steps = relaxed.iter().map(|r| r.2).max().unwrap_or(0);
    extra.insert("initial_imbalance".into(), json!(initial));
    for (key, pm) in [
        ("linearity_affine", [&affine[0].0, &affine[1].0]),
        ("linearity_relaxed", [&relaxed[0].0, &relaxed[1].0]),
    ] {
        let lin = crate::codes::even_part_linearity(pm[0], pm[1], &reference.stress);
        extra.insert(key.into(), json!(lin));
    }
    extra.insert("contacts_opened".into(), json!(opened));
    extra.insert("contacts_closed".into(), json!(closed));
    extra.insert("contacts_slid".into(), json!(slid));
    extra.insert("converged".into(), json!(residual < spec.tol));
    let (da, dr) = (
        rows(&((affine[0].0 - affine[1].0) * 0.5)),
        rows(&((relaxed[0].0 - relaxed[1].0) * 0.5)),
    );
    let unrelaxed = max_abs_diff(&da, &dr) / max_abs(&dr);
    let (law_affine, law_relaxed) = super::law::contact_point_terms(
        overlap,
        test == TestKind::PureShear,
        if unrelaxed.is_finite() {
            unrelaxed
        } else {
            1.0
        },
    );
    extra.insert(KEY_LAW_AFFINE.into(), json!(law_affine));
    extra.insert(KEY_LAW_RELAXED.into(), json!(law_relaxed));
    Ok(TestResult {
        affine_dstress: da,
        relaxed_dstress: dr,
        relax_steps: steps,
        residual,
        extra,
    })
}

/// Read a finished run directory.
pub(super) fn parse(
    name: &str,
    dir: &Path,
    packing: &Packing,
    packing_path: &Path,
    spec: &TestSpec,
) -> anyhow::Result<ModuliResult> {
    let log = read_log(&dir.join("log.lammps"))?;
    let index = crate::codes::id_index(packing);
    let mut files = RunFiles {
        dir,
        results: read_results(&dir.join("results.txt"))?,
        index,
        spec,
        virial_rel: 0.0,
    };
    let reference = files.state("reference", "state", None)?;
    // no tangential force (alpha = 0 or friction = 0: linear_nohistory 0 0), no contact-point term
    let overlap = if input::frictionless(spec) {
        0.0
    } else {
        survey_law(packing, &spec.material, &spec.law, spec.alpha).tangential_overlap_ratio
    };
    let mut per_test = HashMap::new();
    for test in TestKind::ALL {
        per_test.insert(
            test,
            test_result(&mut files, &log, packing, &reference, (test, overlap))?,
        );
    }
    let tests = Tests {
        uniaxial: per_test.remove(&TestKind::Uniaxial),
        pure_shear: per_test.remove(&TestKind::PureShear),
        biaxial: per_test.remove(&TestKind::Biaxial),
    };
    let method = if input::frictionless(spec) {
        "fire".to_string()
    } else {
        format!(
            "damped dynamics: fix nve/sphere + fix viscous {}",
            input::num(input::drag(packing, spec))
        )
    };
    let mut extra = Map::new();
    extra.insert("relax_method".into(), Value::String(method));
    extra.insert("contact_damping".into(), json!("none"));
    extra.insert(
        "stress_measure".into(),
        json!("symmetric Love-Weber from compute pair/local (force p1 p2 p3 p10 p11 p12)"),
    );
    extra.insert("virial_check".into(), json!(files.virial_rel));
    Ok(assemble_result(
        name,
        log.version,
        packing_path,
        packing,
        &reference.pairs,
        rows(&measured(spec, &reference.stress)),
        tests,
        spec,
        Map::new(),
        extra,
    ))
}
