//! `crossdem strain-sweep`: the relaxed moduli K, mu_pure_shear and mu_biaxial of crossdem and of
//! each requested installed reference code against the strain amplitude, beside crossdem's exact
//! linear response (`--relax exact`, the strain -> 0 limit) and crossdem's contact events
//! (opened, closed, slid) at each strain. It shows where a finite strain stops measuring the
//! linear modulus (near jamming, contacts open or slide at strains far below the usual 1e-6 of
//! the overlap), which is why two studies at different strains disagree on mu.
//!
//! The recommended strain is the largest strain at which no contact opened, closed or slid in
//! crossdem and every relaxed modulus of crossdem is within [`LINEAR_TOL`] (relative) of the
//! linear limit. Each run is kept with a fingerprint (as `validate` keeps its), so a rerun resumes:
//! crossdem's in `DIR/crossdem/e<k>.json`, each code's in `DIR/<code>/e<k>/` and
//! `DIR/<code>/e<k>.json`, the linear limit in `DIR/linear.json`. Pa, compression positive.

use crate::codes::TestSpec;
use crate::compare::anchor::EVENT_KEYS;
use crate::compare::chart::{AxisSpec, Chart, Mark, Series, THEORY};
use crate::compare::figure::colour;
use crate::compare::quantity::Modulus;
use crate::compare::ticks::Unit;
use crate::compare::ModuliResult;
use crate::harness::validate::{code_result, run_crossdem, run_linear, ValidateSettings};
use crate::io::{write_atomic, Packing};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Relative distance from the linear limit within which a relaxed modulus counts as linear.
pub const LINEAR_TOL: f64 = 1e-3;

/// The moduli of the sweep.
pub const SWEPT: [Modulus; 3] = [Modulus::K, Modulus::MuPureShear, Modulus::MuBiaxial];

/// One code's relaxed moduli at one strain.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepRow {
    /// `crossdem`, `lammps`, ...
    pub code: String,
    /// Strain amplitude.
    pub strain: f64,
    /// Relaxed K, mu_pure_shear, mu_biaxial, Pa (None where the code does not measure one).
    pub moduli: [Option<f64>; 3],
    /// Contacts opened, closed, slid over the three tests (crossdem only).
    pub events: Option<[u64; 3]>,
}

/// What a sweep found.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// The strains, increasing.
    pub strains: Vec<f64>,
    /// The linear limit's K, mu_pure_shear, mu_biaxial, Pa.
    pub linear: [Option<f64>; 3],
    /// Every run that finished, strain by strain.
    pub rows: Vec<SweepRow>,
    /// The smallest strain at which a contact opened or slid in crossdem.
    pub first_event: Option<f64>,
    /// The recommended strain (the rule in the module doc), if any strain qualifies.
    pub recommended: Option<f64>,
    /// A line for each run that failed.
    pub errors: Vec<String>,
    /// The files written.
    pub files: Vec<PathBuf>,
}

impl SweepRow {
    /// (value - linear) / linear of each modulus.
    pub fn rel(&self, linear: &[Option<f64>; 3]) -> [Option<f64>; 3] {
        let mut r = [None; 3];
        for k in 0..3 {
            if let (Some(v), Some(l)) = (self.moduli[k], linear[k]) {
                r[k] = Some((v - l) / l);
            }
        }
        r
    }
}

fn moduli_of(r: &ModuliResult) -> [Option<f64>; 3] {
    SWEPT.map(|m| m.value(&r.moduli.relaxed))
}

/// Contacts opened, closed and slid, each summed over the three tests.
fn events_of(r: &ModuliResult) -> [u64; 3] {
    let tests = [&r.tests.uniaxial, &r.tests.pure_shear, &r.tests.biaxial];
    EVENT_KEYS.map(|key| {
        tests
            .iter()
            .filter_map(|t| t.as_ref())
            .filter_map(|t| t.extra.get(key).and_then(|v| v.as_u64()))
            .sum()
    })
}

