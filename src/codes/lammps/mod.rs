//! LAMMPS (`pair_style granular`, package GRANULAR): generator, runner and parser.
//!
//! The law is `hertz/material` (F_n = (4/3) E* sqrt(R* delta) delta) with `tangential
//! mindlin/force` (incremental tangential force, k_t = alpha 8 G* a) and no damping. Every strained
//! run restarts from the data file, loads the tangential springs by moving the grains with the
//! affine velocity field (`fix nve/noforce` + `fix deform ... remap v`), measures with `run 0`,
//! relaxes at fixed cell (FIRE when the law has no tangential force, damped dynamics otherwise)
//! and measures again. Each state's contacts are dumped with full precision and the symmetric
//! Love-Weber stress is formed here from them (LAMMPS' own virial is kept as a cross-check).

pub mod bench;
pub mod deform;
pub mod input;
pub mod output;

use super::{assemble_result, ReferenceCode, TestSpec};
use crate::compare::{ModuliResult, TestResult, Tests};
use crate::io::{InputError, Packing};
use crate::measure::survey::survey;
use crate::measure::{antisymmetric_max, rows, symmetric};
use anyhow::{anyhow, Context};
use deform::{restricted_form_error, Case, LammpsDeformation, Test};
use nalgebra::Matrix3;
use output::{love_weber, read_contacts, read_log, read_results, Record};
use serde_json::{json, Map, Value};
use std::collections::HashMap;
use std::path::Path;
use std::process::Command;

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

/// How many of the sorted pairs `a` are not in the sorted pairs `b`.
fn difference(a: &[(usize, usize)], b: &[(usize, usize)]) -> usize {
    a.iter().filter(|p| b.binary_search(p).is_err()).count()
}

/// The LAMMPS reference code.
pub struct Lammps;

/// The input's driver file.
pub const DRIVER: &str = "in.moduli";

/// Output files a run writes (removed when a directory is emitted again).
const OUTPUTS: [&str; 2] = ["results.txt", "log.lammps"];

fn source_name(packing_path: &Path) -> String {
    packing_path
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "packing".into())
}

