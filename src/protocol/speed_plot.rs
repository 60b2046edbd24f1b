//! `speed_vs_error.{png,svg}`: wall time against the relative error of K (left) and mu (right),
//! log-log, one curve per code, method and time step, the exact solve as a dashed line. Text is
//! drawn as in `crossdem compare`'s plots: always in the SVG, in the PNG only when a TTF font is
//! found (`crate::compare::plot::font_available`).

use super::speed::{Point, SpeedReport};
use crate::compare::plot::font_available;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::{Path, PathBuf};

const COLOURS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

/// Errors below this are drawn at it (a log axis has no zero).
const ERROR_FLOOR: f64 = 1e-9;

type Res = Result<(), String>;

fn err<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

fn text<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    on: bool,
    s: &str,
    at: (i32, i32),
    h: HPos,
) -> Res {
    if !on {
        return Ok(());
    }
    let style = ("sans-serif", 14.0)
        .into_font()
        .color(&BLACK)
        .pos(Pos::new(h, VPos::Center));
    root.draw(&Text::new(s.to_string(), at, style)).map_err(err)
}

fn decades(v: impl Iterator<Item = f64>) -> (i32, i32) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for x in v.filter(|x| x.is_finite() && *x > 0.0) {
        lo = lo.min(x.log10());
        hi = hi.max(x.log10());
    }
    if !lo.is_finite() {
        return (0, 1);
    }
    let (lo, hi) = (lo.floor() as i32, hi.ceil() as i32);
    (lo, hi.max(lo + 1))
}

/// The curves in first-seen order.
fn curves(points: &[Point]) -> Vec<String> {
    let mut c: Vec<String> = Vec::new();
    for p in points {
        if !c.contains(&p.curve()) {
            c.push(p.curve());
        }
    }
    c
}

fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    r: &SpeedReport,
    on: bool,
    title: &str,
    error: impl Fn(&Point) -> f64,
) -> Res {
    let errs = r.points.iter().map(|p| error(p).max(ERROR_FLOOR));
    let (elo, ehi) = decades(errs.chain([1e-3, 1e-2]));
    let walls = r.points.iter().map(|p| p.wall_s).chain([r.exact_wall_s]);
    let (tlo, thi) = decades(walls);
    let (x0, x1, y0, y1) = (
        10f64.powi(elo),
        10f64.powi(ehi),
        10f64.powi(tlo),
        10f64.powi(thi),
    );
    let mut chart = ChartBuilder::on(area)
        .margin_left(70)
        .margin_right(20)
        .margin_top(40)
        .margin_bottom(50)
        .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
        .map_err(err)?;
    let grid = BLACK.mix(0.15);
    for d in elo..=ehi {
        let x = 10f64.powi(d);
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(x, y0), (x, y1)],
                grid,
            )))
            .map_err(err)?;
        let (px, py) = chart.backend_coord(&(x, y0));
        text(area, on, &format!("1e{d}"), (px, py + 14), HPos::Center)?;
    }
    for d in tlo..=thi {
        let y = 10f64.powi(d);
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(x0, y), (x1, y)],
                grid,
            )))
            .map_err(err)?;
        let (px, py) = chart.backend_coord(&(x0, y));
        text(area, on, &format!("1e{d} s"), (px - 6, py), HPos::Right)?;
    }
    for (thr, name) in [(1e-2, "1 %"), (1e-3, "0.1 %")] {
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(thr, y0), (thr, y1)],
                RED.mix(0.5).stroke_width(1),
            )))
            .map_err(err)?;
        let (px, py) = chart.backend_coord(&(thr, y1));
        text(area, on, name, (px, py - 10), HPos::Center)?;
    }
    let frame = vec![(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)];
    chart
        .draw_series(std::iter::once(PathElement::new(frame, BLACK)))
        .map_err(err)?;
    // exact: a dashed horizontal line at its wall time
    let y = r.exact_wall_s.max(y0);
    let mut x = x0;
    while x < x1 {
        let x2 = (x * 10f64.powf(0.08)).min(x1);
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(x, y), (x2, y)],
                BLACK.stroke_width(2),
            )))
            .map_err(err)?;
        x = x2 * 10f64.powf(0.08);
    }
    for (k, c) in curves(&r.points).iter().enumerate() {
        let col = COLOURS[k % COLOURS.len()];
        let mut pts: Vec<(f64, f64)> = r
            .points
            .iter()
            .filter(|p| &p.curve() == c)
            .map(|p| (error(p).max(ERROR_FLOOR), p.wall_s.max(y0)))
            .collect();
        pts.sort_by(|a, b| b.0.total_cmp(&a.0));
        chart
            .draw_series(std::iter::once(PathElement::new(
                pts.clone(),
                col.stroke_width(2),
            )))
            .map_err(err)?;
        chart
            .draw_series(pts.iter().map(|p| Circle::new(*p, 4, col.filled())))
            .map_err(err)?;
    }
    let (px, py) = chart.backend_coord(&(10f64.powf((elo + ehi) as f64 / 2.0), y1));
    text(area, on, title, (px, py - 26), HPos::Center)?;
    let (px, py) = chart.backend_coord(&(10f64.powf((elo + ehi) as f64 / 2.0), y0));
    text(area, on, "relative error", (px, py + 34), HPos::Center)?;
    Ok(())
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, r: &SpeedReport, on: bool) -> Res {
    root.fill(&WHITE).map_err(err)?;
    let (plots, legend) = root.split_horizontally(900);
    let (left, right) = plots.split_horizontally(450);
    panel(&left, r, on, "K", |p| p.err_k)?;
    panel(&right, r, on, "mu", |p| p.err_mu)?;
    let mut y = 60;
    text(&legend, on, "wall time (s)", (10, 30), HPos::Left)?;
    for (k, c) in curves(&r.points).iter().enumerate() {
        let col = COLOURS[k % COLOURS.len()];
        legend
            .draw(&Rectangle::new([(10, y - 5), (30, y + 5)], col.filled()))
            .map_err(err)?;
        text(&legend, on, c, (36, y), HPos::Left)?;
        y += 22;
    }
    legend
        .draw(&PathElement::new(
            vec![(10, y), (30, y)],
            BLACK.stroke_width(2),
        ))
        .map_err(err)?;
    text(&legend, on, "crossdem exact (dashed)", (36, y), HPos::Left)?;
    Ok(())
}

fn write_png(path: &Path, buf: &[u8], (w, h): (u32, u32)) -> std::io::Result<()> {
    let file = std::io::BufWriter::new(std::fs::File::create(path)?);
    let mut enc = png::Encoder::new(file, w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut wr = enc.write_header().map_err(std::io::Error::other)?;
    wr.write_image_data(buf).map_err(std::io::Error::other)
}

/// Write `speed_vs_error.png` and `.svg` into `dir`; returns the files and a note on the PNG text.
pub fn write_plot(r: &SpeedReport, dir: &Path) -> std::io::Result<(Vec<PathBuf>, String)> {
    let size = (1200u32, 520u32);
    let on = font_available();
    let mut buf = vec![0u8; (size.0 * size.1 * 3) as usize];
    draw(
        BitMapBackend::with_buffer(&mut buf, size).into_drawing_area(),
        r,
        on,
    )
    .map_err(std::io::Error::other)?;
    let png_path = dir.join("speed_vs_error.png");
    write_png(&png_path, &buf, size)?;
    let mut svg = String::new();
    draw(
        SVGBackend::with_string(&mut svg, size).into_drawing_area(),
        r,
        true,
    )
    .map_err(std::io::Error::other)?;
    let svg_path = dir.join("speed_vs_error.svg");
    std::fs::write(&svg_path, svg)?;
    let note = if on {
        "Plot: speed_vs_error.png and .svg, with labels.".to_string()
    } else {
        "Plot: speed_vs_error.svg has its labels; the PNG is drawn without text (no TTF font found; \
         set CROSSDEM_FONT)."
            .to_string()
    };
    Ok((vec![png_path, svg_path], note))
}
