//! Speed against error: the moduli of one packing by every route (crossdem damped and FIRE
//! relaxation, each reference code) over a ladder of stopping tolerances and time steps, timed, and
//! scored by the relative error of K and mu against the exact linear response.
//!
//! mu is the pure-shear modulus, or the biaxial one where a code has no pure-shear test.

use crate::codes::{run_code, Launcher, ReferenceCode, TestSpec};
use crate::compare::{ModuliResult, ModuliSet};
use crate::dynamics::Damping;
use crate::io::Packing;
use crate::protocol::moduli::{run_moduli, ModuliSettings, RelaxChoice};
use anyhow::Context;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// What to run.
#[derive(Clone)]
pub struct SpeedSettings {
    /// Law and strain; its `tol` and `dt` are replaced by the ladders.
    pub spec: TestSpec,
    /// Stopping tolerances (force-imbalance ratio).
    pub tols: Vec<f64>,
    /// Time steps as fractions of the stable limit.
    pub dt_factors: Vec<f64>,
    /// Reference codes to try.
    pub codes: Vec<&'static dyn ReferenceCode>,
    /// Where the reference codes' run directories go.
    pub work_dir: PathBuf,
    /// Time limit of one reference-code run.
    pub timeout: Duration,
    /// MPI processes for the reference codes.
    pub np: usize,
}

/// One timed run.
#[derive(Debug, Clone)]
pub struct Point {
    /// `crossdem` or a reference code's name.
    pub code: String,
    /// `damped`, `fire` or the code's own relaxation.
    pub method: String,
    /// Stopping tolerance.
    pub tol: f64,
    /// Time step over the stable limit.
    pub dt_factor: f64,
    /// Wall time, s.
    pub wall_s: f64,
    /// Relaxed bulk modulus, Pa.
    pub k: f64,
    /// Relaxed shear modulus, Pa.
    pub mu: f64,
    /// |K / K_exact - 1|.
    pub err_k: f64,
    /// |mu / mu_exact - 1|.
    pub err_mu: f64,
    /// Whether every relaxation reached its tolerance.
    pub converged: bool,
}

impl Point {
    /// The curve this point belongs to.
    pub fn curve(&self) -> String {
        format!("{} {} dt={}", self.code, self.method, self.dt_factor)
    }

    /// The larger of the two errors.
    pub fn error(&self) -> f64 {
        self.err_k.max(self.err_mu)
    }
}

/// Everything measured.
#[derive(Debug, Clone)]
pub struct SpeedReport {
    /// Exact relaxed K, Pa.
    pub k_exact: f64,
    /// Exact relaxed mu (pure shear), Pa.
    pub mu_exact: f64,
    /// Wall time of the exact solve (whole `--relax exact` run), s.
    pub exact_wall_s: f64,
    /// The runs that converged to what their tolerance can give: the points of the curves.
    pub points: Vec<Point>,
    /// Failed routes: runs that did not converge, or said so with an error far above what their
    /// tolerance can give (not plotted), each with the reason.
    pub failed: Vec<(Point, String)>,
    /// Codes or runs that failed: (what, why).
    pub skipped: Vec<(String, String)>,
}

fn k_mu(m: &ModuliSet) -> Option<(f64, f64)> {
    Some((m.k?, m.mu_pure_shear.or(m.mu_biaxial)?))
}

fn crossdem(
    packing: &Packing,
    path: &Path,
    spec: &TestSpec,
    relax: RelaxChoice,
) -> anyhow::Result<ModuliResult> {
    let s = ModuliSettings::new(*spec, relax);
    run_moduli(packing, path, &s).map(|r| r.result)
}

/// A converged row whose error is above this many times the relaxation error its residual allows
/// (plus [`STRAIN_ALLOWANCE`]) is a failed route.
pub const ERROR_FACTOR: f64 = 10.0;

/// What the finite strain of the dynamical tests may cost against the exact linear response
/// (measured below 1.2e-4 on the prepared N = 500 packings at 0.1-10 MPa, `docs/fire_friction.md`).
pub const STRAIN_ALLOWANCE: f64 = 1e-3;

