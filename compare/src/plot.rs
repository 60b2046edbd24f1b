//! The plots of a comparison, as PNG and SVG (drawn with [`crate::figure`]): affine against
//! relaxed moduli per code, and the |relative difference| of each quantity against its tolerance.

use crate::check::{Check, Comparison, Verdict};
use crate::figure::{
    colour, decade_grid, decades, err, frame, label, legend_dot, one, path, render, Axis, Draw,
    Res, Ticks,
};
use crate::quantity::{Group, Modulus, Stage};
use crate::report::collapse;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::HPos;
use std::path::{Path, PathBuf};

/// The moduli shown in the affine-relaxed plot, with their axis labels.
const PLOTTED_MODULI: [(Modulus, &str); 4] = [
    (Modulus::M, "M"),
    (Modulus::K, "K"),
    (Modulus::MuPureShear, "mu (pure shear)"),
    (Modulus::MuBiaxial, "mu (biaxial)"),
];

/// Affine (circle) and relaxed (triangle) |modulus| per code, joined by a line, on a log axis.
struct AffineRelaxed<'a>(&'a Comparison);

impl Draw for AffineRelaxed<'_> {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Res {
        draw_affine_relaxed(root, self.0)
    }
}

fn draw_affine_relaxed<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, c: &Comparison) -> Res {
    root.fill(&WHITE).map_err(err)?;
    let runs = &c.results;
    let value =
        |r: &crate::schema::ModuliResult, m: Modulus, s: Stage| m.value(s.moduli(r)).map(f64::abs);
    let all = runs.iter().flat_map(|r| {
        PLOTTED_MODULI
            .iter()
            .flat_map(move |(m, _)| Stage::ALL.map(|s| value(&r.result, *m, s)))
    });
    let (lo, hi) = crate::figure::four_decades(decades(all.flatten()));
    let (ylo, yhi) = (10f64.powi(lo), 10f64.powi(hi));
    let mut chart = ChartBuilder::on(&root)
        .margin_left(90)
        .margin_right(220)
        .margin_top(50)
        .margin_bottom(50)
        .build_cartesian_2d(-0.5f64..3.5f64, (ylo..yhi).log_scale())
        .map_err(err)?;
    let ticks = Ticks {
        unit: "",
        size: 14.0,
        gap: 8,
    };
    decade_grid(&root, &mut chart, Axis::Y, lo..=hi, (-0.5, 3.5), ticks)?;
    frame(&mut chart, (-0.5, 3.5), (ylo, yhi))?;
    for (k, (_, name)) in PLOTTED_MODULI.iter().enumerate() {
        let (px, py) = chart.backend_coord(&(k as f64, ylo));
        label(&root, name, (px, py + 18), HPos::Center, 15.0)?;
    }
    let n = runs.len().max(1) as f64;
    let (w, _) = root.dim_in_pixel();
    for (r, run) in runs.iter().enumerate() {
        let col = colour(r);
        let dx = (r as f64 - (n - 1.0) / 2.0) * 0.7 / n;
        for (k, (m, _)) in PLOTTED_MODULI.iter().enumerate() {
            let x = k as f64 + dx;
            let a = value(&run.result, *m, Stage::Affine).filter(|v| *v > 0.0);
            let b = value(&run.result, *m, Stage::Relaxed).filter(|v| *v > 0.0);
            if let (Some(a), Some(b)) = (a, b) {
                path(&mut chart, vec![(x, a), (x, b)], col.stroke_width(2))?;
            }
            if let Some(a) = a {
                one(&mut chart, Circle::new((x, a), 6, col.filled()))?;
            }
            if let Some(b) = b {
                one(&mut chart, TriangleMarker::new((x, b), 7, col.filled()))?;
            }
        }
        let at = (w as i32 - 205, 70 + 24 * r as i32);
        legend_dot(&root, at, 6, col.filled(), &run.label, (14, 14.0))?;
    }
    label(
        &root,
        "Moduli (Pa): affine (circle) and relaxed (triangle), |value|",
        (w as i32 / 2, 22),
        HPos::Center,
        18.0,
    )
}

