//! The one figure module every plot of crossdem is drawn with (the comparison plots, the paper's
//! figures, speed against error): the font, the PNG and SVG rendering, the colours, and the axes,
//! grid lines, labels and legend entries the plots share.
//!
//! Text is drawn in DejaVu Sans, embedded in the binary (`compare/assets/fonts/`, its licence
//! beside it) and registered with plotters' ab_glyph backend, which knows no other font and never
//! looks for one on the system: PNG and SVG carry the same labels on any machine. Every figure is
//! drawn twice by the same code, once per backend, so the two files show the same picture.

use plotters::coord::Shift;
use plotters::element::{CoordMapper, Drawable, PointCollection};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::{Path, PathBuf};
use std::sync::Once;

/// DejaVu Sans (Bitstream Vera licence, `compare/assets/fonts/LICENSE-DejaVu`).
const FONT: &[u8] = include_bytes!("../assets/fonts/DejaVuSans.ttf");

/// The font family every label is drawn in (the embedded font is registered under it).
pub const FAMILY: &str = "sans-serif";

/// Register the embedded font with plotters, once per process.
fn register_font() {
    static DONE: Once = Once::new();
    DONE.call_once(|| {
        if plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_err() {
            panic!("the embedded font compare/assets/fonts/DejaVuSans.ttf does not parse");
        }
    });
}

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

/// The colour of run (or series) `k`.
pub const fn colour(k: usize) -> RGBColor {
    COLOURS[k % COLOURS.len()]
}

/// The grey of reference lines (theory curves).
pub const GREY: RGBColor = RGBColor(90, 90, 90);

/// The colour of grid lines.
pub fn grid_colour() -> RGBAColor {
    BLACK.mix(0.15)
}

/// What a drawing returns: an error as text.
pub type Res = Result<(), String>;

/// A drawing error as text.
pub fn err<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// A figure that can be drawn on any backend; [`render`] draws it once as PNG and once as SVG.
pub trait Draw {
    /// Draw the whole figure on `root`.
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Res;
}

/// Draw `s` at pixel `at` of `area`, anchored horizontally by `h` and centred vertically.
pub fn label<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    s: &str,
    at: (i32, i32),
    h: HPos,
    size: f64,
) -> Res {
    let style = (FAMILY, size)
        .into_font()
        .color(&BLACK)
        .pos(Pos::new(h, VPos::Center));
    area.draw(&Text::new(s.to_string(), at, style)).map_err(err)
}

/// A legend entry: a dot of `radius` in `style` at pixel `at` of `area` and `s` beside it, `gap`
/// pixels to the right.
pub fn legend_dot<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    at: (i32, i32),
    radius: i32,
    style: ShapeStyle,
    s: &str,
    (gap, size): (i32, f64),
) -> Res {
    area.draw(&Circle::new(at, radius, style)).map_err(err)?;
    label(area, s, (at.0 + gap, at.1), HPos::Left, size)
}

/// A pixel of the whole image as a pixel of `area` (a chart gives whole-image pixels; an area
/// draws at its own).
pub fn local<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, (x, y): (i32, i32)) -> (i32, i32) {
    let (bx, by) = area.get_base_pixel();
    (x - bx, y - by)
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

/// The decades lo..hi widened to span at least three (four labelled decade ticks), the extra
/// decades split between the ends (the upper end first).
pub fn four_decades((lo, hi): (i32, i32)) -> (i32, i32) {
    let missing = (3 - (hi - lo)).max(0);
    (lo - missing / 2, hi + missing - missing / 2)
}

/// One element (a marker, a path) in chart coordinates.
pub fn one<DB, CT, B, E>(chart: &mut ChartContext<DB, CT>, e: E) -> Res
where
    DB: DrawingBackend,
    CT: CoordTranslate,
    B: CoordMapper,
    for<'b> &'b E: PointCollection<'b, CT::From, B>,
    E: Drawable<DB, B>,
{
    chart
        .draw_series(std::iter::once(e))
        .map(|_| ())
        .map_err(err)
}

/// A polyline through `points` (chart coordinates).
pub fn path<DB: DrawingBackend, CT: CoordTranslate<From = (f64, f64)>>(
    chart: &mut ChartContext<DB, CT>,
    points: Vec<(f64, f64)>,
    style: impl Into<ShapeStyle>,
) -> Res {
    one(chart, PathElement::new(points, style))
}

/// The black frame of the plot area x0..x1, y0..y1.
pub fn frame<DB: DrawingBackend, CT: CoordTranslate<From = (f64, f64)>>(
    chart: &mut ChartContext<DB, CT>,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> Res {
    let corners = vec![(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)];
    path(chart, corners, BLACK)
}

/// Which axis a set of decade grid lines marks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Axis {
    /// Vertical lines at x = 10^d, labelled below the plot.
    X,
    /// Horizontal lines at y = 10^d, labelled left of the plot.
    Y,
}

/// How decade ticks are labelled: 10 with the decade in superscript (10⁻³) and `unit`, in `size`
/// px, `gap` px from the axis.
#[derive(Debug, Clone, Copy)]
pub struct Ticks<'a> {
    /// Appended to each label (e.g. `" s"`).
    pub unit: &'a str,
    /// Font size (px).
    pub size: f64,
    /// Distance of the label from the axis (px).
    pub gap: i32,
}