/// Whether a result says it converged: its `converged` key (tolerance reached, no drift, physical
/// moduli; `compare::verdict`), else every residual below `tol`.
fn converged(r: &ModuliResult, tol: f64) -> bool {
    if let Some(c) = r.extra.get("converged").and_then(|v| v.as_bool()) {
        return c;
    }
    [&r.tests.uniaxial, &r.tests.pure_shear, &r.tests.biaxial]
        .iter()
        .filter_map(|t| t.as_ref())
        .all(|t| t.residual < tol)
}

/// The relative error of the relaxed moduli a result's residuals allow: per test the smaller of
/// residual / initial imbalance x |affine - relaxed| / |relaxed| and residual x pressure /
/// |relaxed dstress| (the estimates of `crossdem compare`), the largest over the tests.
pub fn relaxation_error(r: &ModuliResult) -> f64 {
    let mut worst: f64 = 0.0;
    for t in [&r.tests.uniaxial, &r.tests.pure_shear, &r.tests.biaxial]
        .into_iter()
        .flatten()
    {
        let big = |m: &[[f64; 3]; 3]| m.iter().flatten().fold(0.0f64, |a, x| a.max(x.abs()));
        let scale = big(&t.relaxed_dstress);
        if !(scale > 0.0 && t.residual.is_finite()) {
            return f64::INFINITY;
        }
        let mut diff = t.affine_dstress;
        for (row, rel) in diff.iter_mut().zip(&t.relaxed_dstress) {
            for (x, y) in row.iter_mut().zip(rel) {
                *x -= y;
            }
        }
        let by_stress = t.residual * r.pressure.abs() / scale;
        let by_fraction = t
            .extra
            .get("initial_imbalance")
            .and_then(|v| v.as_f64())
            .filter(|v| *v > 0.0)
            .map(|imb0| (t.residual / imb0).min(1.0) * big(&diff) / scale)
            .unwrap_or(f64::INFINITY);
        worst = worst.max(by_stress.min(by_fraction));
    }
    worst
}

/// Why a run is a failed route, if it is: it did not converge, or its error is far above what
/// its residuals allow.
fn failure(p: &Point, r: &ModuliResult) -> Option<String> {
    if !p.converged {
        let mut why = crate::compare::verdict::failures(r);
        if why.is_empty() {
            why.push("did not reach its tolerance".into());
        }
        return Some(format!("not converged: {}", why.join("; ")));
    }
    let allowed = ERROR_FACTOR * relaxation_error(r) + STRAIN_ALLOWANCE;
    (p.error() > allowed).then(|| {
        format!(
            "says converged, but its error {:.2e} is above the {allowed:.2e} its tolerance can give",
            p.error()
        )
    })
}

