//! The study's figures, as charts of one journal column (`crate::compare::chart`: PNG at 300 dpi
//! and SVG, 8.5 cm wide): Figures 1a, 1b, 2, 3, 4a and 4b of the paper, the sound speeds, and
//! the finite-size scan where the scene asks for one. Points are the mean over the seeds with the
//! standard error as error bars (none with one seed); laboratory data are black squares.

use crate::compare::chart::{AxisSpec, Chart, Mark, Series, THEORY};
use crate::compare::figure::colour;
use crate::compare::ticks::{si, Unit};
use crate::harness::paper::{label, moduli_of, mu_iso, PressureRow};
use crate::harness::paper_ensemble::{Ensemble, Stat};
use crate::harness::paper_experiment::{Experiment, Lab};
use crate::harness::scene::Scene;
use crate::protocol::emt::{emt, emt_paper, fit_z, z_eq2};
use plotters::style::{RGBColor, BLACK};
use std::path::{Path, PathBuf};

const BLUE_: RGBColor = colour(0);
const ORANGE: RGBColor = colour(1);
const GREEN_: RGBColor = colour(2);
const RED_: RGBColor = colour(3);

const PA: Unit = Unit::Si("Pa");

/// Points (x, mean) with their error bars (the standard errors).
pub(crate) fn stat_series(name: &str, x: &[f64], s: &[Stat], mark: Mark, c: RGBColor) -> Series {
    let pts = x.iter().zip(s).map(|(x, s)| (*x, s.mean)).collect();
    Series::new(name, pts, mark, c).with_err(s.iter().map(|s| s.sem).collect())
}

/// The laboratory data of `q`, if any.
fn lab(exp: Option<&Experiment>, q: Lab) -> Option<Series> {
    let pts = exp?.points(q);
    (!pts.is_empty()).then(|| Series::new("experiment", pts, Mark::Square, BLACK))
}

fn pressure_axis() -> AxisSpec {
    AxisSpec::new("p", PA, true)
}

/// Write every figure of the study into `out` (PNG and SVG); returns the files.
pub fn write_study_figures(
    scene: &Scene,
    e: &Ensemble,
    exp: Option<&Experiment>,
    out: &Path,
) -> anyhow::Result<Vec<PathBuf>> {
    let mut figs = pressure_figures(scene, e, exp);
    figs.push(("sound_speeds", sound_figure(scene, e, exp)));
    figs.extend(alpha_figures(scene, e)?);
    figs.extend(size_figures(e));
    let mut files = Vec::new();
    for (name, c) in &figs {
        files.extend(c.write(out, name)?);
    }
    Ok(files)
}

/// The measured pressures (mean over the seeds) and a grid of 41 pressures across them.
pub(crate) fn pressures(e: &Ensemble) -> (Vec<f64>, Vec<f64>) {
    let p: Vec<f64> = e
        .by_pressure(|r| r.moduli.pressure)
        .iter()
        .map(|s| s.mean)
        .collect();
    let pmin = p.iter().cloned().fold(f64::INFINITY, f64::min);
    let pmax = p.iter().cloned().fold(0.0, f64::max);
    let grid = (0..=40)
        .map(|i| pmin * (pmax / pmin).powf(i as f64 / 40.0))
        .collect();
    (p, grid)
}

/// mu (five-mode average) of a row, affine (0) or relaxed (1).
fn mu_of(r: &PressureRow, s: usize) -> f64 {
    let m = moduli_of(&r.moduli)[s];
    mu_iso(m[1], m[2])
}