/// Grid lines at the decades `ds` along `axis`, across `span` of the other axis (its lower end is
/// where the labels go), each followed by its label on `area`.
pub fn decade_grid<DB: DrawingBackend, CT: CoordTranslate<From = (f64, f64)>>(
    area: &DrawingArea<DB, Shift>,
    chart: &mut ChartContext<DB, CT>,
    axis: Axis,
    ds: impl Iterator<Item = i32>,
    span: (f64, f64),
    t: Ticks,
) -> Res {
    for d in ds {
        let v = 10f64.powi(d);
        let (a, b, at) = match axis {
            Axis::X => ((v, span.0), (v, span.1), (0, t.gap)),
            Axis::Y => ((span.0, v), (span.1, v), (-t.gap, 0)),
        };
        path(chart, vec![a, b], grid_colour())?;
        let (px, py) = local(area, chart.plotting_area().map_coordinate(&a));
        let h = if axis == Axis::X {
            HPos::Center
        } else {
            HPos::Right
        };
        label(
            area,
            &format!("{}{}", crate::ticks::decade(d), t.unit),
            (px + at.0, py + at.1),
            h,
            t.size,
        )?;
    }
    Ok(())
}

/// Encode an RGB buffer as PNG, with its resolution in dots per inch where `dpi` is given.
fn write_png(path: &Path, buf: &[u8], (w, h): (u32, u32), dpi: Option<f64>) -> std::io::Result<()> {
    let file = std::io::BufWriter::new(std::fs::File::create(path)?);
    let mut enc = png::Encoder::new(file, w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    if let Some(dpi) = dpi {
        let ppm = (dpi / 0.0254).round() as u32;
        enc.set_pixel_dims(Some(png::PixelDimensions {
            xppu: ppm,
            yppu: ppm,
            unit: png::Unit::Meter,
        }));
    }
    let mut w = enc.write_header().map_err(std::io::Error::other)?;
    w.write_image_data(buf).map_err(std::io::Error::other)
}

/// Draw `fig` to `dir/name.png` and `dir/name.svg` at `size` pixels; returns the two files.
pub fn render(
    dir: &Path,
    name: &str,
    size: (u32, u32),
    fig: &impl Draw,
) -> std::io::Result<Vec<PathBuf>> {
    render_at(dir, name, size, fig, None)
}

/// The print resolution of [`render_print`]: 300 dots per inch.
pub const PRINT_DPI: f64 = 300.0;

/// As [`render`], for print: the PNG says it is [`PRINT_DPI`] and the SVG's width and height are
/// in centimetres at that resolution (its drawing units stay pixels, through its viewBox), so a
/// figure `size.0` = 1004 px wide is a single journal column, 8.5 cm, in both.
pub fn render_print(
    dir: &Path,
    name: &str,
    size: (u32, u32),
    fig: &impl Draw,
) -> std::io::Result<Vec<PathBuf>> {
    render_at(dir, name, size, fig, Some(PRINT_DPI))
}

fn render_at(
    dir: &Path,
    name: &str,
    size: (u32, u32),
    fig: &impl Draw,
    dpi: Option<f64>,
) -> std::io::Result<Vec<PathBuf>> {
    register_font();
    let mut buf = vec![0u8; (size.0 * size.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
        fig.draw(root).map_err(std::io::Error::other)?;
    }
    let png_path = dir.join(format!("{name}.png"));
    write_png(&png_path, &buf, size, dpi)?;
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, size).into_drawing_area();
        fig.draw(root).map_err(std::io::Error::other)?;
    }
    if let Some(dpi) = dpi {
        let cm = |px: u32| format!("{:.2}cm", px as f64 / dpi * 2.54);
        let old = format!("<svg width=\"{}\" height=\"{}\"", size.0, size.1);
        let new = format!("<svg width=\"{}\" height=\"{}\"", cm(size.0), cm(size.1));
        text = text.replacen(&old, &new, 1);
    }
    let svg_path = dir.join(format!("{name}.svg"));
    std::fs::write(&svg_path, text)?;
    Ok(vec![png_path, svg_path])
}