/// Run the ladders. `progress` gets one line per finished run.
pub fn run_ladder(
    packing: &Packing,
    path: &Path,
    s: &SpeedSettings,
    mut progress: impl FnMut(&str),
) -> anyhow::Result<SpeedReport> {
    let exact = crossdem(packing, path, &s.spec, RelaxChoice::Exact)?;
    let (k_exact, mu_exact) =
        k_mu(&exact.moduli.relaxed).context("the exact solve gave no K or mu")?;
    progress(&format!(
        "crossdem exact: K {k_exact:.6e} Pa, mu {mu_exact:.6e} Pa in {:.3} s",
        exact.wall_s
    ));
    let mut rep = SpeedReport {
        k_exact,
        mu_exact,
        exact_wall_s: exact.wall_s,
        points: Vec::new(),
        failed: Vec::new(),
        skipped: Vec::new(),
    };
    let point = |code: &str, method: &str, tol: f64, f: f64, r: &ModuliResult| {
        k_mu(&r.moduli.relaxed).map(|(k, mu)| Point {
            code: code.into(),
            method: method.into(),
            tol,
            dt_factor: f,
            wall_s: r.wall_s,
            k,
            mu,
            err_k: (k / k_exact - 1.0).abs(),
            err_mu: (mu / mu_exact - 1.0).abs(),
            converged: converged(r, tol),
        })
    };
    // a point of the curves, or a failed route with its reason; the line to show
    let file = |rep: &mut SpeedReport, p: Point, r: &ModuliResult| {
        let why = failure(&p, r);
        let line = format!(
            "{} tol {:e}: {:.3} s, error K {:.2e} mu {:.2e}{}",
            p.curve(),
            p.tol,
            p.wall_s,
            p.err_k,
            p.err_mu,
            why.as_deref()
                .map(|w| format!(": failed route: {w}"))
                .unwrap_or_default()
        );
        match why {
            Some(w) => rep.failed.push((p, w)),
            None => rep.points.push(p),
        }
        line
    };
    let methods = [
        (
            "damped",
            RelaxChoice::Damped(Damping::Local { coefficient: 0.7 }),
        ),
        ("fire", RelaxChoice::Fire),
    ];
    for &f in &s.dt_factors {
        for &tol in &s.tols {
            let mut spec = s.spec;
            spec.tol = tol;
            spec.dt = f * spec.dt_crit;
            for (name, relax) in methods {
                match crossdem(packing, path, &spec, relax) {
                    Ok(r) => {
                        if let Some(p) = point("crossdem", name, tol, f, &r) {
                            progress(&file(&mut rep, p, &r));
                        }
                    }
                    Err(e) => rep.skipped.push((
                        format!("crossdem {name} dt={f} tol={tol:e}"),
                        format!("{e:#}"),
                    )),
                }
            }
            for code in &s.codes {
                if rep.skipped.iter().any(|(w, _)| w == code.name()) {
                    continue;
                }
                let dir = s.work_dir.join(format!("{}-dt{f}-tol{tol:e}", code.name()));
                match run_code(
                    *code,
                    packing,
                    path,
                    &spec,
                    &dir,
                    s.timeout,
                    &Launcher::mpirun(s.np),
                ) {
                    Ok(r) => match point(code.name(), "relax", tol, f, &r) {
                        Some(p) => progress(&file(&mut rep, p, &r)),
                        None => rep
                            .skipped
                            .push((code.name().to_string(), "its result has no K or mu".into())),
                    },
                    Err(e) => {
                        let line = format!("{e:#}").lines().next().unwrap_or("").to_string();
                        progress(&format!("{}: skipped: {line}", code.name()));
                        rep.skipped.push((code.name().to_string(), line));
                    }
                }
            }
        }
    }
    Ok(rep)
}

/// The fastest run of each code (all of its methods) whose larger error is below `threshold`.
pub fn fastest<'a>(points: &'a [Point], code: &str, threshold: f64) -> Option<&'a Point> {
    points
        .iter()
        .filter(|p| p.code == code && p.error() < threshold)
        .min_by(|a, b| a.wall_s.total_cmp(&b.wall_s))
}

/// The fastest run of one method of crossdem below `threshold`.
fn fastest_method<'a>(points: &'a [Point], method: &str, threshold: f64) -> Option<&'a Point> {
    points
        .iter()
        .filter(|p| p.code == "crossdem" && p.method == method && p.error() < threshold)
        .min_by(|a, b| a.wall_s.total_cmp(&b.wall_s))
}

/// The points as CSV.
pub fn to_csv(r: &SpeedReport) -> String {
    let mut s = String::from("code,method,tol,dt_factor,wall_s,K,mu,err_K,err_mu,converged\n");
    for p in &r.points {
        let _ = writeln!(
            s,
            "{},{},{:e},{},{:.6},{:.9e},{:.9e},{:.3e},{:.3e},{}",
            p.code,
            p.method,
            p.tol,
            p.dt_factor,
            p.wall_s,
            p.k,
            p.mu,
            p.err_k,
            p.err_mu,
            p.converged
        );
    }
    s
}

