//! The study's report, which sets each headline number beside the paper's (its figures:
//! `paper_figures`). With several seeds the per-pressure tables show the first seed's study and
//! the verdicts (`paper_verdicts`) the ensemble's means and standard errors.

use crate::harness::paper::{moduli_of, mu_iso, PaperResult};
use crate::harness::paper_ensemble::Ensemble;
use crate::harness::paper_experiment::Experiment;
use crate::harness::paper_figures::write_study_figures;
use crate::harness::scene::Scene;
use crate::material::Material;
use crate::protocol::emt::{emt, emt_paper, fit_z, z_eq2, PowerFit};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Write the figures of one study (one seed, no laboratory data) as PNG and SVG into `out`,
/// where the study's files are; returns the files.
pub fn write_figures(scene: &Scene, r: &PaperResult, out: &Path) -> anyhow::Result<Vec<PathBuf>> {
    write_study_figures(scene, &Ensemble::single(scene, r.clone(), out), None, out)
}

/// Write `report.md` of one study (one seed, no laboratory data).
pub fn write_report(
    scene: &Scene,
    r: &PaperResult,
    figures: &[PathBuf],
    path: &Path,
) -> anyhow::Result<()> {
    let dir = path.parent().unwrap_or(Path::new("."));
    let e = Ensemble::single(scene, r.clone(), dir);
    write_study_report(scene, &e, None, figures, path)
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len().max(1) as f64;
    let m = v.iter().sum::<f64>() / n;
    let sd = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n).sqrt();
    (m, sd)
}

pub(crate) fn fit_line(name: &str, f: Option<PowerFit>, unit: &str) -> String {
    match f {
        Some(f) => format!(
            "- {name}: Z0 = {:.3}, p0 = {:.4e} {unit}, beta = {:.3} (rms residual {:.3e})\n",
            f.z0, f.p0, f.beta, f.rms
        ),
        None => format!("- {name}: fewer than three pressures, no fit\n"),
    }
}

/// Write `report.md` of a study over its seeds, with the laboratory data where given.
pub fn write_study_report(
    scene: &Scene,
    e: &Ensemble,
    exp: Option<&Experiment>,
    figures: &[PathBuf],
    path: &Path,
) -> anyhow::Result<()> {
    let r = e.first();
    let m = &scene.material;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# crossdem paper: Makse, Gland, Johnson & Schwartz, PRL 83, 5070 (1999)\n\n{}\
         Units: Pa; compression positive. mu is the five-mode isotropic average \
         (3 mu_pure_shear + 2 mu_biaxial)/5; both tests are listed in `results.csv`.\n",
        setup_line(scene, e)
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
        fit_line("Z (all grains)", fit_z(&p, &z), "Pa"),
        fit_line("Z without rattlers", fit_z(&p, &znr), "Pa")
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
    s += &crate::harness::paper_verdicts::sections(scene, e, exp);
    s += &files_section(e, figures);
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

/// The report's sentence on the run's set-up (grains, material, preparation, seeds, the moduli
/// tests, the wall time), with the blank line after it.
pub(crate) fn setup_line(scene: &Scene, e: &Ensemble) -> String {
    let m = &scene.material;
    format!(
        "N = {}, radii {:?} m, G = {:e} Pa, nu = {}, preparation `{}`, seed {}{}, friction {} in \
         the moduli tests, strain 1e-3 x mean overlap ratio, relaxation by local damping (alpha > 0) or FIRE (alpha = 0) to imbalance {:e}. \
         Wall time of this run: {:.1} s (work reused from an earlier run is not counted).\n\n",
        scene.grains.n,
        scene.grains.radii,
        m.shear_modulus,
        m.poisson,
        scene.study.method.name(),
        e.seeds[0],
        seeds_note(e),
        scene.moduli.friction,
        scene.moduli.tol,
        e.wall_s
    )
}

/// The report's list of files.
pub(crate) fn files_section(e: &Ensemble, figures: &[PathBuf]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "\n## Files\n\n{}`results.csv`, `alpha.csv`, `relaxation_*.csv`, `moduli/*.json` (crossdem.moduli.v1), `packings/p*/` (packing.csv/.json, stages/, grains.dump, contacts.dump){}, figures:",
        if e.seeds.len() > 1 {
            "`results_ensemble.csv` (per pressure, each quantity's mean and standard error over the seeds); per seed in `seed<S>/`: "
        } else {
            "`results_ensemble.csv`, "
        },
        if e.sizes.is_empty() {
            ""
        } else {
            "; `finite_size.csv` and the scan's studies in `sizes/n<N>/`"
        }
    );
    for f in figures {
        if let Some(n) = f.file_name() {
            let _ = writeln!(s, "- {}", n.to_string_lossy());
        }
    }
    s
}

/// After the seed in the report's first line: the other seeds, where there are some.
pub(crate) fn seeds_note(e: &Ensemble) -> String {
    if e.seeds.len() < 2 {
        return String::new();
    }
    format!(
        " (of the {} seeds {:?}; the tables per pressure are this seed's, the verdicts below the \
         ensemble's)",
        e.seeds.len(),
        e.seeds
    )
}

pub(crate) fn list(v: &[f64]) -> String {
    let s: Vec<String> = v.iter().map(|x| format!("{x:.3}")).collect();
    s.join(", ")
}