/// Figures 1a, 1b, 2 and 3: moduli and coordination against pressure, with EMT.
fn pressure_figures(
    scene: &Scene,
    e: &Ensemble,
    exp: Option<&Experiment>,
) -> Vec<(&'static str, Chart)> {
    let m = &scene.material;
    let (p, grid) = pressures(e);
    let emt_line = |which: usize, f: &dyn Fn(f64, f64) -> f64| -> Vec<(f64, f64)> {
        grid.iter()
            .map(|&q| {
                let (k, u) = emt_paper(m, 1.0, q);
                (q, f(q, if which == 0 { k } else { u }))
            })
            .collect()
    };
    let mut figs = Vec::new();
    for (name, which, title, q, sym) in [
        ("fig1a", 0usize, "Fig. 1a: bulk modulus", Lab::K, "K"),
        ("fig1b", 1, "Fig. 1b: shear modulus", Lab::Mu, "μ"),
    ] {
        let get = |s: usize| {
            e.by_pressure(move |r| {
                if which == 0 {
                    moduli_of(&r.moduli)[s][0]
                } else {
                    mu_of(r, s)
                }
            })
        };
        let mut series = vec![
            stat_series("relaxed", &p, &get(1), Mark::Filled, BLUE_),
            stat_series("affine", &p, &get(0), Mark::Open, ORANGE),
            Series::new(
                "EMT (Z = 6, φ = 0.64)",
                emt_line(which, &|_, v| v),
                Mark::Dashed,
                THEORY,
            ),
        ];
        series.extend(lab(exp, q));
        figs.push((
            name,
            Chart {
                title: title.into(),
                x: pressure_axis(),
                y: AxisSpec::new(sym, PA, true),
                series,
            },
        ));
    }
    figs.push(("fig2", z_figure(e, &p, &grid)));
    // mu / p^(1/3) in MPa^(2/3): mu[MPa] / p[MPa]^(1/3)
    let per = |mu: f64, q: f64| mu / 1e6 / (q / 1e6).cbrt();
    let scaled =
        |s: usize| -> Vec<Stat> { e.by_pressure(move |r| per(mu_of(r, s), r.moduli.pressure)) };
    let memt = e.by_pressure(|r| {
        let mm = &r.moduli;
        per(emt(m, 1.0, mm.phi, mm.z, mm.pressure).1, mm.pressure)
    });
    figs.push((
        "fig3",
        Chart {
            title: "Fig. 3: μ / p^(1/3)".into(),
            x: pressure_axis(),
            y: AxisSpec::new("μ / p^(1/3)", Unit::Plain("MPa^(2/3)"), false),
            series: vec![
                stat_series("relaxed", &p, &scaled(1), Mark::Filled, BLUE_),
                stat_series("affine", &p, &scaled(0), Mark::Open, ORANGE),
                Series::new("EMT", emt_line(1, &per), Mark::Dashed, THEORY),
                stat_series("modified EMT (Z(p), φ(p))", &p, &memt, Mark::Line, GREEN_),
            ],
        },
    ));
    figs
}

/// Figure 2: Z(p) with and without rattlers, the paper's Eq. 2 and the fit.
fn z_figure(e: &Ensemble, p: &[f64], grid: &[f64]) -> Chart {
    let z = e.by_pressure(|r| r.moduli.z);
    let mut zs = vec![
        stat_series("Z", p, &z, Mark::Filled, BLUE_),
        stat_series(
            "Z, no rattlers",
            p,
            &e.by_pressure(|r| r.moduli.z_no_rattlers),
            Mark::Open,
            GREEN_,
        ),
        Series::new(
            "Eq. 2 as printed",
            grid.iter().map(|&q| (q, z_eq2(q))).collect(),
            Mark::Dashed,
            THEORY,
        ),
    ];
    let zm: Vec<f64> = z.iter().map(|s| s.mean).collect();
    if let Some(fit) = fit_z(p, &zm) {
        let pts = grid.iter().map(|&q| (q, fit.z(q))).collect();
        zs.push(Series::new("fit Z0 + (p/p0)^β", pts, Mark::Line, ORANGE));
    }
    Chart {
        title: "Fig. 2: coordination number".into(),
        x: pressure_axis(),
        y: AxisSpec::new("Z", Unit::Plain(""), false),
        series: zs,
    }
}

/// The sound speeds v_p and v_s (affine and relaxed) against pressure, with EMT's and the data.
fn sound_figure(scene: &Scene, e: &Ensemble, exp: Option<&Experiment>) -> Chart {
    let (p, grid) = pressures(e);
    let m = &scene.material;
    let col = |n: &str| e.named(scene, n);
    let emt_v = |s: bool| -> Vec<(f64, f64)> {
        grid.iter()
            .map(|&q| {
                let (k, u) = emt_paper(m, 1.0, q);
                let (vp, vs) = crate::harness::paper::sound_speeds(k, u, 0.64, m.density);
                (q, if s { vs } else { vp })
            })
            .collect()
    };
    let mut series = vec![
        stat_series("v_p relaxed", &p, &col("v_p_rel"), Mark::Filled, BLUE_),
        stat_series("v_p affine", &p, &col("v_p_aff"), Mark::Open, BLUE_),
        stat_series("v_s relaxed", &p, &col("v_s_rel"), Mark::Filled, ORANGE),
        stat_series("v_s affine", &p, &col("v_s_aff"), Mark::Open, ORANGE),
        Series::new("EMT v_p", emt_v(false), Mark::Dashed, BLUE_),
        Series::new("EMT v_s", emt_v(true), Mark::Dashed, ORANGE),
    ];
    for (q, name, c) in [
        (Lab::Vp, "experiment v_p", BLACK),
        (Lab::Vs, "experiment v_s", RED_),
    ] {
        if let Some(mut s) = lab(exp, q) {
            s.name = name.into();
            s.colour = c;
            series.push(s);
        }
    }
    Chart {
        title: "Sound speeds".into(),
        x: pressure_axis(),
        y: AxisSpec::new("v", Unit::Plain("m/s"), true),
        series,
    }
}