/// One row of the relative-difference plot: a name and, per run, its check.
struct DiffRow<'a> {
    name: String,
    checks: Vec<(usize, &'a Check)>,
}

/// The rows: state, the stress and each test's stress changes (worst component), the moduli.
fn diff_rows(c: &Comparison) -> Vec<DiffRow<'_>> {
    let mut rows: Vec<DiffRow> = Vec::new();
    for (r, run) in c.results.iter().enumerate().skip(1) {
        let checks: Vec<&Check> = c
            .checks_of(&run.label)
            .filter(|k| !matches!(k.group, Group::Setup | Group::Consistency))
            .collect();
        for row in collapse(&checks) {
            let name = match row.name.split_once(" (worst") {
                Some((prefix, _)) => prefix.to_string(),
                None => row.name.clone(),
            };
            match rows.iter_mut().find(|x| x.name == name) {
                Some(x) => x.checks.push((r, row.check)),
                None => rows.push(DiffRow {
                    name,
                    checks: vec![(r, row.check)],
                }),
            }
        }
    }
    rows
}

/// Smallest |difference| drawn; exact agreement is drawn there as a hollow marker.
const DIFF_FLOOR: f64 = 1e-16;

/// Per quantity (rows) and run (colour): |relative difference| as a dot and the tolerance as a
/// vertical bar, on a log axis. Failed checks get a red ring, marginal ones an orange ring; a
/// check that could not be made is a grey cross at the left edge.
struct RelDiff<'a>(&'a Comparison);

impl Draw for RelDiff<'_> {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Res {
        draw_reldiff(root, self.0)
    }
}

fn draw_reldiff<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, c: &Comparison) -> Res {
    root.fill(&WHITE).map_err(err)?;
    let rows = diff_rows(c);
    let nrows = rows.len().max(1);
    let diffs = rows.iter().flat_map(|r| {
        r.checks
            .iter()
            .flat_map(|(_, k)| [k.diff.map(f64::abs), Some(k.tolerance.rel)])
    });
    let (_, hi) = decades(diffs.flatten());
    let (lo, hi) = (DIFF_FLOOR.log10() as i32, hi.max(0));
    let (xlo, xhi) = (10f64.powi(lo), 10f64.powi(hi));
    let ytop = nrows as f64 - 0.5;
    let mut chart = ChartBuilder::on(&root)
        .margin_left(230)
        .margin_right(30)
        .margin_top(90)
        .margin_bottom(40)
        .build_cartesian_2d((xlo..xhi).log_scale(), -0.5f64..ytop)
        .map_err(err)?;
    let ticks = Ticks {
        unit: "",
        size: 13.0,
        gap: 14,
    };
    let ds = (lo..=hi).step_by(2);
    decade_grid(&root, &mut chart, Axis::X, ds, (-0.5, ytop), ticks)?;
    frame(&mut chart, (xlo, xhi), (-0.5, ytop))?;
    let nruns = c.results.len().saturating_sub(1).max(1) as f64;
    for (i, row) in rows.iter().enumerate() {
        let y = (nrows - 1 - i) as f64;
        let (px, py) = chart.backend_coord(&(xlo, y));
        label(&root, &row.name, (px - 8, py), HPos::Right, 13.0)?;
        for &(r, k) in &row.checks {
            let col = colour(r);
            let yy = y + (r as f64 - 1.0 - (nruns - 1.0) / 2.0) * 0.6 / nruns;
            if k.verdict == Verdict::NotAvailable {
                one(&mut chart, Cross::new((xlo, yy), 5, BLACK.mix(0.5)))?;
                continue;
            }
            if k.tolerance.rel > 0.0 {
                let t = k.tolerance.rel.max(xlo);
                let bar = vec![(t, yy - 0.3 / nruns), (t, yy + 0.3 / nruns)];
                path(&mut chart, bar, col.stroke_width(2))?;
            }
            let d = k.diff.map(f64::abs).unwrap_or(f64::INFINITY);
            let x = d.clamp(xlo, xhi);
            let style = if d < xlo {
                col.stroke_width(2)
            } else {
                col.filled()
            };
            one(&mut chart, Circle::new((x, yy), 5, style))?;
            let ring = match k.verdict {
                Verdict::Fail => Some(RED),
                Verdict::Marginal => Some(RGBColor(255, 165, 0)),
                _ => None,
            };
            if let Some(ring) = ring {
                one(&mut chart, Circle::new((x, yy), 9, ring.stroke_width(2)))?;
            }
        }
    }
    let (w, _) = root.dim_in_pixel();
    label(
        &root,
        &format!(
            "|relative difference| to {} (dot) and tolerance (bar); ring: red fail, orange marginal",
            c.reference
        ),
        (w as i32 / 2, 20),
        HPos::Center,
        16.0,
    )?;
    for (r, run) in c.results.iter().enumerate().skip(1) {
        let at = (240 + 170 * (r as i32 - 1), 55);
        legend_dot(&root, at, 6, colour(r).filled(), &run.label, (12, 14.0))?;
    }
    Ok(())
}

