//! The study's figures (PNG and SVG, drawn with the shared figure module
//! `crate::compare::figure`) and its report, which sets each headline number beside the paper's.

use crate::compare::figure::{colour, label, legend_dot, render, Draw, Res, GREY};
use crate::harness::paper::{moduli_of, mu_iso, PaperResult};
use crate::harness::scene::Scene;
use crate::material::Material;
use crate::protocol::emt::{emt, emt_paper, fit_z, z_eq2, PowerFit};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::HPos;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Mark {
    Line,
    Dashed,
    Open,
    Filled,
}

/// One series of a figure.
struct Series {
    name: String,
    points: Vec<(f64, f64)>,
    mark: Mark,
    colour: RGBColor,
}

/// One figure: axes, series and whether each axis is logarithmic.
struct Figure {
    title: String,
    x: String,
    y: String,
    log_x: bool,
    log_y: bool,
    series: Vec<Series>,
}

const BLUE_: RGBColor = colour(0);
const ORANGE: RGBColor = colour(1);
const GREEN_: RGBColor = colour(2);

fn range(v: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for x in v.filter(|x| x.is_finite() && (!log || *x > 0.0)) {
        lo = lo.min(x);
        hi = hi.max(x);
    }
    if !lo.is_finite() {
        return (1.0, 10.0);
    }
    if log {
        (lo / 1.5, hi * 1.5)
    } else {
        let pad = 0.08 * (hi - lo).max(hi.abs() * 0.05).max(1e-30);
        (lo - pad, hi + pad)
    }
}

impl Draw for Figure {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Res {
        draw(root, self)
    }
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, f: &Figure) -> Res {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    root.fill(&WHITE).map_err(e)?;
    let xs = f.series.iter().flat_map(|s| s.points.iter().map(|p| p.0));
    let ys = f.series.iter().flat_map(|s| s.points.iter().map(|p| p.1));
    let (x0, x1) = range(xs, f.log_x);
    let (y0, y1) = range(ys, f.log_y);
    let (w, h) = root.dim_in_pixel();
    label(&root, &f.title, (w as i32 / 2, 18), HPos::Center, 18.0)?;
    let at = (w as i32 / 2, h as i32 - 12);
    label(&root, &f.x, at, HPos::Center, 15.0)?;
    label(&root, &f.y, (8, 40), HPos::Left, 15.0)?;
    let mut b = ChartBuilder::on(&root);
    b.margin_top(50)
        .margin_right(200)
        .margin_left(20)
        .margin_bottom(30)
        .x_label_area_size(30)
        .y_label_area_size(70);
    macro_rules! body {
        ($chart:expr) => {{
            let mut chart = $chart;
            let mut mesh = chart.configure_mesh();
            mesh.light_line_style(BLACK.mix(0.05))
                .x_label_formatter(&|v| format!("{v:.3}"))
                .y_label_formatter(&|v| format!("{v:.3e}"))
                .draw()
                .map_err(e)?;
            for s in &f.series {
                let pts = s.points.iter().copied().filter(|(x, y)| {
                    x.is_finite()
                        && y.is_finite()
                        && (!f.log_x || *x > 0.0)
                        && (!f.log_y || *y > 0.0)
                });
                match s.mark {
                    Mark::Line => {
                        chart
                            .draw_series(LineSeries::new(pts, s.colour.stroke_width(2)))
                            .map_err(e)?;
                    }
                    Mark::Dashed => {
                        chart
                            .draw_series(DashedLineSeries::new(pts, 8, 6, s.colour.stroke_width(2)))
                            .map_err(e)?;
                    }
                    Mark::Open => {
                        chart
                            .draw_series(pts.map(|p| Circle::new(p, 6, s.colour.stroke_width(2))))
                            .map_err(e)?;
                    }
                    Mark::Filled => {
                        chart
                            .draw_series(pts.map(|p| Circle::new(p, 6, s.colour.filled())))
                            .map_err(e)?;
                    }
                }
            }
        }};
    }
    match (f.log_x, f.log_y) {
        (true, true) => body!(b
            .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
            .map_err(e)?),
        (true, false) => body!(b
            .build_cartesian_2d((x0..x1).log_scale(), y0..y1)
            .map_err(e)?),
        (false, true) => body!(b
            .build_cartesian_2d(x0..x1, (y0..y1).log_scale())
            .map_err(e)?),
        (false, false) => body!(b.build_cartesian_2d(x0..x1, y0..y1).map_err(e)?),
    }
    for (k, s) in f.series.iter().enumerate() {
        let (x, y) = (w as i32 - 190, 60 + 22 * k as i32);
        let style = if s.mark == Mark::Open {
            s.colour.stroke_width(2)
        } else {
            s.colour.filled()
        };
        legend_dot(&root, (x, y), 5, style, &s.name, (12, 13.0))?;
    }
    Ok(())
}

