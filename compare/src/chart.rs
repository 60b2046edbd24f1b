//! A publication chart: series of points (markers, with error bars) and curves (solid or dashed)
//! on linear or log axes, sized for one journal column (8.5 cm at 300 dpi, [`WIDTH`] px), with
//! tick labels from [`crate::ticks`] (at least four per axis, units in the axis titles, no
//! exponent notation) and a legend below the plot whose samples are drawn as their series are.

use crate::figure::{err, label, local, render_print, Draw, Res, GREY};
use crate::ticks::{axis, Labelled, Unit};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::HPos;
use std::path::{Path, PathBuf};

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Mark {
    /// A solid line through the points.
    Line,
    /// A dashed line through the points.
    Dashed,
    /// Open circles.
    Open,
    /// Filled circles.
    Filled,
    /// Filled squares (laboratory data).
    Square,
}

/// One series of a chart.
#[derive(Debug, Clone)]
pub struct Series {
    /// Its legend entry.
    pub name: String,
    /// (x, y) points; non-finite ones (and non-positive ones on a log axis) are left out.
    pub points: Vec<(f64, f64)>,
    /// Half-length of each point's error bar in y (empty: none; 0 or NaN: none for that point).
    pub err: Vec<f64>,
    /// How it is drawn.
    pub mark: Mark,
    /// Its colour.
    pub colour: RGBColor,
}

impl Series {
    /// A series without error bars.
    pub fn new(name: &str, points: Vec<(f64, f64)>, mark: Mark, colour: RGBColor) -> Series {
        Series {
            name: name.into(),
            points,
            err: Vec::new(),
            mark,
            colour,
        }
    }

    /// The same series with error bars of half-length `err` (one per point).
    pub fn with_err(mut self, err: Vec<f64>) -> Series {
        self.err = err;
        self
    }

    fn bar(&self, k: usize) -> Option<f64> {
        self.err
            .get(k)
            .copied()
            .filter(|e| e.is_finite() && *e > 0.0)
    }
}

/// An axis: the quantity's name, its unit and whether it is logarithmic.
#[derive(Debug, Clone)]
pub struct AxisSpec {
    /// The quantity (`p`, `K`, `time`).
    pub name: String,
    /// Its unit.
    pub unit: Unit,
    /// Logarithmic.
    pub log: bool,
}

impl AxisSpec {
    /// An axis of `name` in `unit`.
    pub fn new(name: &str, unit: Unit, log: bool) -> AxisSpec {
        AxisSpec {
            name: name.into(),
            unit,
            log,
        }
    }
}

/// One chart.
#[derive(Debug, Clone)]
pub struct Chart {
    /// Drawn above the plot.
    pub title: String,
    /// The horizontal axis.
    pub x: AxisSpec,
    /// The vertical axis.
    pub y: AxisSpec,
    /// The series, drawn in order; the legend lists them in order.
    pub series: Vec<Series>,
}

/// The width of a chart: 8.5 cm at 300 dpi.
pub const WIDTH: u32 = 1004;
const LEFT: i32 = 130;
const RIGHT: i32 = 36;
const TOP: i32 = 110;
const PLOT_H: i32 = 520;
const LEGEND_TOP: i32 = TOP + PLOT_H + 150;
const ROW: i32 = 46;
/// Font sizes (plotters' size; about 0.8 of it in pixels): about 7 pt at 300 dpi.
const TITLE: f64 = 40.0;
const TICK: f64 = 36.0;
const LEGEND: f64 = 34.0;
const MARKER: i32 = 9;

impl Chart {
    /// Columns of the legend: two, or one where a name would not fit half the width.
    fn legend_columns(&self) -> usize {
        let longest = self.series.iter().map(|s| s.name.chars().count()).max();
        // DejaVu Sans averages about 0.56 em per character
        let width = longest.unwrap_or(0) as f64 * 0.56 * 0.8 * LEGEND + 90.0;
        if width < WIDTH as f64 / 2.0 - 20.0 {
            2
        } else {
            1
        }
    }

    /// The chart's size in pixels: [`WIDTH`] wide, as tall as its legend needs.
    pub fn size(&self) -> (u32, u32) {
        let rows = self.series.len().div_ceil(self.legend_columns()) as i32;
        (WIDTH, (LEGEND_TOP + ROW * rows) as u32)
    }

    /// Draw to `dir/name.png` (300 dpi) and `dir/name.svg`; returns the files.
    pub fn write(&self, dir: &Path, name: &str) -> std::io::Result<Vec<PathBuf>> {
        render_print(dir, name, self.size(), self)
    }