/// Run the sweep over `strains` (any order; sorted and deduplicated here) on `s`'s packing with
/// `s`'s codes and law, and write the table and figures into `s.out`.
pub fn strain_sweep(s: &ValidateSettings, strains: &[f64]) -> anyhow::Result<Sweep> {
    let (packing, packing_path) = s
        .packing
        .clone()
        .ok_or_else(|| anyhow::anyhow!("strain-sweep needs a packing"))?;
    let mut strains = strains.to_vec();
    strains.sort_by(f64::total_cmp);
    strains.dedup();
    let pp = (&packing, packing_path.as_path());
    let spec_at = |e: f64| {
        let mut spec =
            TestSpec::with_law(&packing, s.material, s.law, (s.alpha, s.friction), Some(e));
        spec.tol = s.tol;
        spec
    };
    let linear = moduli_of(&run_linear(s, pp, &spec_at(strains[0]))?);
    let mut rows = Vec::new();
    let mut errors = Vec::new();
    for (k, &e) in strains.iter().enumerate() {
        let spec = spec_at(e);
        s.progress.line(&format!(
            "strain-sweep: strain {e:e} ({}/{})",
            k + 1,
            strains.len()
        ));
        let file = s.out.join("crossdem").join(format!("e{k}.json"));
        let ours = run_crossdem(s, pp, &spec, (false, &file))?;
        rows.push(SweepRow {
            code: "crossdem".into(),
            strain: e,
            moduli: moduli_of(&ours),
            events: Some(events_of(&ours)),
        });
        for &code in &s.wanted {
            let dir = s.out.join(code.name()).join(format!("e{k}"));
            let file = s.out.join(code.name()).join(format!("e{k}.json"));
            match code_result(s, code, pp, &spec, (&dir, &file)) {
                Ok(r) => rows.push(SweepRow {
                    code: code.name().into(),
                    strain: e,
                    moduli: moduli_of(&r),
                    events: None,
                }),
                Err(err) => errors.push(format!("{} at strain {e:e}: {err:#}", code.name())),
            }
        }
    }
    let mut sweep = Sweep {
        first_event: first_event(&rows),
        recommended: recommended(&rows, &linear),
        strains,
        linear,
        rows,
        errors,
        files: Vec::new(),
    };
    sweep.files = write_outputs(&sweep, &s.out, &packing)?;
    Ok(sweep)
}

fn crossdem_rows(rows: &[SweepRow]) -> impl Iterator<Item = &SweepRow> {
    rows.iter().filter(|r| r.code == "crossdem")
}

/// The smallest strain at which a contact opened or slid in crossdem.
fn first_event(rows: &[SweepRow]) -> Option<f64> {
    crossdem_rows(rows)
        .filter(|r| r.events.is_some_and(|[o, _, slid]| o + slid > 0))
        .map(|r| r.strain)
        .reduce(f64::min)
}

/// The largest strain with no contact event in crossdem and every relaxed modulus within
/// [`LINEAR_TOL`] of the linear limit.
fn recommended(rows: &[SweepRow], linear: &[Option<f64>; 3]) -> Option<f64> {
    crossdem_rows(rows)
        .filter(|r| r.events.is_some_and(|ev| ev.iter().sum::<u64>() == 0))
        .filter(|r| {
            r.rel(linear)
                .iter()
                .all(|d| d.is_none_or(|d| d.abs() <= LINEAR_TOL))
        })
        .map(|r| r.strain)
        .reduce(f64::max)
}

/// A row's cells: code, strain, the three moduli (`m`), their distances from the linear limit
/// (`d`) and the three event counts, `blank` where there is none.
fn cells(
    r: &SweepRow,
    linear: &[Option<f64>; 3],
    fmt: [&dyn Fn(f64) -> String; 2],
    blank: &str,
) -> Vec<String> {
    let mut v = vec![r.code.clone(), format!("{:e}", r.strain)];
    v.extend(r.moduli.iter().map(|x| x.map_or(blank.into(), fmt[0])));
    v.extend(r.rel(linear).iter().map(|x| x.map_or(blank.into(), fmt[1])));
    match r.events {
        Some(e) => v.extend(e.iter().map(|n| n.to_string())),
        None => v.extend([blank.to_string(), blank.into(), blank.into()]),
    }
    v
}

fn num(v: f64) -> String {
    format!("{v:e}")
}

/// strain_sweep.csv: one row per code and strain, and the linear limit as `linear` at strain 0.
fn csv(sw: &Sweep) -> String {
    let mut t = String::from(
        "code,strain,K,mu_pure_shear,mu_biaxial,rel_K,rel_mu_pure_shear,rel_mu_biaxial,\
         contacts_opened,contacts_closed,contacts_slid\n",
    );
    let lin = sw.linear.map(|v| v.map_or(String::new(), num));
    let _ = writeln!(t, "linear,0,{},{},{},0,0,0,,,", lin[0], lin[1], lin[2]);
    for r in &sw.rows {
        let _ = writeln!(t, "{}", cells(r, &sw.linear, [&num, &num], "").join(","));
    }
    t
}