fn series(name: &str, points: Vec<(f64, f64)>, mark: Mark, colour: RGBColor) -> Series {
    Series {
        name: name.into(),
        points,
        mark,
        colour,
    }
}

/// Write fig1 to fig4b as PNG and SVG into `out`; returns the files.
pub fn write_figures(scene: &Scene, r: &PaperResult, out: &Path) -> anyhow::Result<Vec<PathBuf>> {
    let mut figs = pressure_figures(scene, r);
    figs.extend(alpha_figures(scene, r, out)?);
    let mut files = Vec::new();
    for (name, f) in &figs {
        files.extend(render(out, name, (900, 600), f)?);
    }
    Ok(files)
}

/// Figures 1a, 1b, 2 and 3: moduli and coordination against pressure, with EMT.
fn pressure_figures(scene: &Scene, r: &PaperResult) -> Vec<(&'static str, Figure)> {
    let m = &scene.material;
    let rows = &r.pressures;
    let p: Vec<f64> = rows.iter().map(|x| x.moduli.pressure).collect();
    let ms: Vec<[[f64; 3]; 2]> = rows.iter().map(|x| moduli_of(&x.moduli)).collect();
    let mu = |k: usize, s: usize| mu_iso(ms[k][s][1], ms[k][s][2]);
    let pmin = p.iter().cloned().fold(f64::INFINITY, f64::min);
    let pmax = p.iter().cloned().fold(0.0, f64::max);
    let grid: Vec<f64> = (0..=40)
        .map(|i| pmin * (pmax / pmin).powf(i as f64 / 40.0))
        .collect();
    let emt_line = |which: usize| -> Vec<(f64, f64)> {
        grid.iter()
            .map(|&q| {
                let (k, u) = emt_paper(m, 1.0, q);
                (q, if which == 0 { k } else { u })
            })
            .collect()
    };
    let pts = |f: &dyn Fn(usize) -> f64| -> Vec<(f64, f64)> {
        (0..rows.len()).map(|k| (p[k], f(k))).collect()
    };
    let mut figs: Vec<(&'static str, Figure)> = Vec::new();
    for (name, which, title) in [
        ("fig1a", 0usize, "Fig. 1a: bulk modulus K(p)"),
        ("fig1b", 1, "Fig. 1b: shear modulus mu(p)"),
    ] {
        let get = |k: usize, s: usize| if which == 0 { ms[k][s][0] } else { mu(k, s) };
        figs.push((
            name,
            Figure {
                title: title.into(),
                x: "p (Pa)".into(),
                y: if which == 0 { "K (Pa)" } else { "mu (Pa)" }.into(),
                log_x: true,
                log_y: true,
                series: vec![
                    series("relaxed", pts(&|k| get(k, 1)), Mark::Filled, BLUE_),
                    series("affine", pts(&|k| get(k, 0)), Mark::Open, ORANGE),
                    series("EMT (Z=6, phi=0.64)", emt_line(which), Mark::Dashed, GREY),
                ],
            },
        ));
    }
    figs.push(("fig2", z_figure(r, &grid)));
    let memt: Vec<(f64, f64)> = (0..rows.len())
        .map(|k| {
            let mm = &rows[k].moduli;
            (p[k], emt(m, 1.0, mm.phi, mm.z, mm.pressure).1 / p[k].cbrt())
        })
        .collect();
    figs.push((
        "fig3",
        Figure {
            title: "Fig. 3: mu / p^(1/3)".into(),
            x: "p (Pa)".into(),
            y: "mu / p^(1/3) (Pa^(2/3))".into(),
            log_x: true,
            log_y: false,
            series: vec![
                series(
                    "relaxed",
                    pts(&|k| mu(k, 1) / p[k].cbrt()),
                    Mark::Filled,
                    BLUE_,
                ),
                series(
                    "affine",
                    pts(&|k| mu(k, 0) / p[k].cbrt()),
                    Mark::Open,
                    ORANGE,
                ),
                series(
                    "EMT",
                    emt_line(1)
                        .iter()
                        .map(|(q, v)| (*q, v / q.cbrt()))
                        .collect(),
                    Mark::Dashed,
                    GREY,
                ),
                series("modified EMT (Z(p), phi(p))", memt, Mark::Line, GREEN_),
            ],
        },
    ));
    figs
}

/// Figure 2: Z(p) with and without rattlers, the paper's Eq. 2 and the fit.
fn z_figure(r: &PaperResult, grid: &[f64]) -> Figure {
    let rows = &r.pressures;
    let p: Vec<f64> = rows.iter().map(|x| x.moduli.pressure).collect();
    let pts = |f: &dyn Fn(usize) -> f64| -> Vec<(f64, f64)> {
        (0..rows.len()).map(|k| (p[k], f(k))).collect()
    };
    let z: Vec<f64> = rows.iter().map(|x| x.moduli.z).collect();
    let mut zs = vec![
        series("Z", pts(&|k| z[k]), Mark::Filled, BLUE_),
        series(
            "Z no rattlers",
            pts(&|k| rows[k].moduli.z_no_rattlers),
            Mark::Open,
            GREEN_,
        ),
        series(
            "Eq. 2 as printed",
            grid.iter().map(|&q| (q, z_eq2(q))).collect(),
            Mark::Dashed,
            GREY,
        ),
    ];
    if let Some(fit) = fit_z(&p, &z) {
        zs.push(series(
            "fit Z0 + (p/p0)^beta",
            grid.iter().map(|&q| (q, fit.z(q))).collect(),
            Mark::Line,
            ORANGE,
        ));
    }
    Figure {
        title: "Fig. 2: coordination number Z(p)".into(),
        x: "p (Pa)".into(),
        y: "Z".into(),
        log_x: true,
        log_y: false,
        series: zs,
    }
}

/// Figures 4a and 4b: the alpha scan and the shear stress's relaxation.
fn alpha_figures(
    scene: &Scene,
    r: &PaperResult,
    out: &Path,
) -> anyhow::Result<Vec<(&'static str, Figure)>> {
    let m = &scene.material;
    let mut figs: Vec<(&'static str, Figure)> = Vec::new();
    let al = &r.alpha;
    let apts = |f: &dyn Fn(&[[f64; 3]; 2], f64) -> f64| -> Vec<(f64, f64)> {
        al.iter()
            .map(|a| (a.alpha, f(&moduli_of(&a.moduli), a.alpha)))
            .collect()
    };
    let ap = scene.study.alpha_pressure;
    let agrid: Vec<f64> = (0..=20).map(|i| i as f64 / 20.0).collect();
    figs.push((
        "fig4a",
        Figure {
            title: format!("Fig. 4a: K and mu (biaxial) against alpha at {ap:e} Pa"),
            x: "alpha".into(),
            y: "modulus (Pa)".into(),
            log_x: false,
            log_y: false,
            series: vec![
                series("K affine", apts(&|v, _| v[0][0]), Mark::Open, BLUE_),
                series("K relaxed", apts(&|v, _| v[1][0]), Mark::Filled, BLUE_),
                series("mu affine", apts(&|v, _| v[0][2]), Mark::Open, ORANGE),
                series("mu relaxed", apts(&|v, _| v[1][2]), Mark::Filled, ORANGE),
                series(
                    "EMT K",
                    agrid.iter().map(|&a| (a, emt_paper(m, a, ap).0)).collect(),
                    Mark::Dashed,
                    BLUE_,
                ),
                series(
                    "EMT mu",
                    agrid.iter().map(|&a| (a, emt_paper(m, a, ap).1)).collect(),
                    Mark::Dashed,
                    ORANGE,
                ),
            ],
        },
    ));
    let series_path = out.join(format!(
        "relaxation_p{}.csv",
        crate::harness::paper::label(ap)
    ));
    let relax = read_series(&series_path)?;
    figs.push((
        "fig4b",
        Figure {
            title: format!("Fig. 4b: shear stress after the affine pure-shear step, {ap:e} Pa"),
            x: "time (s, steps x base step)".into(),
            y: "sigma_xy (Pa)".into(),
            log_x: false,
            log_y: false,
            series: vec![series("sigma_xy", relax, Mark::Line, BLUE_)],
        },
    ));
    Ok(figs)
}

fn read_series(path: &Path) -> anyhow::Result<Vec<(f64, f64)>> {
    let text =
        std::fs::read_to_string(path).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    let mut v = Vec::new();
    for line in text.lines().skip(1) {
        let c: Vec<&str> = line.split(',').collect();
        if c.len() == 8 {
            v.push((c[1].parse()?, c[5].parse()?));
        }
    }
    Ok(v)
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len().max(1) as f64;
    let m = v.iter().sum::<f64>() / n;
    let sd = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n).sqrt();
    (m, sd)
}

fn fit_line(name: &str, f: Option<PowerFit>) -> String {
    match f {
        Some(f) => format!(
            "- {name}: Z0 = {:.3}, p0 = {:.4e} Pa, beta = {:.3} (rms residual {:.3e})\n",
            f.z0, f.p0, f.beta, f.rms
        ),
        None => format!("- {name}: fewer than three pressures, no fit\n"),
    }
}

/// Write `report.md`.
pub fn write_report(
    scene: &Scene,
    r: &PaperResult,
    figures: &[PathBuf],
    path: &Path,
) -> anyhow::Result<()> {
    let m = &scene.material;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# crossdem paper: Makse, Gland, Johnson & Schwartz, PRL 83, 5070 (1999)\n\n\
         N = {}, radii {:?} m, G = {:e} Pa, nu = {}, preparation `{}`, seed {}, friction {} in \
         the moduli tests, strain 1e-3 x mean overlap ratio, relaxation by local damping (alpha > 0) or FIRE (alpha = 0) to imbalance {:e}. \
         Wall time of this run: {:.1} s (work reused from an earlier run is not counted).\n\n\
         Units: Pa; compression positive. mu is the five-mode isotropic average \
         (3 mu_pure_shear + 2 mu_biaxial)/5; both tests are listed in `results.csv`.\n",
        scene.grains.n,
        scene.grains.radii,
        m.shear_modulus,
        m.poisson,
        scene.study.method.name(),
        scene.study.seed,
        scene.moduli.friction,
        scene.moduli.tol,
        r.wall_s
    );
    let _ = writeln!(
        s,
        "## Per pressure\n\n| target p | p | phi | Z | Z no rattlers | K aff | K rel | mu aff | mu rel | K/mu aff | K/mu rel | EMT K | EMT mu | mEMT K | mEMT mu | wall s |\n|{}",
        "---|".repeat(16)
    );
    let (mut kr_aff, mut kr_rel) = (Vec::new(), Vec::new());
    for row in &r.pressures {
        let mm = &row.moduli;
        let [a, l] = moduli_of(mm);
        let (mua, mur) = (mu_iso(a[1], a[2]), mu_iso(l[1], l[2]));
        let (ek, eu) = emt_paper(m, 1.0, mm.pressure);
        let (mk, mu_) = emt(m, 1.0, mm.phi, mm.z, mm.pressure);
        kr_aff.push(a[0] / mua);
        kr_rel.push(l[0] / mur);
        let _ = writeln!(
            s,
            "| {:.1e} | {:.4e} | {:.4} | {:.3} | {:.3} | {:.4e} | {:.4e} | {:.4e} | {:.4e} | {:.3} | {:.3} | {:.4e} | {:.4e} | {:.4e} | {:.4e} | {:.1} |",
            row.target, mm.pressure, mm.phi, mm.z, mm.z_no_rattlers, a[0], l[0], mua, mur,
            a[0] / mua, l[0] / mur, ek, eu, mk, mu_, row.wall_s
        );
    }
    let emt_ratio = 5.0 / 3.0 * (2.0 - m.poisson) / (5.0 - 4.0 * m.poisson);
    let (ma, sa) = mean_sd(&kr_aff);
    let (mr, sr) = mean_sd(&kr_rel);
    let in_paper = kr_rel.iter().all(|v| (v - 1.05).abs() <= 0.1);
    let _ = writeln!(
        s,
        "\n## Headline numbers against the paper\n\n\
         **K/mu relaxed**: {} (mean {mr:.3} +- {sr:.3}); paper 1.05 +- 0.1. {}\n\n\
         **K/mu affine**: {} (mean {ma:.3} +- {sa:.3}); EMT {emt_ratio:.3}; largest deviation {:.3}.\n",
        list(&kr_rel),
        if in_paper {
            "Every pressure lies inside the paper's band."
        } else {
            "Not every pressure lies inside the paper's band 0.95-1.15 (see the list)."
        },
        list(&kr_aff),
        kr_aff
            .iter()
            .map(|v| (v - emt_ratio).abs())
            .fold(0.0, f64::max)
    );
    let p: Vec<f64> = r.pressures.iter().map(|x| x.moduli.pressure).collect();
    let z: Vec<f64> = r.pressures.iter().map(|x| x.moduli.z).collect();
    let znr: Vec<f64> = r.pressures.iter().map(|x| x.moduli.z_no_rattlers).collect();
    let eq2: Vec<f64> = p.iter().map(|q| z_eq2(*q)).collect();
    let miss: Vec<f64> = eq2.iter().zip(&z).map(|(a, b)| a - b).collect();
    let rms = (miss.iter().map(|x| x * x).sum::<f64>() / miss.len().max(1) as f64).sqrt();
    let _ = write!(
        s,
        "**Z(p)**, fitted as Z - Z0 = (p/p0)^beta:\n\n{}{}",
        fit_line("Z (all grains)", fit_z(&p, &z)),
        fit_line("Z without rattlers", fit_z(&p, &znr))
    );
    let _ = writeln!(
        s,
        "\nThe paper's Eq. 2 as printed, Z = 6 + (p / 0.06 MPa)^(1/3), gives {} at these pressures \
         against the measured {}: it misses by {} (rms {rms:.2}). {}\n",
        list(&eq2),
        list(&z),
        list(&miss),
        if rms < 0.3 {
            "Eq. 2 as printed fits within 0.3."
        } else {
            "Eq. 2 as printed does not fit: with p0 = 0.06 MPa the term (p/p0)^(1/3) is already \
             1.2 at 0.1 MPa and 5.5 at 10 MPa, far above the measured rise of Z."
        }
    );
    s += &alpha_section(scene, r);
    s += &emt_and_preparation_sections(m, r);
    let _ = writeln!(s, "\n## Files\n\n`results.csv`, `alpha.csv`, `relaxation_*.csv`, `moduli/*.json` (crossdem.moduli.v1), `packings/p*/` (packing.csv/.json, stages/, grains.dump, contacts.dump), figures:");
    for f in figures {
        if let Some(n) = f.file_name() {
            let _ = writeln!(s, "- {}", n.to_string_lossy());
        }
    }
    crate::io::write_atomic(path, s.as_bytes())?;
    Ok(())
}

