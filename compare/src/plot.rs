//! Plots of a comparison, as PNG and SVG: affine against relaxed moduli per code, and the
//! |relative difference| of each quantity against its tolerance.
//!
//! All text (titles, tick labels, legends) is drawn by this module, not by plotters' layout, so an
//! SVG always has its text (the viewer renders it). A PNG needs a TTF font to rasterise text: it is
//! looked for in `$CROSSDEM_FONT` and the usual DejaVu/Liberation/FreeFont paths; without one the
//! PNG is drawn without text and the report says so.

use crate::check::{Check, Comparison, Verdict};
use crate::quantity::{Group, Modulus, Stage};
use crate::report::collapse;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// Font files tried, in order, after `$CROSSDEM_FONT`.
const FONT_PATHS: [&str; 5] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
    "/usr/share/fonts/truetype/freefont/FreeSans.ttf",
];

/// Run colours, in run order (the reference first).
const COLOURS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
];

/// The colour of run `k`.
pub fn colour(k: usize) -> RGBColor {
    COLOURS[k % COLOURS.len()]
}

/// The files written and a sentence on how they were drawn.
pub struct Plots {
    /// The PNG and SVG files.
    pub files: Vec<PathBuf>,
    /// How the plots were drawn (for the report).
    pub note: String,
}

/// Find and register a TTF font for the PNG plots once; false when none is found. The font's
/// bytes are kept for the life of the process (plotters needs them `'static`).
pub fn font_available() -> bool {
    static READY: OnceLock<bool> = OnceLock::new();
    *READY.get_or_init(|| {
        let env = std::env::var("CROSSDEM_FONT").ok();
        let candidates = env.iter().map(String::as_str).chain(FONT_PATHS);
        for path in candidates {
            if let Ok(bytes) = std::fs::read(path) {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                    return true;
                }
            }
        }
        false
    })
}

/// What a drawing returns: an error as text.
pub type Res = Result<(), String>;

/// A drawing error as text.
pub fn err<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// Draw `s` at pixel `at` when text is on.
pub fn label<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    text: bool,
    s: &str,
    at: (i32, i32),
    h: HPos,
    size: f64,
) -> Res {
    if !text {
        return Ok(());
    }
    let style = ("sans-serif", size)
        .into_font()
        .color(&BLACK)
        .pos(Pos::new(h, VPos::Center));
    root.draw(&Text::new(s.to_string(), at, style)).map_err(err)
}

/// Decades from 10^lo to 10^hi that bracket the positive values (at least one decade).
pub fn decades(values: impl Iterator<Item = f64>) -> (i32, i32) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite() && *v > 0.0) {
        lo = lo.min(v.log10());
        hi = hi.max(v.log10());
    }
    if !lo.is_finite() {
        return (0, 1);
    }
    let (lo, hi) = (lo.floor() as i32, hi.ceil() as i32);
    (lo, if hi > lo { hi } else { lo + 1 })
}

/// The moduli shown in the affine-relaxed plot, with their axis labels.
const PLOTTED_MODULI: [(Modulus, &str); 4] = [
    (Modulus::M, "M"),
    (Modulus::K, "K"),
    (Modulus::MuPureShear, "mu (pure shear)"),
    (Modulus::MuBiaxial, "mu (biaxial)"),
];

