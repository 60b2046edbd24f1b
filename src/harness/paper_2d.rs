//! The study in 2D (`paper --dim 2`, `[grains] dim = 2`): its figures and report. Pressures and
//! moduli are in N/m (the in-plane stress (sigma_xx + sigma_yy)/2 and its response), mu is the
//! mean of the two in-plane shear modes, and the theory is the 2D EMT
//! ([`crate::protocol::emt::emt_2d`]); the paper's 3D numbers (K/mu = 1.05, Eq. 2, Z = 6, the
//! five-mode average, the sound speeds) do not apply and the report says so.

use crate::compare::chart::{AxisSpec, Chart, Mark, Series, THEORY};
use crate::compare::figure::colour;
use crate::compare::ticks::{si, Unit};
use crate::harness::paper::{emt_pair, label, moduli_of, mu_avg, PaperResult, PressureRow};
use crate::harness::paper_ensemble::{Ensemble, Stat};
use crate::harness::paper_figures::{pressures, read_series, stat_series};
use crate::harness::paper_report::{files_section, fit_line, list, setup_line};
use crate::harness::scene::Scene;
use crate::protocol::emt::fit_z;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

const NM: Unit = Unit::Si("N/m");

/// The heading of the 2D report's verdicts (the section `report.html` shows first).
pub const HEADLINE: &str = "Headline numbers in 2D";

/// The affine K/mu of 2D EMT at alpha: 2 C_n / (C_n + alpha C_t).
pub fn emt_ratio_2d(scene: &Scene, alpha: f64) -> f64 {
    let m = &scene.material;
    2.0 * m.c_n() / (m.c_n() + alpha * m.c_t())
}

/// [K, mu] of a row, affine (0) or relaxed (1).
fn k_mu(scene: &Scene, r: &PressureRow, s: usize) -> [f64; 2] {
    let m = moduli_of(&r.moduli)[s];
    [m[0], mu_avg(scene, m[1], m[2])]
}

/// Write the 2D study's figures into `out` (PNG and SVG); returns the files.
pub fn write_figures_2d(scene: &Scene, e: &Ensemble, out: &Path) -> anyhow::Result<Vec<PathBuf>> {
    let (p, grid) = pressures(e);
    let axis = || AxisSpec::new("p", NM, true);
    let mut figs = Vec::new();
    for (name, c, title, sym) in [
        ("k_2d", 0usize, "2D: bulk modulus", "K"),
        ("mu_2d", 1, "2D: shear modulus", "μ"),
    ] {
        let get = |s: usize| e.by_pressure(move |r| k_mu(scene, r, s)[c]);
        let emt =
            |which: usize| e.by_pressure(move |r| pick(emt_pair(scene, 1.0, &r.moduli)[which], c));
        let series = vec![
            stat_series("relaxed", &p, &get(1), Mark::Filled, colour(0)),
            stat_series("affine", &p, &get(0), Mark::Open, colour(1)),
            stat_series("EMT (Z = 4, φ = 0.84)", &p, &emt(0), Mark::Dashed, THEORY),
            stat_series("EMT (Z(p), φ(p))", &p, &emt(1), Mark::Line, colour(2)),
        ];
        figs.push((
            name,
            chart(title, axis(), AxisSpec::new(sym, NM, true), series),
        ));
    }
    let ratio = |s: usize| e.by_pressure(move |r| k_mu(scene, r, s)[0] / k_mu(scene, r, s)[1]);
    let emt_line = p.iter().map(|&q| (q, emt_ratio_2d(scene, 1.0))).collect();
    figs.push((
        "k_over_mu_2d",
        chart(
            "2D: K/μ",
            axis(),
            AxisSpec::new("K/μ", Unit::Plain(""), true),
            vec![
                stat_series("relaxed", &p, &ratio(1), Mark::Filled, colour(0)),
                stat_series("affine", &p, &ratio(0), Mark::Open, colour(1)),
                Series::new("EMT", emt_line, Mark::Dashed, THEORY),
            ],
        ),
    ));
    figs.push(("z_2d", z_figure(e, &p, &grid, axis())));
    figs.extend(alpha_figures(scene, e)?);
    let mut files = Vec::new();
    for (name, c) in &figs {
        files.extend(c.write(out, name)?);
    }
    Ok(files)
}