/// The report's alpha scan: mu and K at small alpha against alpha = 1, and the scan's table.
fn alpha_section(scene: &Scene, r: &PaperResult) -> String {
    let m = &scene.material;
    let mut s = String::new();
    let a0 = r.alpha.iter().find(|a| a.alpha == 0.0);
    let amin = r.alpha.iter().min_by(|x, y| x.alpha.total_cmp(&y.alpha));
    let a1 = r.alpha.iter().find(|a| a.alpha == 1.0);
    if let (Some(lo), Some(one)) = (amin, a1) {
        let [_, l0] = moduli_of(&lo.moduli);
        let [_, l1] = moduli_of(&one.moduli);
        let mu0 = mu_iso(l0[1], l0[2]);
        let mu1 = mu_iso(l1[1], l1[2]);
        let _ = writeln!(
            s,
            "**alpha scan** at {:e} Pa (relaxed): mu(alpha = {}) / mu(alpha = 1) = {:.4} \
             (pure shear {:.4}, biaxial {:.4}); the paper: mu becomes negligibly small as alpha -> 0.",
            scene.study.alpha_pressure,
            lo.alpha,
            mu0 / mu1,
            l0[1] / l1[1],
            l0[2] / l1[2]
        );
        if let Some(z0) = a0 {
            let [_, k0] = moduli_of(&z0.moduli);
            let _ = writeln!(
                s,
                "K(alpha = 0) / K(alpha = 1) = {:.4}; the paper: K independent of alpha.",
                k0[0] / l1[0]
            );
        }
        let _ = writeln!(s, "\n| alpha | K aff | K rel | mu_b aff | mu_b rel | mu_ps rel | EMT K | EMT mu |\n|---|---|---|---|---|---|---|---|");
        for a in &r.alpha {
            let [x, y] = moduli_of(&a.moduli);
            let (ek, eu) = emt_paper(m, a.alpha, a.moduli.pressure);
            let _ = writeln!(
                s,
                "| {} | {:.4e} | {:.4e} | {:.4e} | {:.4e} | {:.4e} | {:.4e} | {:.4e} |",
                a.alpha, x[0], y[0], x[2], y[2], y[1], ek, eu
            );
        }
    }
    s
}

