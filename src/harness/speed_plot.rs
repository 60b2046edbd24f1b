//! `speed_vs_error.{png,svg}`: wall time against the relative error of K (left) and mu (right),
//! log-log, one curve per code, method and time step, the exact solve as a dashed line. Text is
//! drawn as in `crossdem compare`'s plots: always in the SVG, in the PNG only when a TTF font is
//! found (`crate::compare::plot::font_available`).

use super::speed::{Point, SpeedReport};
use crate::compare::plot::{colour, decades, err, font_available, label, render, Res};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::HPos;
use std::path::{Path, PathBuf};

/// Errors below this are drawn at it (a log axis has no zero).
const ERROR_FLOOR: f64 = 1e-9;

/// Draw `s` at pixel `at` when text is on, at the size of every label of this plot.
fn text<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    on: bool,
    s: &str,
    at: (i32, i32),
    h: HPos,
) -> Res {
    label(root, on, s, at, h, 14.0)
}

/// A pixel of the whole image as a pixel of `area` (a chart gives whole-image pixels; an area
/// draws text at its own).
fn local<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, (x, y): (i32, i32)) -> (i32, i32) {
    let (bx, by) = area.get_base_pixel();
    (x - bx, y - by)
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
        let (px, py) = local(area, chart.backend_coord(&(x, y0)));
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
        let (px, py) = local(area, chart.backend_coord(&(x0, y)));
        text(area, on, &format!("1e{d} s"), (px - 6, py), HPos::Right)?;
    }
    for (thr, name) in [(1e-2, "1 %"), (1e-3, "0.1 %")] {
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(thr, y0), (thr, y1)],
                RED.mix(0.5).stroke_width(1),
            )))
            .map_err(err)?;
        let (px, py) = local(area, chart.backend_coord(&(thr, y1)));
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
        let col = colour(k);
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
    let (px, py) = local(
        area,
        chart.backend_coord(&(10f64.powf((elo + ehi) as f64 / 2.0), y1)),
    );
    text(area, on, title, (px, py - 26), HPos::Center)?;
    let (px, py) = local(
        area,
        chart.backend_coord(&(10f64.powf((elo + ehi) as f64 / 2.0), y0)),
    );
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
        let col = colour(k);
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

/// Write `speed_vs_error.png` and `.svg` into `dir`; returns the files and a note on the PNG text.
pub fn write_plot(r: &SpeedReport, dir: &Path) -> std::io::Result<(Vec<PathBuf>, String)> {
    let on = font_available();
    let files = render(
        dir,
        "speed_vs_error",
        (1200, 520),
        |root| draw(root, r, on),
        |root| draw(root, r, true),
    )?;
    let note = if on {
        "Plot: speed_vs_error.png and .svg, with labels.".to_string()
    } else {
        "Plot: speed_vs_error.svg has its labels; the PNG is drawn without text (no TTF font found; \
         set CROSSDEM_FONT)."
            .to_string()
    };
    Ok((files, note))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The x pixel of the SVG text element whose content is `s`.
    fn text_x(svg: &str, s: &str) -> f64 {
        let el = svg
            .split("<text")
            .skip(1)
            .find(|el| {
                let body = &el[el.find('>').unwrap() + 1..el.find("</text>").unwrap()];
                body.trim() == s
            })
            .expect(s);
        let x = el.find(" x=\"").unwrap() + 4;
        el[x..x + el[x..].find('"').unwrap()].parse().unwrap()
    }

    #[test]
    fn each_panel_has_its_labels_inside_it() {
        let point = |method: &str, tol: f64, e: f64| Point {
            code: "crossdem".into(),
            method: method.into(),
            tol,
            dt_factor: 0.5,
            wall_s: 0.1 / tol.log10().abs(),
            k: 1.0,
            mu: 1.0,
            err_k: e,
            err_mu: 3.0 * e,
            converged: true,
        };
        let r = SpeedReport {
            k_exact: 1.0,
            mu_exact: 1.0,
            exact_wall_s: 0.03,
            points: vec![point("fire", 1e-4, 1e-3), point("fire", 1e-6, 1e-5)],
            failed: Vec::new(),
            skipped: Vec::new(),
        };
        let mut svg = String::new();
        draw(
            SVGBackend::with_string(&mut svg, (1200, 520)).into_drawing_area(),
            &r,
            true,
        )
        .unwrap();
        // panels: K on 0-450 px, mu on 450-900 px, the legend beyond
        let (k, mu) = (text_x(&svg, "K"), text_x(&svg, "mu"));
        assert!((70.0..450.0).contains(&k), "K title at {k}");
        assert!((520.0..900.0).contains(&mu), "mu title at {mu}");
        assert!(text_x(&svg, "wall time (s)") > 900.0);
    }
}