fn pick(v: (f64, f64), c: usize) -> f64 {
    if c == 0 {
        v.0
    } else {
        v.1
    }
}

fn chart(title: &str, x: AxisSpec, y: AxisSpec, series: Vec<Series>) -> Chart {
    Chart {
        title: title.into(),
        x,
        y,
        series,
    }
}

/// Z(p) with and without rattlers, the isostatic 4 and the fit of Z without rattlers.
fn z_figure(e: &Ensemble, p: &[f64], grid: &[f64], x: AxisSpec) -> Chart {
    let znr = e.by_pressure(|r| r.moduli.z_no_rattlers);
    let mut series = vec![
        stat_series(
            "Z",
            p,
            &e.by_pressure(|r| r.moduli.z),
            Mark::Filled,
            colour(0),
        ),
        stat_series("Z, no rattlers", p, &znr, Mark::Open, colour(2)),
        Series::new(
            "isostatic Z = 4",
            grid.iter().map(|&q| (q, 4.0)).collect(),
            Mark::Dashed,
            THEORY,
        ),
    ];
    let zm: Vec<f64> = znr.iter().map(|s: &Stat| s.mean).collect();
    if let Some(fit) = fit_z(p, &zm) {
        let pts = grid.iter().map(|&q| (q, fit.z(q))).collect();
        series.push(Series::new("fit Z0 + (p/p0)^β", pts, Mark::Line, colour(1)));
    }
    chart(
        "2D: coordination number",
        x,
        AxisSpec::new("Z", Unit::Plain(""), false),
        series,
    )
}

/// The moduli against alpha at the scan's pressure, and the shear stress relaxing there.
fn alpha_figures(scene: &Scene, e: &Ensemble) -> anyhow::Result<Vec<(&'static str, Chart)>> {
    let al: Vec<f64> = e.first().alpha.iter().map(|a| a.alpha).collect();
    let ap = scene.study.alpha_pressure;
    let st = |s: usize, c: usize| {
        e.by_alpha(move |a| {
            let m = moduli_of(&a.moduli)[s];
            [m[0], mu_avg(scene, m[1], m[2])][c]
        })
    };
    let emt = |c: usize| e.by_alpha(move |a| pick(emt_pair(scene, a.alpha, &a.moduli)[1], c));
    let alpha = chart(
        &format!("2D: moduli against α at {}", si(ap, "N/m")),
        AxisSpec::new("α", Unit::Plain(""), false),
        AxisSpec::new("modulus", NM, false),
        vec![
            stat_series("K affine", &al, &st(0, 0), Mark::Open, colour(0)),
            stat_series("K relaxed", &al, &st(1, 0), Mark::Filled, colour(0)),
            stat_series("μ affine", &al, &st(0, 1), Mark::Open, colour(1)),
            stat_series("μ relaxed", &al, &st(1, 1), Mark::Filled, colour(1)),
            stat_series("EMT K (Z(p), φ(p))", &al, &emt(0), Mark::Dashed, colour(0)),
            stat_series("EMT μ (Z(p), φ(p))", &al, &emt(1), Mark::Dashed, colour(1)),
        ],
    );
    let path = e.dirs[0].join(format!("relaxation_p{}.csv", label(ap)));
    let relax = chart(
        &format!("2D: shear stress relaxing, {}", si(ap, "N/m")),
        AxisSpec::new("time", Unit::Si("s"), false),
        AxisSpec::new("σ_xy", NM, false),
        vec![Series::new(
            "σ_xy after the affine step",
            read_series(&path)?,
            Mark::Line,
            colour(0),
        )],
    );
    Ok(vec![("alpha_2d", alpha), ("relaxation_2d", relax)])
}