/// The report's affine moduli against EMT and the preparation's stages.
fn emt_and_preparation_sections(m: &Material, r: &PaperResult) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "\n**Affine moduli against EMT** (Z = 6, phi = 0.64; and modified with the measured Z, phi):\n\n| p | K aff / EMT | mu aff / EMT | K aff / mEMT | mu aff / mEMT | K rel / mEMT | mu rel / mEMT |\n|---|---|---|---|---|---|---|");
    for row in &r.pressures {
        let mm = &row.moduli;
        let [a, l] = moduli_of(mm);
        let (ek, eu) = emt_paper(m, 1.0, mm.pressure);
        let (mk, mu_) = emt(m, 1.0, mm.phi, mm.z, mm.pressure);
        let (mua, mur) = (mu_iso(a[1], a[2]), mu_iso(l[1], l[2]));
        let _ = writeln!(
            s,
            "| {:.3e} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} |",
            mm.pressure,
            a[0] / ek,
            mua / eu,
            a[0] / mk,
            mua / mu_,
            l[0] / mk,
            mur / mu_
        );
    }
    let _ = writeln!(s, "\n## Preparation\n\nSteps (wall s) per stage; the stop below RCP: pressure and Z after relaxing there (the paper: both fall to ~0).\n\n| target p | stages | p after relax below RCP | Z there |\n|---|---|---|---|");
    for row in &r.pressures {
        let st: Vec<String> = row
            .stages
            .iter()
            .map(|x| format!("{} {} ({:.1})", x.name, x.steps, x.wall_s))
            .collect();
        let b = &row.stages[2];
        let _ = writeln!(
            s,
            "| {:.1e} | {} | {:.3e} Pa at phi {:.4} | {:.3} |",
            row.target,
            st.join(", "),
            b.pressure,
            b.phi,
            b.z
        );
    }
    s
}

fn list(v: &[f64]) -> String {
    let s: Vec<String> = v.iter().map(|x| format!("{x:.3}")).collect();
    s.join(", ")
}
