//! `crossdem compare`: judge `crossdem.moduli.v1` results quantity by quantity against a
//! reference result, print the table and write the reports and plots.

use super::common::Failed;
use crate::compare::{self, ModuliResult, Run};
use crate::io::InputError;
use anyhow::Context;
use clap::Args;
use std::path::{Path, PathBuf};

/// `crossdem compare` flags.
#[derive(Args, Debug)]
pub struct CompareArgs {
    /// Result files (crossdem.moduli.v1 JSON), from any code.
    #[arg(required = true)]
    pub results: Vec<PathBuf>,
    /// The reference: the code name of one of the results, or a result file.
    #[arg(long, default_value = "crossdem")]
    pub reference: String,
    /// Folder for report.md, report.csv, report.json and the plots (PNG and SVG).
    #[arg(long, default_value = "out/compare")]
    pub out: PathBuf,
    /// Also write explain.md: how each code realises each part of the paper's model.
    #[arg(long)]
    pub explain: bool,
    /// The linear limit: crossdem's `moduli --relax exact` result of the same packing and law;
    /// every result is also judged against it (`consistent, biased` when the codes agree but not
    /// with it).
    #[arg(long)]
    pub linear: Option<PathBuf>,
}

/// Read one result file.
fn load(path: &Path) -> Result<ModuliResult, InputError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| InputError::file(path, format!("cannot read: {e}")))?;
    ModuliResult::from_json(&text).map_err(|e| InputError::file(path, e))
}

/// Labels: the code name, or `code:file-stem` when several results come from the same code.
fn label_runs(loaded: Vec<(PathBuf, ModuliResult)>) -> Vec<(PathBuf, Run)> {
    let codes: Vec<String> = loaded.iter().map(|(_, r)| r.code.clone()).collect();
    loaded
        .into_iter()
        .map(|(p, r)| {
            let label = if codes.iter().filter(|c| **c == r.code).count() > 1 {
                let stem = p.file_stem().map(|s| s.to_string_lossy().into_owned());
                format!("{}:{}", r.code, stem.unwrap_or_default())
            } else {
                r.code.clone()
            };
            (p, Run { label, result: r })
        })
        .collect()
}

/// Split the runs into the reference and the others, by file or by code name.
fn pick_reference(
    reference: &str,
    mut runs: Vec<(PathBuf, Run)>,
) -> Result<(Run, Vec<Run>), InputError> {
    let as_file = Path::new(reference);
    let chosen = if as_file.is_file() {
        // The reference file may also be among the results: it is not compared with itself.
        if let Ok(canon) = as_file.canonicalize() {
            runs.retain(|(p, _)| p.canonicalize().ok().as_ref() != Some(&canon));
        }
        let result = load(as_file)?;
        Run {
            label: result.code.clone(),
            result,
        }
    } else {
        let k = runs
            .iter()
            .position(|(_, r)| r.result.code.eq_ignore_ascii_case(reference))
            .ok_or_else(|| {
                InputError::flag(
                    "--reference",
                    format!(
                        "no result of code {reference:?} among the files and no such file; \
                         give a code of the results or a result file"
                    ),
                )
            })?;
        runs.remove(k).1
    };
    if runs.is_empty() {
        return Err(InputError::flag(
            "--reference",
            "nothing to compare: give at least one result besides the reference",
        ));
    }
    Ok((chosen, runs.into_iter().map(|(_, r)| r).collect()))
}

/// Run the comparison: exit 0 when nothing fails, 1 when a check fails or (with `--linear`) the
/// results agree but not with the linear limit, 2 on a usage error.
pub fn compare(a: CompareArgs) -> anyhow::Result<()> {
    let mut loaded = Vec::new();
    for p in &a.results {
        loaded.push((p.clone(), load(p)?));
    }
    let (reference, runs) = pick_reference(&a.reference, label_runs(loaded))?;
    let c = compare::compare(reference, runs);
    let c = match &a.linear {
        Some(p) => c.anchored(&load(p)?),
        None => c,
    };
    print!("{}", compare::terminal_table(&c));
    let files = compare::write_reports(&c, &a.out, a.explain)
        .with_context(|| format!("cannot write the reports to {}", a.out.display()))?;
    eprintln!("wrote {} files to {}", files.len(), a.out.display());
    if compare::verdict::overall(&c) == compare::verdict::Overall::ConsistentBiased {
        Err(Failed {
            code: 1,
            message: c.summary.clone().unwrap_or_default(),
        }
        .into())
    } else if c.passed() {
        Ok(())
    } else {
        let failed: usize = c.runs.iter().map(|r| r.failed).sum();
        Err(Failed {
            code: 1,
            message: format!(
                "{failed} checks failed against {} (see {})",
                c.reference,
                a.out.join("report.md").display()
            ),
        }
        .into())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn result(code: &str) -> ModuliResult {
        let text = format!(
            r#"{{"schema":"crossdem.moduli.v1","code":"{code}","code_version":"1","packing":"p",
          "n":2,"contacts":1,"z":1.0,"z_no_rattlers":0.0,"rattlers":2,"phi":0.5,"pressure":1.0,
          "stress":[[1,0,0],[0,1,0],[0,0,1]],"alpha":1.0,"friction":0.3,"strain":1e-7,
          "tests":{{"uniaxial":null,"pure_shear":null,"biaxial":null}},
          "moduli":{{"affine":{{"M":null,"K":null,"mu_pure_shear":null,"mu_biaxial":null}},
                    "relaxed":{{"M":null,"K":null,"mu_pure_shear":null,"mu_biaxial":null}}}},
          "wall_s":0.1}}"#
        );
        ModuliResult::from_json(&text).unwrap()
    }

    #[test]
    fn the_reference_is_picked_by_code_and_labels_are_unique() {
        let runs = label_runs(vec![
            (PathBuf::from("a/crossdem.json"), result("crossdem")),
            (PathBuf::from("a/l1.json"), result("lammps")),
            (PathBuf::from("a/l2.json"), result("lammps")),
        ]);
        let (r, others) = pick_reference("crossdem", runs).unwrap();
        assert_eq!(r.label, "crossdem");
        let labels: Vec<&str> = others.iter().map(|o| o.label.as_str()).collect();
        assert_eq!(labels, ["lammps:l1", "lammps:l2"]);
    }

    #[test]
    fn a_missing_reference_or_nothing_to_compare_is_a_usage_error() {
        let runs = label_runs(vec![(PathBuf::from("l.json"), result("lammps"))]);
        let e = pick_reference("crossdem", runs).unwrap_err();
        assert!(e.to_string().contains("no result of code \"crossdem\""));
        let runs = label_runs(vec![(PathBuf::from("c.json"), result("crossdem"))]);
        let e = pick_reference("crossdem", runs).unwrap_err();
        assert!(e.to_string().contains("nothing to compare"));
    }
}