/// Write `report.md` of a 2D study.
pub fn write_report_2d(
    scene: &Scene,
    e: &Ensemble,
    figures: &[PathBuf],
    path: &Path,
) -> anyhow::Result<()> {
    let r = e.first();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# crossdem paper --dim 2: the study of Makse et al. (PRL 83, 5070, 1999) in two dimensions\n\n\
         {}Units: p is (sigma_xx + sigma_yy)/2 and the moduli are its response, N/m; compression \
         positive. mu is the mean of the two in-plane shear modes (mu_pure_shear + mu_biaxial)/2. \
         EMT is the 2D one: K = Z phi k_n / (2 pi), mu = Z phi (k_n + alpha k_t) / (4 pi) at the \
         mean contact force 2 pi r p / (Z phi), r the mean radius.\n",
        setup_line(scene, e)
    );
    let _ = writeln!(
        s,
        "## Per pressure\n\n| target p | p | phi | Z | Z no rattlers | K aff | K rel | mu aff | mu rel | K/mu aff | K/mu rel | EMT K | EMT mu | wall s |\n|{}",
        "---|".repeat(14)
    );
    let (mut kr_aff, mut kr_rel) = (Vec::new(), Vec::new());
    for row in &r.pressures {
        let mm = &row.moduli;
        let ([ka, ua], [kr, ur]) = (k_mu(scene, row, 0), k_mu(scene, row, 1));
        let (ek, eu) = emt_pair(scene, 1.0, mm)[1];
        kr_aff.push(ka / ua);
        kr_rel.push(kr / ur);
        let _ = writeln!(
            s,
            "| {:.1e} | {:.4e} | {:.4} | {:.3} | {:.3} | {:.4e} | {:.4e} | {:.4e} | {:.4e} | {:.3} | {:.3} | {:.4e} | {:.4e} | {:.1} |",
            row.target, mm.pressure, mm.phi, mm.z, mm.z_no_rattlers, ka, kr, ua, ur, ka / ua,
            kr / ur, ek, eu, row.wall_s
        );
    }
    let p: Vec<f64> = r.pressures.iter().map(|x| x.moduli.pressure).collect();
    let z: Vec<f64> = r.pressures.iter().map(|x| x.moduli.z).collect();
    let znr: Vec<f64> = r.pressures.iter().map(|x| x.moduli.z_no_rattlers).collect();
    let low = p
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))
        .map_or(0, |(k, _)| k);
    let ratio = emt_ratio_2d(scene, 1.0);
    let _ = write!(
        s,
        "\n## {HEADLINE}\n\n\
         **Z without rattlers at the lowest pressure** ({}): {:.3}, against the isostatic 4 of \
         frictionless disks ({:+.3}).\n\n\
         **K/mu affine**: {}; 2D EMT 2 C_n / (C_n + C_t) = 2 (2 - nu) / (4 - 3 nu) = {ratio:.3}.\n\n\
         **K/mu relaxed**: {} (the relaxation lowers mu more than K, as in 3D).\n\n\
         **Z(p)**, fitted as Z - Z0 = (p/p0)^beta:\n\n{}{}",
        si(p[low], "N/m"),
        znr[low],
        znr[low] - 4.0,
        list(&kr_aff),
        list(&kr_rel),
        fit_line("Z (all grains)", fit_z(&p, &z), "N/m"),
        fit_line("Z without rattlers", fit_z(&p, &znr), "N/m")
    );
    s += &alpha_section(scene, r);
    s += "\n## Not applicable in 2D\n\nThe paper's 3D numbers are not compared: its K/mu = 1.05 \
          +- 0.1, Eq. 2 (Z = 6 + ...), the EMT at Z = 6 and phi = 0.64, the five-mode average of \
          mu and the sound speeds (NaN in `results.csv`).\n";
    s += &files_section(e, figures);
    crate::io::write_atomic(path, s.as_bytes())?;
    Ok(())
}

/// The alpha scan's table with 2D EMT at the measured Z and phi.
fn alpha_section(scene: &Scene, r: &PaperResult) -> String {
    let mut s = format!(
        "\n## The alpha scan at {}\n\n| alpha | K aff | K rel | mu aff | mu rel | K/mu rel | EMT K/mu |\n|{}\n",
        si(scene.study.alpha_pressure, "N/m"),
        "---|".repeat(7)
    );
    for a in &r.alpha {
        let [x, l] = moduli_of(&a.moduli);
        let (ua, ur) = (mu_avg(scene, x[1], x[2]), mu_avg(scene, l[1], l[2]));
        let _ = writeln!(
            s,
            "| {} | {:.4e} | {:.4e} | {:.4e} | {:.4e} | {:.3} | {:.3} |",
            a.alpha,
            x[0],
            l[0],
            ua,
            ur,
            l[0] / ur,
            emt_ratio_2d(scene, a.alpha)
        );
    }
    s
}