/// Affine (circle) and relaxed (triangle) |modulus| per code, joined by a line, on a log axis.
fn draw_affine_relaxed<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    c: &Comparison,
    text: bool,
) -> Res {
    root.fill(&WHITE).map_err(err)?;
    let runs = &c.results;
    let value =
        |r: &crate::schema::ModuliResult, m: Modulus, s: Stage| m.value(s.moduli(r)).map(f64::abs);
    let all = runs.iter().flat_map(|r| {
        PLOTTED_MODULI
            .iter()
            .flat_map(move |(m, _)| Stage::ALL.map(|s| value(&r.result, *m, s)))
    });
    let (lo, hi) = decades(all.flatten());
    let (ylo, yhi) = (10f64.powi(lo), 10f64.powi(hi));
    let mut chart = ChartBuilder::on(&root)
        .margin_left(90)
        .margin_right(220)
        .margin_top(50)
        .margin_bottom(50)
        .build_cartesian_2d(-0.5f64..3.5f64, (ylo..yhi).log_scale())
        .map_err(err)?;
    let grid = BLACK.mix(0.15);
    for d in lo..=hi {
        let y = 10f64.powi(d);
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(-0.5, y), (3.5, y)],
                grid,
            )))
            .map_err(err)?;
        let (px, py) = chart.backend_coord(&(-0.5, y));
        label(
            &root,
            text,
            &format!("1e{d}"),
            (px - 8, py),
            HPos::Right,
            14.0,
        )?;
    }
    let frame = [
        (-0.5, ylo),
        (3.5, ylo),
        (3.5, yhi),
        (-0.5, yhi),
        (-0.5, ylo),
    ];
    chart
        .draw_series(std::iter::once(PathElement::new(frame.to_vec(), BLACK)))
        .map_err(err)?;
    for (k, (_, name)) in PLOTTED_MODULI.iter().enumerate() {
        let (px, py) = chart.backend_coord(&(k as f64, ylo));
        label(&root, text, name, (px, py + 18), HPos::Center, 15.0)?;
    }
    let n = runs.len().max(1) as f64;
    for (r, run) in runs.iter().enumerate() {
        let col = colour(r);
        let dx = (r as f64 - (n - 1.0) / 2.0) * 0.7 / n;
        for (k, (m, _)) in PLOTTED_MODULI.iter().enumerate() {
            let x = k as f64 + dx;
            let a = value(&run.result, *m, Stage::Affine).filter(|v| *v > 0.0);
            let b = value(&run.result, *m, Stage::Relaxed).filter(|v| *v > 0.0);
            if let (Some(a), Some(b)) = (a, b) {
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        vec![(x, a), (x, b)],
                        col.stroke_width(2),
                    )))
                    .map_err(err)?;
            }
            if let Some(a) = a {
                chart
                    .draw_series(std::iter::once(Circle::new((x, a), 6, col.filled())))
                    .map_err(err)?;
            }
            if let Some(b) = b {
                chart
                    .draw_series(std::iter::once(TriangleMarker::new(
                        (x, b),
                        7,
                        col.filled(),
                    )))
                    .map_err(err)?;
            }
        }
        let (w, _) = root.dim_in_pixel();
        let y = 70 + 24 * r as i32;
        let x0 = w as i32 - 205;
        root.draw(&Circle::new((x0, y), 6, col.filled()))
            .map_err(err)?;
        label(&root, text, &run.label, (x0 + 14, y), HPos::Left, 14.0)?;
    }
    let (w, _) = root.dim_in_pixel();
    label(
        &root,
        text,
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
fn draw_reldiff<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    c: &Comparison,
    text: bool,
) -> Res {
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
    let grid = BLACK.mix(0.15);
    for d in (lo..=hi).step_by(2) {
        let x = 10f64.powi(d);
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(x, -0.5), (x, ytop)],
                grid,
            )))
            .map_err(err)?;
        let (px, py) = chart.backend_coord(&(x, -0.5));
        label(
            &root,
            text,
            &format!("1e{d}"),
            (px, py + 14),
            HPos::Center,
            13.0,
        )?;
    }
    let frame = [
        (xlo, -0.5),
        (xhi, -0.5),
        (xhi, ytop),
        (xlo, ytop),
        (xlo, -0.5),
    ];
    chart
        .draw_series(std::iter::once(PathElement::new(frame.to_vec(), BLACK)))
        .map_err(err)?;
    let nruns = c.results.len().saturating_sub(1).max(1) as f64;
    for (i, row) in rows.iter().enumerate() {
        let y = (nrows - 1 - i) as f64;
        let (px, py) = chart.backend_coord(&(xlo, y));
        label(&root, text, &row.name, (px - 8, py), HPos::Right, 13.0)?;
        for &(r, k) in &row.checks {
            let col = colour(r);
            let yy = y + (r as f64 - 1.0 - (nruns - 1.0) / 2.0) * 0.6 / nruns;
            if k.verdict == Verdict::NotAvailable {
                chart
                    .draw_series(std::iter::once(Cross::new((xlo, yy), 5, BLACK.mix(0.5))))
                    .map_err(err)?;
                continue;
            }
            if k.tolerance.rel > 0.0 {
                let t = k.tolerance.rel.max(xlo);
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        vec![(t, yy - 0.3 / nruns), (t, yy + 0.3 / nruns)],
                        col.stroke_width(2),
                    )))
                    .map_err(err)?;
            }
            let d = k.diff.map(f64::abs).unwrap_or(f64::INFINITY);
            let x = d.clamp(xlo, xhi);
            let style = if d < xlo {
                col.stroke_width(2)
            } else {
                col.filled()
            };
            chart
                .draw_series(std::iter::once(Circle::new((x, yy), 5, style)))
                .map_err(err)?;
            let ring = match k.verdict {
                Verdict::Fail => Some(RED),
                Verdict::Marginal => Some(RGBColor(255, 165, 0)),
                _ => None,
            };
            if let Some(ring) = ring {
                chart
                    .draw_series(std::iter::once(Circle::new(
                        (x, yy),
                        9,
                        ring.stroke_width(2),
                    )))
                    .map_err(err)?;
            }
        }
    }
    let (w, _) = root.dim_in_pixel();
    label(
        &root,
        text,
        &format!(
            "|relative difference| to {} (dot) and tolerance (bar); ring: red fail, orange marginal",
            c.reference
        ),
        (w as i32 / 2, 20),
        HPos::Center,
        16.0,
    )?;
    for (r, run) in c.results.iter().enumerate().skip(1) {
        let x = 240 + 170 * (r as i32 - 1);
        root.draw(&Circle::new((x, 55), 6, colour(r).filled()))
            .map_err(err)?;
        label(&root, text, &run.label, (x + 12, 55), HPos::Left, 14.0)?;
    }
    Ok(())
}