/// The number of pixels that are not white in the rectangle `xs` x `ys` of the PNG at `path` (a
/// PNG written by [`render`]); the tests use it to see that text was drawn.
pub fn ink(
    path: &Path,
    xs: std::ops::Range<u32>,
    ys: std::ops::Range<u32>,
) -> std::io::Result<usize> {
    let file = std::io::BufReader::new(std::fs::File::open(path)?);
    let mut reader = png::Decoder::new(file)
        .read_info()
        .map_err(std::io::Error::other)?;
    let mut buf = vec![0u8; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).map_err(std::io::Error::other)?;
    let (w, h) = (info.width, info.height);
    let n = (xs.start..xs.end.min(w))
        .flat_map(|x| (ys.start..ys.end.min(h)).map(move |y| (x, y)))
        .filter(|&(x, y)| {
            let i = 3 * (y * w + x) as usize;
            buf[i..i + 3] != [255, 255, 255]
        })
        .count();
    Ok(n)
}

/// The contents of the text elements of an SVG written by [`render`], in order; the tests use it
/// to see that the labels are there.
pub fn svg_texts(svg: &str) -> Vec<String> {
    svg.split("<text")
        .skip(1)
        .filter_map(|el| {
            let body = &el[el.find('>')? + 1..el.find("</text>")?];
            Some(body.trim().to_string())
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A title and a labelled decade grid, nothing else.
    struct Sample;

    impl Draw for Sample {
        fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Res {
            root.fill(&WHITE).map_err(err)?;
            label(&root, "Title Kp", (150, 20), HPos::Center, 18.0)?;
            let mut chart = ChartBuilder::on(&root)
                .margin_left(80)
                .margin_top(50)
                .margin_bottom(20)
                .margin_right(20)
                .build_cartesian_2d(0f64..1f64, (1f64..100f64).log_scale())
                .map_err(err)?;
            let ticks = Ticks {
                unit: " Pa",
                size: 14.0,
                gap: 8,
            };
            decade_grid(&root, &mut chart, Axis::Y, 0..=2, (0.0, 1.0), ticks)?;
            frame(&mut chart, (0.0, 1.0), (1.0, 100.0))
        }
    }

    /// The font is the embedded one: no system font is looked for (plotters' ab_glyph backend
    /// knows only registered fonts), so this draws text on a machine without any font.
    #[test]
    fn png_and_svg_have_their_text_from_the_embedded_font() {
        let dir = std::env::temp_dir().join(format!("crossdem-figure-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let files = render(&dir, "sample", (300, 200), &Sample).unwrap();
        assert_eq!(files.len(), 2);
        // The y tick labels lie left of the plot area (x < 80), the title above it (y < 35):
        // only text is drawn there.
        let ticks = ink(&files[0], 0..75, 40..200).unwrap();
        let title = ink(&files[0], 0..300, 0..35).unwrap();
        assert!(ticks > 100, "{ticks} pixels of tick labels");
        assert!(title > 100, "{title} pixels of title");
        // The frame is drawn, but nothing else right of the labels' column and below the title.
        assert_eq!(ink(&files[0], 0..300, 36..41).unwrap(), 0);
        let svg = std::fs::read_to_string(&files[1]).unwrap();
        assert_eq!(svg_texts(&svg), ["Title Kp", "10⁰ Pa", "10¹ Pa", "10² Pa"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// The test above again, in a child process whose home, XDG and fontconfig directories are an
    /// empty directory: the text does not come from any font of the machine.
    #[test]
    fn text_is_drawn_with_no_system_font_visible() {
        let empty = std::env::temp_dir().join(format!("crossdem-no-fonts-{}", std::process::id()));
        std::fs::create_dir_all(&empty).unwrap();
        let name = "figure::tests::png_and_svg_have_their_text_from_the_embedded_font";
        let mut child = std::process::Command::new(std::env::current_exe().unwrap());
        child
            .args([name, "--exact", "--test-threads=1"])
            .env_clear();
        for var in ["HOME", "XDG_DATA_HOME", "XDG_DATA_DIRS", "XDG_CONFIG_HOME"] {
            child.env(var, &empty);
        }
        child.env("FONTCONFIG_PATH", &empty);
        child.env("FONTCONFIG_FILE", empty.join("fonts.conf"));
        let out = child.output().unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(out.status.success(), "{stdout}");
        assert!(stdout.contains("1 passed"), "{stdout}");
        std::fs::remove_dir_all(&empty).unwrap();
    }

    #[test]
    fn decades_bracket_the_values() {
        assert_eq!(decades([2e5, 3e8].into_iter()), (5, 9));
        assert_eq!(decades([1e3].into_iter()), (3, 4));
        assert_eq!(decades([0.0, -1.0].into_iter()), (0, 1));
        assert_eq!(four_decades((3, 4)), (2, 5));
        assert_eq!(four_decades((5, 9)), (5, 9));
    }

    #[test]
    fn colours_cycle() {
        assert_eq!(colour(0), colour(8));
        assert_ne!(colour(0), colour(1));
    }
}