/// Write `affine_relaxed.{png,svg}` and `reldiff.{png,svg}` to `dir`; returns the files.
pub fn write_plots(c: &Comparison, dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut files = render(dir, "affine_relaxed", (1000, 620), &AffineRelaxed(c))?;
    let height = 150 + 26 * diff_rows(c).len().max(1) as u32;
    files.extend(render(dir, "reldiff", (1000, height), &RelDiff(c))?);
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::{compare, Run};
    use crate::synthetic::{as_code, base, scale_all_stresses};

    fn comparison() -> Comparison {
        let mut y = as_code("yade");
        scale_all_stresses(&mut y, 1.01);
        let mut g = as_code("liggghts");
        g.tests.pure_shear = None;
        g.moduli = crate::schema::Moduli::from_tests_in(&g.tests, g.strain, g.dim());
        let run = |l: &str, r| Run {
            label: l.into(),
            result: r,
        };
        compare(
            run("crossdem", base()),
            vec![
                run("lammps", as_code("lammps")),
                run("yade", y),
                run("liggghts", g),
            ],
        )
    }

    /// Both plots as PNG and SVG, with their text: the row names in the PNG's left margin (where
    /// nothing else is drawn) and as SVG text elements.
    #[test]
    fn plots_are_written_with_their_labels() {
        let c = comparison();
        let dir = std::env::temp_dir().join(format!("crossdem-plot-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let files = write_plots(&c, &dir).unwrap();
        assert_eq!(files.len(), 4);
        let png = dir.join("reldiff.png");
        assert_eq!(&std::fs::read(&png).unwrap()[1..4], b"PNG");
        let height = 150 + 26 * diff_rows(&c).len() as u32;
        let names = crate::figure::ink(&png, 0..220, 90..height - 40).unwrap();
        assert!(names > 1000, "{names} pixels of row names");
        let svg = std::fs::read_to_string(dir.join("reldiff.svg")).unwrap();
        assert!(svg.contains("<circle"));
        let texts = crate::figure::svg_texts(&svg);
        for s in [
            "relaxed.K/mu_biaxial",
            "lammps",
            "yade",
            "liggghts",
            "10⁻¹⁶",
        ] {
            assert!(texts.iter().any(|t| t == s), "{s} in {texts:?}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn rows_collapse_tensors_and_skip_setup_and_consistency() {
        let c = comparison();
        let rows = diff_rows(&c);
        let names: Vec<&str> = rows.iter().map(|r| r.name.as_str()).collect();
        assert!(names.contains(&"uniaxial.affine.*"));
        assert!(names.contains(&"relaxed.K/mu_biaxial"));
        assert!(!names
            .iter()
            .any(|n| n.starts_with("consistency") || *n == "alpha"));
        // Three runs besides the reference in each row.
        assert!(rows.iter().all(|r| r.checks.len() == 3));
    }
}