/// Figures 4a and 4b: the alpha scan and the shear stress's relaxation (the first seed's).
fn alpha_figures(scene: &Scene, e: &Ensemble) -> anyhow::Result<Vec<(&'static str, Chart)>> {
    let m = &scene.material;
    let al: Vec<f64> = e.first().alpha.iter().map(|a| a.alpha).collect();
    let st = |s: usize, c: usize| e.by_alpha(move |a| moduli_of(&a.moduli)[s][c]);
    let ap = scene.study.alpha_pressure;
    let agrid: Vec<f64> = (0..=20).map(|i| i as f64 / 20.0).collect();
    let emt_a = |c: usize| -> Vec<(f64, f64)> {
        agrid
            .iter()
            .map(|&a| {
                let (k, u) = emt_paper(m, a, ap);
                (a, if c == 0 { k } else { u })
            })
            .collect()
    };
    let fig4a = Chart {
        title: format!("Fig. 4a: moduli against α at {}", si(ap, "Pa")),
        x: AxisSpec::new("α", Unit::Plain(""), false),
        y: AxisSpec::new("modulus", PA, false),
        series: vec![
            stat_series("K affine", &al, &st(0, 0), Mark::Open, BLUE_),
            stat_series("K relaxed", &al, &st(1, 0), Mark::Filled, BLUE_),
            stat_series("μ (biaxial) affine", &al, &st(0, 2), Mark::Open, ORANGE),
            stat_series("μ (biaxial) relaxed", &al, &st(1, 2), Mark::Filled, ORANGE),
            Series::new("EMT K", emt_a(0), Mark::Dashed, BLUE_),
            Series::new("EMT μ", emt_a(1), Mark::Dashed, ORANGE),
        ],
    };
    let path = e.dirs[0].join(format!("relaxation_p{}.csv", label(ap)));
    let fig4b = Chart {
        title: format!("Fig. 4b: shear stress relaxing, {}", si(ap, "Pa")),
        x: AxisSpec::new("time", Unit::Si("s"), false),
        y: AxisSpec::new("σ_xy", PA, false),
        series: vec![Series::new(
            "σ_xy after the affine step",
            read_series(&path)?,
            Mark::Line,
            BLUE_,
        )],
    };
    Ok(vec![("fig4a", fig4a), ("fig4b", fig4b)])
}

/// The finite-size scan: K/mu relaxed and Z against N, one series per pressure.
fn size_figures(e: &Ensemble) -> Vec<(&'static str, Chart)> {
    if e.sizes.is_empty() {
        return Vec::new();
    }
    let n: Vec<f64> = e.sizes.iter().map(|s| s.n as f64).collect();
    let per_p =
        |f: &dyn Fn(&crate::harness::paper_ensemble::SizeRow, usize) -> Stat| -> Vec<Series> {
            (0..e.sizes[0].p.len())
                .map(|k| {
                    let s: Vec<Stat> = e.sizes.iter().map(|r| f(r, k)).collect();
                    let name = format!("p = {}", si(e.sizes[0].p[k], "Pa"));
                    stat_series(&name, &n, &s, Mark::Filled, colour(k))
                })
                .collect()
        };
    let chart = |title: &str, y: &str, series| Chart {
        title: title.into(),
        x: AxisSpec::new("N", Unit::Plain(""), true),
        y: AxisSpec::new(y, Unit::Plain(""), false),
        series,
    };
    vec![
        (
            "finite_size_k_over_mu",
            chart(
                "Finite size: K/μ relaxed",
                "K/μ",
                per_p(&|r, k| r.k_over_mu[k]),
            ),
        ),
        (
            "finite_size_z",
            chart("Finite size: Z", "Z", per_p(&|r, k| r.z[k])),
        ),
    ]
}

pub(crate) fn read_series(path: &Path) -> anyhow::Result<Vec<(f64, f64)>> {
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
