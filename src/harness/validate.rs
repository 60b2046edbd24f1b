//! `crossdem validate`'s orchestration: run crossdem and each requested installed reference code
//! on one packing, compare every quantity with its tolerance, and write the reports; or, with a
//! golden result, check crossdem's fresh results against it (regression mode). Each code's result
//! is kept in the output folder with a fingerprint of its inputs (and of the executable), so a
//! killed validation resumes: a finished result is reused, never recomputed.

use crate::codes::{self, run_code, Launcher, ReferenceCode, TestSpec};
use crate::compare::{self, Comparison, ModuliResult, Run};
use crate::io::{reuse, write_atomic, Packing, PackingFile};
use crate::material::Material;
use crate::physics::Law;
use crate::progress::{silent, Reporter};
use crate::protocol::moduli::{run_moduli, ModuliSettings, RelaxChoice};
use crate::protocol::prepare::{prepare, Method, PrepareJob};
use crate::protocol::strain_search::{contact_events, run_moduli_auto_strain, secant_line};
use crate::spec::{Fault, PLANTED_CROSSDEM};
use anyhow::Context;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Everything a validation runs on, read and checked by the caller before anything is written.
#[derive(Clone)]
pub struct ValidateSettings {
    /// The installed codes to run (empty with `--codes none` or a golden result).
    pub wanted: Vec<&'static dyn ReferenceCode>,
    /// A line for each code `--codes all` left out because it is not installed.
    pub missing: Vec<String>,
    /// The golden result of regression mode.
    pub golden: Option<ModuliResult>,
    /// The packing and its path (None: the demonstration packing, made in `out/prepare/`).
    pub packing: Option<(Packing, PathBuf)>,
    /// Grain material (resolved from flags, scene and sidecar).
    pub material: Material,
    /// Contact law.
    pub law: Law,
    /// Tangential stiffness multiplier alpha.
    pub alpha: f64,
    /// Coulomb friction coefficient.
    pub friction: f64,
    /// Strain amplitude, or None for `auto`.
    pub strain: Option<f64>,
    /// Relaxation stopping tolerance on the force-imbalance ratio, for every code.
    pub tol: f64,
    /// Wall-clock limit per reference code.
    pub timeout: Duration,
    /// How LAMMPS and LIGGGHTS are started (mpirun, srun, ...).
    pub launcher: Launcher,
    /// Output directory (created by the caller; a validation found there resumes).
    pub out: PathBuf,
    /// A mistake planted in one code's input (`--plant`), and that code's name.
    pub plant: Option<(Fault, &'static str)>,
    /// Where progress and notes go.
    pub progress: Reporter,
}

/// What a validation found.
#[derive(Debug)]
pub enum Outcome {
    /// crossdem alone (`--codes none`): its result file; nothing compared.
    Alone(PathBuf),
    /// The comparison (its reports written), and a line for each installed code that failed.
    Compared {
        /// The comparison.
        comparison: Box<Comparison>,
        /// One line per installed code that failed to run.
        errors: Vec<String>,
        /// The Markdown report.
        report: PathBuf,
    },
}

/// The demonstration packing: `crossdem prepare` of 250 grains at 100 kPa (FIRE scaling steps,
/// static to a force imbalance of 1e-10 so the reference state is far quieter than the tests'
/// tolerance), in DIR/prepare/: small enough for all four codes in a minute or two.
fn demo_packing(dir: &Path, progress: &Reporter) -> anyhow::Result<PathBuf> {
    let mut job = PrepareJob::paper(250, 1e5, 1, Method::Fire, dir.join("prepare"));
    job.progress = progress.clone();
    job.settings.tol_imbalance = 1e-10;
    let path = job.dir.join("packing.csv");
    if Packing::read(&path).is_ok() {
        return Ok(path);
    }
    progress
        .line("preparing a packing of 250 grains at 100 kPa (crossdem prepare --method fire)...");
    let done = prepare(&job)?.context("the preparation stopped early")?;
    Ok(done.path)
}

/// The key of a result's fingerprint: what a rerun must match to reuse the result.
const FINGERPRINT: &str = "validate_fingerprint";

/// A digest of everything a code's result depends on: crossdem's executable, the packing, the
/// spec, the code and the code's executable.
fn fingerprint(packing: &Packing, spec: &TestSpec, code: &dyn ReferenceCode) -> String {
    let exe = codes::executable(code);
    reuse::fingerprint(
        packing,
        &format!("{spec:?} {} {}", code.name(), exe.display()),
    )
}

/// Reuse the result at `path` if an earlier run finished it with these inputs, else compute it
/// and save it (atomically) with its fingerprint.
fn cached(
    path: &Path,
    fingerprint: &str,
    (label, progress): (&str, &Reporter),
    compute: impl FnOnce() -> anyhow::Result<ModuliResult>,
) -> anyhow::Result<ModuliResult> {
    reuse::cached(
        path,
        FINGERPRINT,
        fingerprint,
        (label, progress.as_ref()),
        compute,
    )
}

/// One code's result on the packing, run in `dir` and kept in `file` (reused when an earlier run
/// finished it with these inputs).
pub(crate) fn code_result(
    s: &ValidateSettings,
    code: &dyn ReferenceCode,
    (packing, packing_path): (&Packing, &Path),
    spec: &TestSpec,
    (dir, file): (&Path, &Path),
) -> anyhow::Result<ModuliResult> {
    cached(
        file,
        &fingerprint(packing, spec, code),
        (code.name(), &s.progress),
        || {
            s.progress.line(&format!("{}: running...", code.name()));
            run_code(
                code,
                packing,
                packing_path,
                spec,
                dir,
                s.timeout,
                &s.launcher,
            )
        },
    )
}

/// What the codes gave: their results, a line for each code that failed, and for each failed code
/// whose log shows why (a catalogue cause), its name, the cause and that line of its log.
struct CodeRuns {
    runs: Vec<Run>,
    errors: Vec<String>,
    explained: Vec<(String, &'static str, String)>,
}

/// The catalogue cause a failed code's log shows, with the first line that shows it: a numerical
/// instability (atoms lost or out of range, a nan, a run that blew up) is `unstable-time-step`; the
/// force-imbalance ratio divided by a zero contact force (no grain touches another, on positions
/// where crossdem found contacts: the code's grains are smaller) is `grain-size`.
fn failure_cause(log: &Path) -> Option<(&'static str, String)> {
    let text = std::fs::read_to_string(log).ok()?;
    text.lines().find_map(|l| {
        let lower = l.to_lowercase();
        let unstable = lower.contains("lost atoms")
            || lower.contains("out of range atoms")
            || lower.contains("blew up")
            || lower
                .split(|c: char| !c.is_ascii_alphanumeric())
                .any(|w| w == "nan");
        let no_contact =
            lower.contains("divide by 0") && (lower.contains("fratio") || lower.contains("tratio"));
        let cause = match (unstable, no_contact) {
            (true, _) => "unstable-time-step",
            (false, true) => "grain-size",
            _ => return None,
        };
        Some((cause, format!("{}: {}", log.display(), l.trim())))
    })
}

/// The result with the relaxation tolerance the user requested, so that its residuals are
/// checked against it ([`compare::check::KEY_REQUESTED_TOL`]).
fn with_requested_tol(mut r: ModuliResult, tol: f64) -> ModuliResult {
    r.extra.insert(
        compare::check::KEY_REQUESTED_TOL.into(),
        serde_json::json!(tol),
    );
    r
}

/// Run each code (reusing a finished result).
fn run_codes(s: &ValidateSettings, pp: (&Packing, &Path), spec: &TestSpec) -> CodeRuns {
    let mut runs = Vec::new();
    let mut errors = Vec::new();
    let mut explained = Vec::new();
    for &code in &s.wanted {
        let dir = s.out.join(code.name());
        let file = s.out.join(format!("{}.json", code.name()));
        let planted = s.plant.filter(|(_, name)| *name == code.name());
        let spec = &planted.map_or(*spec, |(f, _)| f.plant(spec));
        match code_result(s, code, pp, spec, (&dir, &file)) {
            Ok(r) => runs.push(Run {
                label: code.name().into(),
                result: with_requested_tol(r, s.tol),
            }),
            Err(e) => {
                if let Some((cause, line)) = failure_cause(&dir.join("log.txt")) {
                    explained.push((code.name().to_string(), cause, line));
                }
                errors.push(format!("{}: {e:#}", code.name()));
            }
        }
    }
    CodeRuns {
        runs,
        errors,
        explained,
    }
}

/// Append a section of lines to report.md (nothing when there are none).
fn append_section(out: &Path, title: &str, lines: &[String]) -> anyhow::Result<()> {
    if lines.is_empty() {
        return Ok(());
    }
    let report = out.join("report.md");
    let mut text = std::fs::read_to_string(&report).unwrap_or_default();
    text.push_str(&format!("\n## {title}\n\n"));
    for line in lines {
        text.push_str(&format!("- {line}\n"));
    }
    write_atomic(&report, text.as_bytes())?;
    Ok(())
}

/// crossdem's settings: the linearity runs and progress for the dynamics, neither for the exact
/// solve (linear by construction, and quick).
fn moduli_settings(spec: &TestSpec, relax: RelaxChoice, progress: &Reporter) -> ModuliSettings {
    let dynamic = relax != RelaxChoice::Exact;
    ModuliSettings {
        spec: *spec,
        relax,
        linearity: dynamic,
        record: None,
        progress: if dynamic { progress.clone() } else { silent() },
    }
}

/// crossdem's own result on the packing (reused when an earlier run finished it). With the
/// automatic strain (`spec.strain` from `auto_strain`, `search`), crossdem's strain search picks
/// the largest strain with the fewest contact events; the caller hands that strain to every code.
/// Kept in `file`.
pub(crate) fn run_crossdem(
    s: &ValidateSettings,
    (packing, packing_path): (&Packing, &Path),
    spec: &TestSpec,
    (search, file): (bool, &Path),
) -> anyhow::Result<ModuliResult> {
    cached(
        file,
        &reuse::fingerprint(packing, &format!("{spec:?} crossdem search {search}")),
        ("crossdem", &s.progress),
        || {
            s.progress.line(&format!(
                "crossdem: moduli on {} ({} grains)",
                packing_path.display(),
                packing.len()
            ));
            let settings = moduli_settings(spec, RelaxChoice::Auto, &s.progress);
            let run = if search {
                run_moduli_auto_strain(packing, packing_path, &settings)?.0
            } else {
                run_moduli(packing, packing_path, &settings)?
            };
            Ok(run.result)
        },
    )
}

/// The strain -> 0 anchor: crossdem's exact linear response (`--relax exact`) of the same packing
/// and law, at the validation's strain (reused when an earlier run finished it).
pub(crate) fn run_linear(
    s: &ValidateSettings,
    (packing, packing_path): (&Packing, &Path),
    spec: &TestSpec,
) -> anyhow::Result<ModuliResult> {
    cached(
        &s.out.join("linear.json"),
        &reuse::fingerprint(packing, &format!("{spec:?} exact")),
        ("linear limit", &s.progress),
        || {
            s.progress
                .line("crossdem: the linear limit (--relax exact)");
            let settings = moduli_settings(spec, RelaxChoice::Exact, &s.progress);
            Ok(run_moduli(packing, packing_path, &settings)?.result)
        },
    )
}

/// With a fault planted in crossdem (`--plant lever-arm`), crossdem's run with it, at the
/// validation's strain, as one more run beside the true crossdem (kept in
/// `crossdem-planted.json`, reused when an earlier run finished it).
fn planted_crossdem(
    s: &ValidateSettings,
    pp: (&Packing, &Path),
    spec: &TestSpec,
) -> anyhow::Result<Option<Run>> {
    let Some((fault, PLANTED_CROSSDEM)) = s.plant else {
        return Ok(None);
    };
    let file = s.out.join(format!("{PLANTED_CROSSDEM}.json"));
    let mut result = run_crossdem(s, pp, &fault.plant(spec), (false, &file))?;
    result
        .extra
        .insert("planted_fault".into(), serde_json::json!(fault.id()));
    Ok(Some(Run {
        label: PLANTED_CROSSDEM.into(),
        result: with_requested_tol(result, s.tol),
    }))
}

/// What the strain search says when it found no strain in reach that keeps every contact: the
/// strain every code is given, the events there, and which modulus that gives.
fn strain_notes(ours: &ModuliResult) -> Vec<String> {
    let Some(search) = ours.extra.get("strain_search") else {
        return Vec::new();
    };
    if search["clean"].as_bool() != Some(false) {
        return Vec::new();
    }
    vec![format!(
        "--strain auto: no strain in reach keeps every contact ({} contact events in crossdem at \
         strain {:e}, the fewest of the strains tried; the search stopped: {}); every code is \
         given that strain, and {}",
        contact_events(ours),
        ours.strain,
        search["stopped"].as_str().unwrap_or("?"),
        secant_line(&search["secant"])
    )]
}

/// Run the validation and write its reports (report.md, report.csv, report.json, the plots)
/// to `s.out`. Codes `--codes all` found not installed, and codes that failed to run, are listed
/// at the end of report.md, never counted as passed.
pub fn validate(s: &ValidateSettings) -> anyhow::Result<Outcome> {
    let (packing, packing_path) = match &s.packing {
        Some(pp) => pp.clone(),
        None => {
            let p = demo_packing(&s.out, &s.progress)?;
            (Packing::read(&p)?, p)
        }
    };
    let (alpha, friction, strain) = match &s.golden {
        Some(g) => (g.alpha, g.friction, Some(g.strain)),
        None => (s.alpha, s.friction, s.strain),
    };
    let mut spec = TestSpec::with_law(&packing, s.material, s.law, (alpha, friction), strain);
    spec.tol = s.tol;
    let pp = (&packing, packing_path.as_path());
    let ours = run_crossdem(
        s,
        pp,
        &spec,
        (strain.is_none(), &s.out.join("crossdem.json")),
    )?;
    spec.strain = ours.strain;
    let notes = strain_notes(&ours);
    for n in &notes {
        s.progress.line(&format!("validate: {n}"));
    }
    let planted = planted_crossdem(s, pp, &spec)?;
    if s.golden.is_none() && s.wanted.is_empty() && planted.is_none() {
        return Ok(Outcome::Alone(s.out.join("crossdem.json")));
    }
    let (comparison, errors) = match &s.golden {
        Some(g) => (compare::regression(&ours, g), Vec::new()),
        None => {
            let CodeRuns {
                mut runs,
                errors,
                explained,
            } = run_codes(s, pp, &spec);
            runs.extend(planted);
            if runs.is_empty() && explained.is_empty() {
                return Err(anyhow::anyhow!(
                    "no reference code ran ({}); see each code's log.txt under {}",
                    errors.join("; "),
                    s.out.display()
                ));
            }
            let ours = Run {
                label: "crossdem".into(),
                result: with_requested_tol(ours, s.tol),
            };
            let c = explained
                .iter()
                .fold(compare::compare(ours, runs), |c, (code, cause, line)| {
                    c.with_failed_run(code, cause, line)
                });
            (c, errors)
        }
    };
    let comparison = comparison.anchored(&run_linear(s, pp, &spec)?);
    write_report(&comparison, &s.out)?;
    append_section(&s.out, "The strain", &notes)?;
    if let Some((f, code)) = s.plant {
        append_section(
            &s.out,
            "Planted fault",
            &[format!(
                "`--plant {}`: {code} was given this mistake on purpose (docs/faults.md); the \
                 report must fail it with its cause",
                f.id()
            )],
        )?;
    }
    append_section(
        &s.out,
        "Codes not run (counted as not run, never as passed)",
        &[s.missing.clone(), errors.clone()].concat(),
    )?;
    let not_run = [s.missing.clone(), errors.clone()].concat();
    compare::html::write_comparison(&comparison, &s.out, &not_run)?;
    for line in not_run {
        s.progress.line(&format!("not run: {line}"));
    }
    Ok(Outcome::Compared {
        comparison: Box::new(comparison),
        errors,
        report: s.out.join("report.md"),
    })
}

/// The one place a validation's reports (report.md, report.csv, report.json, plots, explain.md)
/// are written.
fn write_report(comparison: &Comparison, out: &Path) -> anyhow::Result<()> {
    compare::write_reports(comparison, out, true)
        .with_context(|| format!("cannot write the reports to {}", out.display()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::failure_cause;

    fn cause_of(log: &str) -> Option<&'static str> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("log.txt");
        std::fs::write(&path, log).unwrap();
        failure_cause(&path).map(|(cause, line)| {
            assert!(line.contains("log.txt: "), "{line}");
            cause
        })
    }

    #[test]
    fn a_failed_codes_log_names_its_cause_or_none() {
        let lost = "Step v_imbalance\n10 0.0007\nERROR: Lost atoms: original 250 current 57\n";
        assert_eq!(cause_of(lost), Some("unstable-time-step"));
        assert_eq!(cause_of("10 -nan 3.0\n"), Some("unstable-time-step"));
        let divide = "ERROR on proc 0: Variable fratio: Divide by 0 in variable formula\n";
        assert_eq!(cause_of(divide), Some("grain-size"));
        assert_eq!(
            cause_of("timings in nanoseconds\nERROR: Unknown command\n"),
            None
        );
    }
}
