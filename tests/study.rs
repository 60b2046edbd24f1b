//! The study over seeds, sizes and laboratory data (`paper --seeds`, `[study] seeds, sizes,
//! experiment`), its sound speeds against the FCC lattice sums, and the figures' tick labels read
//! from their SVG text.

mod common;

use common::cli::{crossdem, PAPER_FIGURES};
use common::fcc::LatticeSum;
use crossdem::compare::figure::svg_texts;
use crossdem::compare::ticks::is_exponent_notation;
use crossdem::harness::paper::{mu_iso, sound_speeds};
use crossdem::material::Material;
use nalgebra::Matrix3;
use std::path::Path;

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// The FCC crystal's affine moduli from its lattice sums give sound speeds whose squares times
/// rho* are the direction averages of its longitudinal and transverse stiffness (the Voigt
/// averages of the full stiffness tensor C, an identity for cubic symmetry):
/// rho* v_p^2 = (C_iijj + 2 C_ijij) / 15 and rho* v_s^2 = (3 C_ijij - C_iijj) / 30.
#[test]
fn fcc_sound_speeds_are_the_direction_averages_of_its_stiffness() {
    let m = Material::default();
    let r = 5e-5;
    let p = crossdem::lattice::fcc(3, r, 1e-3);
    let lat = LatticeSum::of(&p, &m, 1.0);
    // C_ijkl = dsigma_ij under the symmetric unit strain (e_k e_l + e_l e_k) / 2:
    // C_iijj sums the traces of the diagonal strains' responses, C_ijij the kl-th component of each
    let (mut iijj, mut ijij) = (0.0, 0.0);
    for k in 0..3 {
        for l in 0..3 {
            let mut e = Matrix3::zeros();
            e[(k, l)] += 0.5;
            e[(l, k)] += 0.5;
            let ds = lat.affine_dstress(&e);
            let ds = (ds + ds.transpose()) * 0.5;
            if k == l {
                iijj += ds.trace();
            }
            ijij += ds[(k, l)];
        }
    }
    let set = lat.affine_moduli(1.0);
    let (k, mu) = (
        set.k.unwrap(),
        mu_iso(set.mu_pure_shear.unwrap(), set.mu_biaxial.unwrap()),
    );
    let phi = p.len() as f64 * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3) / p.cell.volume();
    assert!((phi - 0.7405).abs() < 0.01, "FCC phi {phi}");
    let (vp, vs) = sound_speeds(k, mu, phi, m.density);
    let rho = phi * m.density;
    let (want_p, want_s) = (
        ((iijj + 2.0 * ijij) / 15.0 / rho).sqrt(),
        ((3.0 * ijij - iijj) / 30.0 / rho).sqrt(),
    );
    assert!(
        (vp / want_p - 1.0).abs() < 1e-9,
        "v_p {vp} against {want_p}"
    );
    assert!(
        (vs / want_s - 1.0).abs() < 1e-9,
        "v_s {vs} against {want_s}"
    );
    // and they are glass-bead speeds at this overlap: hundreds of m/s to a few km/s
    assert!(vs < vp && (100.0..5000.0).contains(&vp), "{vp} {vs}");
}

/// The SVG text elements with their anchor position: (x, y, text).
fn positioned(svg: &str) -> Vec<(String, String, String)> {
    let attr = |el: &str, a: &str| -> String {
        let k = el.find(&format!(" {a}=\"")).map(|k| k + a.len() + 3);
        k.map(|k| el[k..k + el[k..].find('"').unwrap()].to_string())
            .unwrap_or_default()
    };
    svg.split("<text")
        .skip(1)
        .map(|el| {
            let body = &el[el.find('>').unwrap() + 1..el.find("</text>").unwrap()];
            (attr(el, "x"), attr(el, "y"), body.trim().to_string())
        })
        .collect()
}

/// A tick label: a plain decimal (0.1, -11.85, 2000) or a decade (10⁻³).
fn numeric(s: &str) -> bool {
    s.parse::<f64>().is_ok()
        || (s.starts_with("10") && s[2..].chars().all(|c| "⁻⁰¹²³⁴⁵⁶⁷⁸⁹".contains(c)))
}

/// Every figure's SVG: no text in exponent notation, and per axis at least four distinct tick
/// labels (the x axis's share one y, the y axis's one x).
fn check_figure_ticks(svg_path: &Path) {
    let svg = std::fs::read_to_string(svg_path).unwrap();
    let all = svg_texts(&svg);
    assert!(
        !all.iter().any(|t| is_exponent_notation(t)),
        "{svg_path:?}: {all:?}"
    );
    let labels: Vec<_> = positioned(&svg)
        .into_iter()
        .filter(|t| numeric(&t.2))
        .collect();
    let most = |key: &dyn Fn(&(String, String, String)) -> String| -> Vec<String> {
        let mut best: Vec<String> = Vec::new();
        for l in &labels {
            let group: Vec<String> = labels
                .iter()
                .filter(|m| key(m) == key(l))
                .map(|m| m.2.clone())
                .collect();
            if group.len() > best.len() {
                best = group;
            }
        }
        best
    };
    for (axis, group) in [("x", most(&|t| t.1.clone())), ("y", most(&|t| t.0.clone()))] {
        let mut d = group.clone();
        d.sort();
        d.dedup();
        assert!(
            group.len() >= 4 && d.len() == group.len(),
            "{svg_path:?} {axis} axis ticks {group:?}"
        );
    }
}