/// The Markdown report: the exact reference, the fastest route of each code to 1 % and 0.1 %, the
/// codes skipped and every run.
pub fn to_markdown(r: &SpeedReport, title: &str, plot_note: &str) -> String {
    let mut s = format!("# Speed against error: {title}\n\n");
    let _ = writeln!(
        s,
        "Reference: `crossdem moduli --relax exact`, K = {:.6e} Pa, mu = {:.6e} Pa, wall time \
         {:.3} s. Error = the larger of |K/K_exact - 1| and |mu/mu_exact - 1| (mu from pure shear, \
         from the biaxial test where a code has none).\n",
        r.k_exact, r.mu_exact, r.exact_wall_s
    );
    let mut codes: Vec<String> = Vec::new();
    for p in &r.points {
        if !codes.contains(&p.code) {
            codes.push(p.code.clone());
        }
    }
    s.push_str("## Fastest route\n\n| route | to 1 % | to 0.1 % |\n| --- | --- | --- |\n");
    let cell = |p: Option<&Point>| match p {
        Some(p) => format!(
            "{:.3} s ({} tol {:e}, dt {} x limit)",
            p.wall_s, p.method, p.tol, p.dt_factor
        ),
        None => "not reached".into(),
    };
    let _ = writeln!(
        s,
        "| crossdem exact | {:.3} s | {:.3} s |",
        r.exact_wall_s, r.exact_wall_s
    );
    for m in ["fire", "damped"] {
        let _ = writeln!(
            s,
            "| crossdem {m} | {} | {} |",
            cell(fastest_method(&r.points, m, 1e-2)),
            cell(fastest_method(&r.points, m, 1e-3))
        );
    }
    for c in codes.iter().filter(|c| c.as_str() != "crossdem") {
        let _ = writeln!(
            s,
            "| {c} | {} | {} |",
            cell(fastest(&r.points, c, 1e-2)),
            cell(fastest(&r.points, c, 1e-3))
        );
    }
    if !r.failed.is_empty() {
        s.push_str(
            "\n## Failed routes (not plotted)\n\n| route | tol | wall s | err K | err mu | why |\n",
        );
        s.push_str("| --- | --- | --- | --- | --- | --- |\n");
        for (p, why) in &r.failed {
            let _ = writeln!(
                s,
                "| {} | {:e} | {:.3} | {:.2e} | {:.2e} | {why} |",
                p.curve(),
                p.tol,
                p.wall_s,
                p.err_k,
                p.err_mu
            );
        }
    }
    if !r.skipped.is_empty() {
        s.push_str("\n## Skipped\n\n");
        for (what, why) in &r.skipped {
            let _ = writeln!(s, "- {what}: {why}");
        }
    }
    s.push_str("\n## Runs\n\n| route | tol | wall s | err K | err mu | converged |\n");
    s.push_str("| --- | --- | --- | --- | --- | --- |\n");
    for p in &r.points {
        let _ = writeln!(
            s,
            "| {} | {:e} | {:.3} | {:.2e} | {:.2e} | {} |",
            p.curve(),
            p.tol,
            p.wall_s,
            p.err_k,
            p.err_mu,
            p.converged
        );
    }
    let _ = writeln!(s, "\n{plot_note}");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(code: &str, method: &str, wall: f64, err: f64) -> Point {
        Point {
            code: code.into(),
            method: method.into(),
            tol: 1e-6,
            dt_factor: 0.5,
            wall_s: wall,
            k: 1.0,
            mu: 1.0,
            err_k: err,
            err_mu: err / 2.0,
            converged: true,
        }
    }

    #[test]
    fn a_converged_row_far_from_exact_is_a_failed_route() {
        let text = include_str!("../../reference_inputs/golden/fcc.json");
        let r = ModuliResult::from_json(text).unwrap();
        assert!(relaxation_error(&r) < 1e-6);
        assert!(failure(&p("crossdem", "fire", 1.0, 1e-4), &r).is_none());
        let why = failure(&p("crossdem", "fire", 1.0, 0.14), &r).expect("14 % is far");
        assert!(why.contains("says converged"), "{why}");
        let mut q = p("crossdem", "fire", 1.0, 1e-4);
        q.converged = false;
        assert!(failure(&q, &r).unwrap().starts_with("not converged"));
    }

    #[test]
    fn fastest_picks_the_quickest_run_under_the_threshold() {
        let pts = vec![
            p("crossdem", "fire", 1.0, 5e-3),
            p("crossdem", "fire", 2.0, 5e-4),
            p("crossdem", "damped", 0.5, 2e-2),
            p("lammps", "relax", 3.0, 5e-4),
        ];
        assert_eq!(fastest(&pts, "crossdem", 1e-2).unwrap().wall_s, 1.0);
        assert_eq!(fastest(&pts, "crossdem", 1e-3).unwrap().wall_s, 2.0);
        assert!(fastest_method(&pts, "damped", 1e-2).is_none());
        let rep = SpeedReport {
            k_exact: 1.0,
            mu_exact: 1.0,
            exact_wall_s: 0.1,
            points: pts,
            failed: Vec::new(),
            skipped: vec![("yade".into(), "yade is not installed".into())],
        };
        let md = to_markdown(&rep, "t", "");
        assert!(md.contains("| crossdem damped | not reached | not reached |"));
        assert!(md.contains("- yade: yade is not installed"));
        assert_eq!(to_csv(&rep).lines().count(), 5);
    }
}