    /// The left margin: room for the widest y tick label (DejaVu Sans: about 0.56 em a
    /// character, 0.8 of plotters' size in pixels).
    fn left(&self, ya: &Labelled) -> i32 {
        let chars = ya
            .ticks
            .iter()
            .map(|t| t.1.chars().count())
            .max()
            .unwrap_or(0);
        LEFT.max((chars as f64 * 0.56 * 0.8 * TICK) as i32 + 36)
    }

    /// The axes' ranges: the points (and their error bars) padded.
    fn ranges(&self) -> ((f64, f64), (f64, f64)) {
        let ok = |v: f64, log: bool| v.is_finite() && (!log || v > 0.0);
        let (mut xs, mut ys) = (Vec::new(), Vec::new());
        for s in &self.series {
            for (k, &(x, y)) in s.points.iter().enumerate() {
                if !(ok(x, self.x.log) && ok(y, self.y.log)) {
                    continue;
                }
                xs.push(x);
                ys.push(y);
                if let Some(e) = s.bar(k) {
                    ys.push(y + e);
                    if ok(y - e, self.y.log) {
                        ys.push(y - e);
                    }
                }
            }
        }
        (pad(&xs, self.x.log), pad(&ys, self.y.log))
    }

    /// The two axes, labelled.
    pub fn axes(&self) -> (Labelled, Labelled) {
        let (xr, yr) = self.ranges();
        (
            axis(&self.x.name, self.x.unit, xr, self.x.log),
            axis(&self.y.name, self.y.unit, yr, self.y.log),
        )
    }
}

fn pad(v: &[f64], log: bool) -> (f64, f64) {
    let lo = v.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    if !lo.is_finite() {
        return (1.0, 10.0);
    }
    if log {
        let f = (hi / lo).powf(0.06).max(1.25);
        (lo / f, hi * f)
    } else {
        let p = 0.06 * (hi - lo).max(hi.abs() * 0.05).max(1e-30);
        (lo - p, hi + p)
    }
}

impl Draw for Chart {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Res {
        root.fill(&WHITE).map_err(err)?;
        let (w, h) = root.dim_in_pixel();
        let (xr, yr) = self.ranges();
        let (xa, ya) = self.axes();
        label(&root, &self.title, (w as i32 / 2, 32), HPos::Center, TITLE)?;
        label(&root, &ya.title, (24, 78), HPos::Left, TICK)?;
        let mut b = ChartBuilder::on(&root);
        b.margin_top(TOP)
            .margin_left(self.left(&ya))
            .margin_right(RIGHT)
            .margin_bottom(h as i32 - TOP - PLOT_H);
        let px = match (self.x.log, self.y.log) {
            (true, true) => pixels(
                &root,
                b.build_cartesian_2d((xr.0..xr.1).log_scale(), (yr.0..yr.1).log_scale())
                    .map_err(err)?,
                self,
            ),
            (true, false) => pixels(
                &root,
                b.build_cartesian_2d((xr.0..xr.1).log_scale(), yr.0..yr.1)
                    .map_err(err)?,
                self,
            ),
            (false, true) => pixels(
                &root,
                b.build_cartesian_2d(xr.0..xr.1, (yr.0..yr.1).log_scale())
                    .map_err(err)?,
                self,
            ),
            (false, false) => pixels(
                &root,
                b.build_cartesian_2d(xr.0..xr.1, yr.0..yr.1).map_err(err)?,
                self,
            ),
        };
        draw_axes(&root, &px, &xa, &ya)?;
        for (k, s) in self.series.iter().enumerate() {
            draw_series(&root, s, &px.series[k])?;
        }
        draw_legend(&root, self)
    }
}

/// A chart mapped to pixels: the plot's corners, each tick's pixel and each series' points
/// (pixel, error bar's ends).
struct Pixels {
    x0: i32,
    x1: i32,
    y0: i32,
    y1: i32,
    xt: Vec<i32>,
    yt: Vec<i32>,
    series: Vec<Vec<Mapped>>,
}

/// A point in pixels and its error bar's ends.
type Mapped = ((i32, i32), Option<(i32, i32)>);

fn pixels<DB: DrawingBackend, CT: CoordTranslate<From = (f64, f64)>>(
    root: &DrawingArea<DB, Shift>,
    chart: ChartContext<DB, CT>,
    c: &Chart,
) -> Pixels {
    let (xr, yr) = c.ranges();
    let (xa, ya) = c.axes();
    let at = |x: f64, y: f64| local(root, chart.plotting_area().map_coordinate(&(x, y)));
    let ok = |v: f64, log: bool| v.is_finite() && (!log || v > 0.0);
    let series = c
        .series
        .iter()
        .map(|s| {
            s.points
                .iter()
                .enumerate()
                .filter(|(_, (x, y))| ok(*x, c.x.log) && ok(*y, c.y.log))
                .map(|(k, &(x, y))| {
                    let bar = s.bar(k).map(|e| {
                        let lo = if ok(y - e, c.y.log) { y - e } else { yr.0 };
                        (at(x, lo.max(yr.0)).1, at(x, (y + e).min(yr.1)).1)
                    });
                    (at(x, y), bar)
                })
                .collect()
        })
        .collect();
    let (x0, y0) = at(xr.0, yr.0);
    let (x1, y1) = at(xr.1, yr.1);
    Pixels {
        x0,
        x1,
        y0,
        y1,
        xt: xa.ticks.iter().map(|t| at(t.0, yr.0).0).collect(),
        yt: ya.ticks.iter().map(|t| at(xr.0, t.0).1).collect(),
        series,
    }
}

