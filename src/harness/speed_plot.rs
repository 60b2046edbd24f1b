//! `speed_vs_error.{png,svg}`: wall time against the relative error of K (left) and mu (right),
//! log-log, one curve per code, method and time step, the exact solve as a dashed line. Drawn with
//! the shared figure module (`crate::compare::figure`).

use super::speed::{Point, SpeedReport};
use crate::compare::figure::{
    colour, decade_grid, decades, err, four_decades, frame, label, local, path, render, Axis, Draw,
    Res, Ticks,
};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::HPos;
use std::path::{Path, PathBuf};

/// Errors below this are drawn at it (a log axis has no zero).
const ERROR_FLOOR: f64 = 1e-9;

/// Draw `s` at pixel `at`, at the size of every label of this plot.
fn text<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    s: &str,
    at: (i32, i32),
    h: HPos,
) -> Res {
    label(root, s, at, h, 14.0)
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
    title: &str,
    error: impl Fn(&Point) -> f64,
) -> Res {
    let errs = r.points.iter().map(|p| error(p).max(ERROR_FLOOR));
    let (elo, ehi) = four_decades(decades(errs.chain([1e-3, 1e-2])));
    let walls = r.points.iter().map(|p| p.wall_s).chain([r.exact_wall_s]);
    let (tlo, thi) = four_decades(decades(walls));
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
    let ticks = |unit, gap| Ticks {
        unit,
        size: 14.0,
        gap,
    };
    decade_grid(
        area,
        &mut chart,
        Axis::X,
        elo..=ehi,
        (y0, y1),
        ticks("", 14),
    )?;
    decade_grid(
        area,
        &mut chart,
        Axis::Y,
        tlo..=thi,
        (x0, x1),
        ticks(" s", 6),
    )?;
    for (thr, name) in [(1e-2, "1 %"), (1e-3, "0.1 %")] {
        let line = vec![(thr, y0), (thr, y1)];
        path(&mut chart, line, RED.mix(0.5).stroke_width(1))?;
        let (px, py) = local(area, chart.backend_coord(&(thr, y1)));
        text(area, name, (px, py - 10), HPos::Center)?;
    }
    frame(&mut chart, (x0, x1), (y0, y1))?;
    // exact: a dashed horizontal line at its wall time
    let y = r.exact_wall_s.max(y0);
    let mut x = x0;
    while x < x1 {
        let x2 = (x * 10f64.powf(0.08)).min(x1);
        path(&mut chart, vec![(x, y), (x2, y)], BLACK.stroke_width(2))?;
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
        path(&mut chart, pts.clone(), col.stroke_width(2))?;
        chart
            .draw_series(pts.iter().map(|p| Circle::new(*p, 4, col.filled())))
            .map_err(err)?;
    }
    let mid = 10f64.powf((elo + ehi) as f64 / 2.0);
    let (px, py) = local(area, chart.backend_coord(&(mid, y1)));
    text(area, title, (px, py - 26), HPos::Center)?;
    let (px, py) = local(area, chart.backend_coord(&(mid, y0)));
    text(area, "relative error", (px, py + 34), HPos::Center)
}

/// The two panels and the legend.
struct SpeedPlot<'a>(&'a SpeedReport);

impl Draw for SpeedPlot<'_> {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Res {
        let r = self.0;
        root.fill(&WHITE).map_err(err)?;
        let (plots, legend) = root.split_horizontally(900);
        let (left, right) = plots.split_horizontally(450);
        panel(&left, r, "K", |p| p.err_k)?;
        panel(&right, r, "mu", |p| p.err_mu)?;
        let mut y = 60;
        text(&legend, "wall time (s)", (10, 30), HPos::Left)?;
        for (k, c) in curves(&r.points).iter().enumerate() {
            let col = colour(k);
            // the sample as the curve is drawn: a line through a marker
            let line = PathElement::new(vec![(10, y), (30, y)], col.stroke_width(2));
            legend.draw(&line).map_err(err)?;
            legend
                .draw(&Circle::new((20, y), 4, col.filled()))
                .map_err(err)?;
            text(&legend, c, (36, y), HPos::Left)?;
            y += 22;
        }
        for x in [10, 24] {
            let dash = PathElement::new(vec![(x, y), (x + 7, y)], BLACK.stroke_width(2));
            legend.draw(&dash).map_err(err)?;
        }
        text(&legend, "crossdem exact (dashed)", (36, y), HPos::Left)
    }
}

/// Write `speed_vs_error.png` and `.svg` into `dir`; returns the files.
pub fn write_plot(r: &SpeedReport, dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    render(dir, "speed_vs_error", (1200, 520), &SpeedPlot(r))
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
    fn each_panel_has_its_labels_inside_it_in_png_and_svg() {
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
        let dir = tempfile::tempdir().unwrap();
        let files = write_plot(&r, dir.path()).unwrap();
        // the left panel's time labels, left of its plot area (x < 70 px), where only they are
        let ticks = crate::compare::figure::ink(&files[0], 0..66, 45..470).unwrap();
        assert!(ticks > 50, "{ticks} pixels of tick labels");
        let svg = std::fs::read_to_string(&files[1]).unwrap();
        // panels: K on 0-450 px, mu on 450-900 px, the legend beyond
        let (k, mu) = (text_x(&svg, "K"), text_x(&svg, "mu"));
        assert!((70.0..450.0).contains(&k), "K title at {k}");
        assert!((520.0..900.0).contains(&mu), "mu title at {mu}");
        assert!(text_x(&svg, "wall time (s)") > 900.0);
    }
}