impl ReferenceCode for Lammps {
    fn name(&self) -> &'static str {
        "lammps"
    }
    fn program(&self) -> &'static str {
        "lmp"
    }
    fn apt_package(&self) -> &'static str {
        "lammps"
    }

    fn emit(
        &self,
        packing: &Packing,
        packing_path: &Path,
        spec: &TestSpec,
        dir: &Path,
    ) -> anyhow::Result<()> {
        if let Some(why) = restricted_form_error(packing.cell.matrix()) {
            return Err(InputError::field(
                &crate::io::packing::sidecar_path(packing_path),
                "h",
                why,
            )
            .into());
        }
        let source = source_name(packing_path);
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        for entry in std::fs::read_dir(dir)? {
            let name = entry?.file_name().to_string_lossy().into_owned();
            let stale = OUTPUTS.contains(&name.as_str())
                || (name.starts_with("contacts_") && name.ends_with(".txt"));
            if stale {
                std::fs::remove_file(dir.join(&name))?;
            }
        }
        let write = |name: &str, text: String| -> anyhow::Result<()> {
            crate::io::write_atomic(&dir.join(name), text.as_bytes())
                .with_context(|| format!("cannot write {}", dir.join(name).display()))
        };
        write(
            "packing.data",
            input::data_file(packing, &source, spec.material.density),
        )?;
        write("setup.lmp", input::setup_file(packing, spec))?;
        write("measure.lmp", input::measure_file())?;
        let overlap = survey(packing, &spec.material, spec.alpha).mean_overlap_ratio;
        for case in Case::all() {
            write(
                &format!("case_{}.lmp", case.name()),
                input::case_file(&case, packing, spec, overlap),
            )?;
        }
        write(DRIVER, input::driver_file(packing, &source, spec))?;
        write("README.md", input::readme(&source, spec))?;
        Ok(())
    }

    fn command(&self, _dir: &Path, np: usize) -> Command {
        if np > 1 {
            let mut c = Command::new("mpirun");
            c.args(["--allow-run-as-root", "-np", &np.to_string()])
                .arg(super::runner::executable(self));
            c.args(["-in", DRIVER]);
            c
        } else {
            let mut c = Command::new(super::runner::executable(self));
            c.args(["-in", DRIVER]);
            c
        }
    }

    fn parse(
        &self,
        dir: &Path,
        packing: &Packing,
        packing_path: &Path,
        spec: &TestSpec,
    ) -> anyhow::Result<ModuliResult> {
        let results = read_results(&dir.join("results.txt"))?;
        let log = read_log(&dir.join("log.lammps"))?;
        let index: HashMap<u64, usize> = packing
            .ids
            .iter()
            .enumerate()
            .map(|(k, id)| (*id, k))
            .collect();
        let mut virial_rel: f64 = 0.0;
        // One recorded state, with its stress turned into the protocol's frame.
        let mut state = |run: &str,
                         stage: &str,
                         turn: Option<&LammpsDeformation>|
         -> anyhow::Result<State> {
            let record = *results
                .get(&(run.to_string(), stage.to_string()))
                .ok_or_else(|| anyhow!("results.txt has no line for {run} {stage}"))?;
            let contacts = read_contacts(&dir.join(format!("contacts_{run}_{stage}.txt")))?;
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
                virial_rel = virial_rel.max((a - b).abs() / scale);
            }
            let mut pairs = Vec::with_capacity(contacts.len());
            for c in &contacts {
                let (a, b) = c.ids;
                let (i, j) = match (index.get(&a), index.get(&b)) {
                    (Some(&i), Some(&j)) => (i, j),
                    _ => return Err(anyhow!("contacts_{run}_{stage}.txt: unknown id {a} or {b}")),
                };
                pairs.push((i.min(j), i.max(j)));
            }
            pairs.sort_unstable();
            let at_cap = |c: &&output::Contact| {
                spec.friction > 0.0
                    && c.tangential.norm() >= (1.0 - 1e-9) * spec.friction * c.normal
            };
            let sliding = if input::frictionless(spec) {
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
        };

        let reference = state("reference", "state", None)?;
        let mut per_test = HashMap::new();
        for test in Test::ALL {
            let mut affine = Vec::new();
            let mut relaxed = Vec::new();
            let mut extra = Map::new();
            let (mut opened, mut closed, mut slid) = (0usize, 0usize, 0usize);
            for sign in [1i8, -1] {
                let case = Case { test, sign };
                let name = case.name();
                let d = LammpsDeformation::new(packing.cell.matrix(), &case.gradient(spec.strain));
                let a = state(&name, "affine", Some(&d))?;
                let r = state(&name, "relaxed", Some(&d))?;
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
                affine.push((symmetric(&a.stress), a.record.imbalance));
                relaxed.push((symmetric(&r.stress), r.record.imbalance, steps));
            }
            let initial = affine.iter().map(|a| a.1).fold(0.0, f64::max);
            let residual = relaxed.iter().map(|r| r.1).fold(0.0, f64::max);
            let steps = relaxed.iter().map(|r| r.2).max().unwrap_or(0);
            extra.insert("initial_imbalance".into(), json!(initial));
            for (key, pm) in [
                ("linearity_affine", [&affine[0].0, &affine[1].0]),
                ("linearity_relaxed", [&relaxed[0].0, &relaxed[1].0]),
            ] {
                let lin = super::even_part_linearity(pm[0], pm[1], &reference.stress);
                extra.insert(key.into(), json!(lin));
            }
            extra.insert("contacts_opened".into(), json!(opened));
            extra.insert("contacts_closed".into(), json!(closed));
            extra.insert("contacts_slid".into(), json!(slid));
            extra.insert("converged".into(), json!(residual < spec.tol));
            per_test.insert(
                test,
                TestResult {
                    affine_dstress: rows(&((affine[0].0 - affine[1].0) * 0.5)),
                    relaxed_dstress: rows(&((relaxed[0].0 - relaxed[1].0) * 0.5)),
                    relax_steps: steps,
                    residual,
                    extra,
                },
            );
        }
        let tests = Tests {
            uniaxial: per_test.remove(&Test::Uniaxial),
            pure_shear: per_test.remove(&Test::PureShear),
            biaxial: per_test.remove(&Test::Biaxial),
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
        extra.insert("virial_check".into(), json!(virial_rel));
        Ok(assemble_result(
            self.name(),
            log.version,
            packing_path,
            packing,
            &reference.pairs,
            rows(&symmetric(&reference.stress)),
            tests,
            spec,
            Map::new(),
            extra,
        ))
    }
}