/// Encode an RGB buffer as PNG.
fn write_png(path: &Path, buf: &[u8], (w, h): (u32, u32)) -> std::io::Result<()> {
    let file = std::io::BufWriter::new(std::fs::File::create(path)?);
    let mut enc = png::Encoder::new(file, w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut w = enc.write_header().map_err(std::io::Error::other)?;
    w.write_image_data(buf).map_err(std::io::Error::other)
}

/// Draw one plot to `dir/name.png` (with `png`) and `dir/name.svg` (with `svg`).
pub fn render(
    dir: &Path,
    name: &str,
    size: (u32, u32),
    png: impl FnOnce(DrawingArea<BitMapBackend, Shift>) -> Res,
    svg: impl FnOnce(DrawingArea<SVGBackend, Shift>) -> Res,
) -> std::io::Result<Vec<PathBuf>> {
    let mut buf = vec![0u8; (size.0 * size.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
        png(root).map_err(std::io::Error::other)?;
    }
    let png_path = dir.join(format!("{name}.png"));
    write_png(&png_path, &buf, size)?;
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, size).into_drawing_area();
        svg(root).map_err(std::io::Error::other)?;
    }
    let svg_path = dir.join(format!("{name}.svg"));
    std::fs::write(&svg_path, text)?;
    Ok(vec![png_path, svg_path])
}

/// Write `affine_relaxed.{png,svg}` and `reldiff.{png,svg}` to `dir`.
pub fn write_plots(c: &Comparison, dir: &Path) -> std::io::Result<Plots> {
    write_plots_with(c, dir, font_available())
}

/// [`write_plots`] with the PNG text switched on or off.
fn write_plots_with(c: &Comparison, dir: &Path, png_text: bool) -> std::io::Result<Plots> {
    let mut files = render(
        dir,
        "affine_relaxed",
        (1000, 620),
        |r| draw_affine_relaxed(r, c, png_text),
        |r| draw_affine_relaxed(r, c, true),
    )?;
    let height = 150 + 26 * diff_rows(c).len().max(1) as u32;
    files.extend(render(
        dir,
        "reldiff",
        (1000, height),
        |r| draw_reldiff(r, c, png_text),
        |r| draw_reldiff(r, c, true),
    )?);
    let note = if png_text {
        "Plots: PNG and SVG with labels.".to_string()
    } else {
        format!(
            "Plots: the SVG files have their labels; the PNG files are drawn without text because \
             no TTF font was found (set CROSSDEM_FONT or install fonts-dejavu-core; looked in {}).",
            FONT_PATHS.join(", ")
        )
    };
    Ok(Plots { files, note })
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
        g.moduli = crate::schema::Moduli::from_tests(&g.tests, g.strain);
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

    #[test]
    fn plots_are_written_with_and_without_text() {
        let c = comparison();
        for text in [false, true] {
            if text && !font_available() {
                continue;
            }
            let dir = std::env::temp_dir()
                .join(format!("crossdem-plot-test-{}-{text}", std::process::id()));
            std::fs::create_dir_all(&dir).unwrap();
            let p = write_plots_with(&c, &dir, text).unwrap();
            assert_eq!(p.files.len(), 4);
            let png = std::fs::read(dir.join("reldiff.png")).unwrap();
            assert_eq!(&png[1..4], b"PNG");
            let svg = std::fs::read_to_string(dir.join("reldiff.svg")).unwrap();
            assert!(svg.contains("<svg") && svg.contains("mu_biaxial"));
            assert!(svg.contains("<circle"));
            assert_eq!(p.note.contains("without text"), !text);
            std::fs::remove_dir_all(&dir).unwrap();
        }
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

    #[test]
    fn decades_bracket_the_values() {
        assert_eq!(decades([2e5, 3e8].into_iter()), (5, 9));
        assert_eq!(decades([1e3].into_iter()), (3, 4));
        assert_eq!(decades([0.0, -1.0].into_iter()), (0, 1));
    }
}