fn markdown(sw: &Sweep, packing: &Packing) -> String {
    let mut t = format!(
        "# Strain sweep\n\n{} grains. Relaxed moduli (Pa, compression positive) against the strain \
         amplitude; the linear limit is crossdem's exact linear response (`--relax exact`). \
         Contact events are crossdem's (opened/closed/slid over the three tests).\n\n",
        packing.len()
    );
    let lin = sw
        .linear
        .map(|v| v.map_or("-".into(), |v| format!("{v:.6e}")));
    let _ = writeln!(
        t,
        "Linear limit: K = {}, mu_pure_shear = {}, mu_biaxial = {}.\n",
        lin[0], lin[1], lin[2]
    );
    t.push_str(
        "| code | strain | K | mu_pure_shear | mu_biaxial | rel K | rel mu_pure_shear | \
         rel mu_biaxial | opened | closed | slid |\n|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let six = |v: f64| format!("{v:.6e}");
    for r in &sw.rows {
        let row = cells(r, &sw.linear, [&six, &crate::compare::anchor::percent], "-");
        let _ = writeln!(t, "| {} |", row.join(" | "));
    }
    t.push_str(&format!("\n{}\n", summary(sw)));
    if !sw.errors.is_empty() {
        t.push_str("\n## Runs that failed (not counted)\n\n");
        for e in &sw.errors {
            let _ = writeln!(t, "- {e}");
        }
    }
    t
}

/// The sweep's conclusion in two sentences: the first-event strain and the recommended strain.
pub fn summary(sw: &Sweep) -> String {
    let first = match sw.first_event {
        Some(e) => format!("The first contact opens or slides in crossdem at strain {e:e}."),
        None => "No contact opens or slides in crossdem at any strain of the sweep.".into(),
    };
    let rec = match sw.recommended {
        Some(e) => format!(
            "Recommended strain: {e:e} (the largest with no contact event in crossdem and every \
             relaxed modulus within {LINEAR_TOL:e} of the linear limit)."
        ),
        None => format!(
            "No strain of the sweep qualifies (no contact event in crossdem and every relaxed \
             modulus within {LINEAR_TOL:e} of the linear limit): try smaller strains."
        ),
    };
    format!("{first} {rec}")
}

/// One modulus against the strain: every code a series, the linear limit a dashed line and the
/// first event a vertical dashed line.
fn chart(sw: &Sweep, k: usize) -> Chart {
    let key = SWEPT[k].key();
    let mut codes: Vec<&str> = Vec::new();
    for r in &sw.rows {
        if !codes.contains(&r.code.as_str()) {
            codes.push(&r.code);
        }
    }
    let mut series: Vec<Series> = codes
        .iter()
        .enumerate()
        .map(|(c, code)| {
            let pts = sw
                .rows
                .iter()
                .filter(|r| r.code == *code)
                .filter_map(|r| Some((r.strain, r.moduli[k]?)))
                .collect();
            // crossdem a line, so the codes' open circles on it stay visible
            let mark = if c == 0 { Mark::Line } else { Mark::Open };
            Series::new(code, pts, mark, colour(c))
        })
        // a code that does not measure this modulus (LIGGGHTS's pure shear) is left out
        .filter(|s| !s.points.is_empty())
        .collect();
    let (x0, x1) = (sw.strains[0], sw.strains[sw.strains.len() - 1]);
    if let Some(l) = sw.linear[k] {
        series.push(Series::new(
            "linear limit",
            vec![(x0, l), (x1, l)],
            Mark::Dashed,
            THEORY,
        ));
    }
    let ys = series.iter().flat_map(|s| s.points.iter().map(|p| p.1));
    let (lo, hi) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
        (a.min(y), b.max(y))
    });
    if let (Some(e), true) = (sw.first_event, lo.is_finite()) {
        series.push(Series::new(
            "first contact event",
            vec![(e, lo), (e, hi)],
            Mark::Dashed,
            colour(codes.len()),
        ));
    }
    Chart {
        title: format!("relaxed {key} against the strain"),
        x: AxisSpec::new("strain", Unit::Plain(""), true),
        y: AxisSpec::new(key, Unit::Si("Pa"), false),
        series,
    }
}

fn write_outputs(sw: &Sweep, out: &Path, packing: &Packing) -> anyhow::Result<Vec<PathBuf>> {
    let mut files = vec![out.join("strain_sweep.csv"), out.join("strain_sweep.md")];
    write_atomic(&files[0], csv(sw).as_bytes())?;
    write_atomic(&files[1], markdown(sw, packing).as_bytes())?;
    for (k, q) in SWEPT.iter().enumerate() {
        let name = format!("strain_sweep_{}", q.key());
        files.extend(chart(sw, k).write(out, &name)?);
    }
    Ok(files)
}