/// `paper` over three seeds on a small study (N = 150, three pressures, alpha 0 and 1) with a
/// finite-size scan and laboratory data: per-seed studies on disk, `results_ensemble.csv` with a
/// mean and a standard error per quantity, figures with error bars and readable ticks, and the
/// report's verdicts in standard errors and its distance from the data. Run again, it resumes.
#[test]
fn three_seeds_give_means_standard_errors_and_verdicts_in_them() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(
        d.join("lab.csv"),
        "p,K,mu,v_p,v_s\n# a comment line\n5e5,9e7,6e7,,\n2e6,1.6e8,1.1e8,1400,800\n5e7,,,2600,1500\n",
    )
    .unwrap();
    std::fs::write(
        d.join("scene.toml"),
        "[grains]\nn = 150\n[study]\nalpha = [0.0, 1.0]\nsizes = [60, 150]\nexperiment = \"lab.csv\"\n",
    )
    .unwrap();
    let scene = d.join("scene.toml");
    let out = d.join("out");
    let args = [
        "paper",
        "--config",
        scene.to_str().unwrap(),
        "--seeds",
        "3",
        "--out",
        out.to_str().unwrap(),
    ];
    let o = crossdem(&args);
    assert!(o.status.success(), "{}", text(&o.stderr));
    for s in 1..=3 {
        let r = std::fs::read_to_string(out.join(format!("seed{s}/results.csv"))).unwrap();
        assert_eq!(r.lines().count(), 4, "seed {s}");
    }
    let ens = std::fs::read_to_string(out.join("results_ensemble.csv")).unwrap();
    let mut lines = ens.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(&head[..4], ["p_target", "n_seeds", "p_mean", "p_sem"]);
    assert!(head.contains(&"v_s_rel_sem") && head.contains(&"k_over_mu_rel_mean"));
    let kmu = head.iter().position(|h| *h == "k_over_mu_rel_sem").unwrap();
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 3);
    for row in &rows {
        assert_eq!(row[1], 3.0);
        // three different packings: a positive, finite standard error below the mean
        assert!(row[kmu] > 0.0 && row[kmu] < 0.2 * row[kmu - 1], "{row:?}");
    }
    let size = std::fs::read_to_string(out.join("finite_size.csv")).unwrap();
    assert_eq!(size.lines().count(), 1 + 2 * 3);
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    for needle in [
        "## Verdicts against the paper, in standard errors",
        "**K independent of alpha**",
        "## Sound speeds",
        "v_p relaxed: b = ",
        "## Laboratory data",
        "| v_s | relaxed | 1 | 1 |",
        "## Finite size",
    ] {
        assert!(report.contains(needle), "{needle} not in the report");
    }
    assert!(report.matches(" SE |").count() >= 9, "verdicts in SE");
    let finite_size = ["finite_size_k_over_mu", "finite_size_z"];
    for f in PAPER_FIGURES.iter().chain(&finite_size) {
        check_figure_ticks(&out.join(format!("{f}.svg")));
    }
    let fig1 = std::fs::read_to_string(out.join("fig1a.svg")).unwrap();
    assert!(svg_texts(&fig1).iter().any(|t| t == "experiment"));
    // resumed: the same numbers, no moduli result computed again
    let kept = |s: u64| {
        let seed = out.join(format!("seed{s}"));
        ["p1e5_alpha0", "p1e5_alpha1", "p1e7_alpha1"]
            .iter()
            .map(|f| seed.join(format!("moduli/{f}.json")))
            .map(|f| std::fs::metadata(f).unwrap().modified().unwrap())
            .collect::<Vec<_>>()
    };
    let before: Vec<_> = (1..=3).map(kept).collect();
    let again = crossdem(&args);
    assert!(again.status.success(), "{}", text(&again.stderr));
    assert_eq!(
        std::fs::read_to_string(out.join("results_ensemble.csv")).unwrap(),
        ens
    );
    assert_eq!((1..=3).map(kept).collect::<Vec<_>>(), before, "recomputed");
}

/// A bad laboratory file stops `paper` before anything is written: exit 2, one line naming the
/// file, the line and the column.
#[test]
fn a_bad_experiment_file_names_its_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let scene = d.join("scene.toml");
    std::fs::write(&scene, "[study]\nexperiment = \"lab.csv\"\n").unwrap();
    let out = d.join("out");
    for (csv, needles) in [
        (
            "p,K\n1e6,2e8\n2e6,fast\n",
            ["lab.csv:3", "field `K`", "fast"],
        ),
        (
            "p,K,rho\n1e6,2e8,3\n",
            ["lab.csv:1", "field `rho`", "unknown column"],
        ),
        (
            "K,mu\n1e8,1e8\n",
            ["lab.csv:1", "field `p`", "no pressure column"],
        ),
        ("p,v_p\n-1e6,300\n", ["lab.csv:2", "field `p`", "positive"]),
    ] {
        std::fs::write(d.join("lab.csv"), csv).unwrap();
        let o = crossdem(&[
            "paper",
            "--config",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{csv}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        for n in needles {
            assert!(err.contains(n), "{err:?} does not say {n:?}");
        }
        assert!(!out.exists(), "{csv}: the output folder was created");
    }
}