fn line<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    pts: Vec<(i32, i32)>,
    style: ShapeStyle,
) -> Res {
    root.draw(&PathElement::new(pts, style)).map_err(err)
}

/// Grid lines, inward tick marks, tick labels, the frame and the x axis's title.
fn draw_axes<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    p: &Pixels,
    xa: &Labelled,
    ya: &Labelled,
) -> Res {
    let grid = BLACK.mix(0.12).stroke_width(1);
    let tick = BLACK.stroke_width(2);
    for (x, (_, s)) in p.xt.iter().zip(&xa.ticks) {
        line(root, vec![(*x, p.y0), (*x, p.y1)], grid)?;
        line(root, vec![(*x, p.y0), (*x, p.y0 - 12)], tick)?;
        label(root, s, (*x, p.y0 + 30), HPos::Center, TICK)?;
    }
    for (y, (_, s)) in p.yt.iter().zip(&ya.ticks) {
        line(root, vec![(p.x0, *y), (p.x1, *y)], grid)?;
        line(root, vec![(p.x0, *y), (p.x0 + 12, *y)], tick)?;
        label(root, s, (p.x0 - 12, *y), HPos::Right, TICK)?;
    }
    let frame = vec![
        (p.x0, p.y0),
        (p.x1, p.y0),
        (p.x1, p.y1),
        (p.x0, p.y1),
        (p.x0, p.y0),
    ];
    line(root, frame, tick)?;
    label(
        root,
        &xa.title,
        ((p.x0 + p.x1) / 2, p.y0 + 84),
        HPos::Center,
        TICK,
    )
}

/// A dashed polyline in pixels: 18 px dashes, 10 px gaps, continued across the vertices.
fn dashed<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    pts: &[(i32, i32)],
    style: ShapeStyle,
) -> Res {
    let (dash, gap): (f64, f64) = (18.0, 10.0);
    let mut phase: f64 = 0.0; // distance into the current dash+gap period
    for w in pts.windows(2) {
        let (a, b) = (
            (w[0].0 as f64, w[0].1 as f64),
            (w[1].0 as f64, w[1].1 as f64),
        );
        let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
        let mut t = 0.0;
        while t < len {
            let (on, left) = if phase < dash {
                (true, dash - phase)
            } else {
                (false, dash + gap - phase)
            };
            let step = left.min(len - t);
            if on {
                let p = |s: f64| {
                    let f = s / len;
                    (
                        (a.0 + f * (b.0 - a.0)) as i32,
                        (a.1 + f * (b.1 - a.1)) as i32,
                    )
                };
                line(root, vec![p(t), p(t + step)], style)?;
            }
            t += step;
            phase = (phase + step) % (dash + gap);
        }
    }
    Ok(())
}

/// A marker at pixel `at`.
fn marker<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    mark: Mark,
    at: (i32, i32),
    colour: RGBColor,
) -> Res {
    let r = MARKER;
    match mark {
        Mark::Open => {
            root.draw(&Circle::new(at, r, WHITE.filled()))
                .map_err(err)?;
            root.draw(&Circle::new(at, r, colour.stroke_width(3)))
                .map_err(err)
        }
        Mark::Filled => root.draw(&Circle::new(at, r, colour.filled())).map_err(err),
        Mark::Square => {
            let c = [(at.0 - r, at.1 - r), (at.0 + r, at.1 + r)];
            root.draw(&Rectangle::new(c, colour.filled())).map_err(err)
        }
        Mark::Line | Mark::Dashed => Ok(()),
    }
}

/// An error bar from pixel row `lo` to `hi` at column `x`, with caps.
fn bar<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    x: i32,
    (lo, hi): (i32, i32),
    colour: RGBColor,
) -> Res {
    let s = colour.stroke_width(2);
    line(root, vec![(x, lo), (x, hi)], s)?;
    line(root, vec![(x - 8, lo), (x + 8, lo)], s)?;
    line(root, vec![(x - 8, hi), (x + 8, hi)], s)
}

fn draw_series<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    s: &Series,
    pts: &[Mapped],
) -> Res {
    let xy: Vec<(i32, i32)> = pts.iter().map(|p| p.0).collect();
    match s.mark {
        Mark::Line => line(root, xy, s.colour.stroke_width(3))?,
        Mark::Dashed => dashed(root, &xy, s.colour.stroke_width(3))?,
        _ => {}
    }
    for (at, b) in pts {
        if let Some(b) = b {
            bar(root, at.0, *b, s.colour)?;
        }
        marker(root, s.mark, *at, s.colour)?;
    }
    Ok(())
}

/// The legend below the plot: per series its sample (the line, dashes or marker, with an error
/// bar where the series has them) and its name.
fn draw_legend<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, c: &Chart) -> Res {
    let cols = c.legend_columns();
    let colw = WIDTH as i32 / cols as i32;
    for (k, s) in c.series.iter().enumerate() {
        let (col, row) = ((k % cols) as i32, (k / cols) as i32);
        let (x, y) = (30 + col * colw, LEGEND_TOP + ROW * row);
        let style = s.colour.stroke_width(3);
        match s.mark {
            Mark::Line => line(root, vec![(x, y), (x + 60, y)], style)?,
            Mark::Dashed => dashed(root, &[(x, y), (x + 60, y)], style)?,
            m => {
                if s.err.iter().any(|e| e.is_finite() && *e > 0.0) {
                    bar(root, x + 30, (y + 16, y - 16), s.colour)?;
                }
                marker(root, m, (x + 30, y), s.colour)?;
            }
        }
        label(root, &s.name, (x + 76, y), HPos::Left, LEGEND)?;
    }
    Ok(())
}

/// The grey of theory curves, for callers building charts.
pub const THEORY: RGBColor = GREY;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::figure::svg_texts;
    use crate::ticks::is_exponent_notation;

    /// A log-log chart with error bars, a dashed curve and a line: its SVG has a title, two axis
    /// titles with units, at least four distinct tick labels per axis (none in exponent notation)
    /// and one legend entry per series; the PNG is 300 dpi and the SVG 8.5 cm wide.
    #[test]
    fn a_chart_has_its_ticks_units_and_legend() {
        let p = [1e5, 1e6, 1e7];
        let k: Vec<(f64, f64)> = p.iter().map(|q| (*q, 1e8 * (q / 1e5f64).cbrt())).collect();
        let c = Chart {
            title: "K(p)".into(),
            x: AxisSpec::new("p", Unit::Si("Pa"), true),
            y: AxisSpec::new("K", Unit::Si("Pa"), true),
            series: vec![
                Series::new("relaxed", k.clone(), Mark::Filled, RED).with_err(vec![1e7; 3]),
                Series::new("EMT", k.clone(), Mark::Dashed, THEORY),
                Series::new("fit", k, Mark::Line, BLUE),
            ],
        };
        let dir = std::env::temp_dir().join(format!("crossdem-chart-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let files = c.write(&dir, "k").unwrap();
        let svg = std::fs::read_to_string(&files[1]).unwrap();
        assert!(svg.starts_with("<svg width=\"8.50cm\""), "{}", &svg[..60]);
        let texts = svg_texts(&svg);
        let (xa, ya) = c.axes();
        assert_eq!(xa.title, "p (MPa)");
        for a in [&xa, &ya] {
            assert!(texts.contains(&a.title));
            assert!(a.ticks.len() >= 4, "{a:?}");
            for (_, l) in &a.ticks {
                assert!(texts.contains(l) && !is_exponent_notation(l), "{l}");
            }
        }
        for n in ["K(p)", "relaxed", "EMT", "fit"] {
            assert!(texts.iter().any(|t| t == n), "{n} in {texts:?}");
        }
        // pHYs: 11811 pixels per metre both ways, unit metre
        let png = std::fs::read(&files[0]).unwrap();
        let at = png.windows(4).position(|w| w == b"pHYs").unwrap() + 4;
        assert_eq!(&png[at..at + 9], &[0, 0, 0x2e, 0x23, 0, 0, 0x2e, 0x23, 1]);
        // the error bars: a bar and two caps per point, and the legend's sample
        // (small bars, not to change the axes' ranges and so their grid lines)
        let mut plain = c.clone();
        plain.series[0].err.clear();
        let mut small = c.clone();
        small.series[0].err = vec![1e5; 3];
        let lines = |c: &Chart, name: &str| {
            let files = c.write(&dir, name).unwrap();
            std::fs::read_to_string(&files[1])
                .unwrap()
                .matches("<polyline")
                .count()
        };
        assert_eq!(lines(&small, "small"), lines(&plain, "plain") + 3 * 3 + 3);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
