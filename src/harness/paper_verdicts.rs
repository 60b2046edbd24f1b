//! The report's sections on the ensemble: the sound speeds and their fitted exponents, the
//! verdicts against the paper in standard errors over the seeds, the distance from a user's
//! laboratory data, and the finite-size scan.

use crate::harness::paper::{moduli_of, mu_iso, AlphaRow, PressureRow};
use crate::harness::paper_ensemble::{stat, Ensemble, Stat};
use crate::harness::paper_experiment::{distance, Experiment, Lab};
use crate::harness::scene::Scene;
use crate::protocol::emt::{emt, z_eq2};
use std::fmt::Write as _;

/// `mean ± sem` (`mean` alone with one seed).
fn pm(s: Stat, prec: usize) -> String {
    if s.sem.is_finite() {
        format!("{:.prec$} ± {:.prec$}", s.mean, s.sem)
    } else {
        format!("{:.prec$}", s.mean)
    }
}

/// How many standard errors `s.mean` lies from `target` (and in which direction).
fn apart(s: Stat, target: f64) -> String {
    if s.sem.is_finite() && s.sem > 0.0 {
        format!("{:+.1} SE", (s.mean - target) / s.sem)
    } else if s.sem == 0.0 {
        format!("{:+.3} with SE 0 (the seeds agree)", s.mean - target)
    } else {
        "no SE (one seed)".into()
    }
}

/// The least-squares slope of ln y against ln x: the exponent of a power law y ~ x^b.
pub fn exponent(x: &[f64], y: &[f64]) -> Option<f64> {
    let pts: Vec<(f64, f64)> = x
        .iter()
        .zip(y)
        .filter(|(a, b)| **a > 0.0 && **b > 0.0 && b.is_finite())
        .map(|(a, b)| (a.ln(), b.ln()))
        .collect();
    if pts.len() < 2 {
        return None;
    }
    let n = pts.len() as f64;
    let (mx, my) = (
        pts.iter().map(|p| p.0).sum::<f64>() / n,
        pts.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

/// The report's sections on sound speeds, the verdicts, the laboratory data and the sizes.
pub fn sections(scene: &Scene, e: &Ensemble, exp: Option<&Experiment>) -> String {
    let mut s = sound_section(scene, e);
    s += &verdict_section(scene, e);
    if let Some(x) = exp {
        s += &experiment_section(scene, e, x);
    }
    s += &size_section(e);
    s
}

fn sound_section(scene: &Scene, e: &Ensemble) -> String {
    let mut s = String::from(
        "\n## Sound speeds\n\nv_p = sqrt((K + 4/3 mu) / rho*), v_s = sqrt(mu / rho*), rho* = phi \
         rho_grain (mu the five-mode average, as in K/mu), m/s; mean ± standard error over the \
         seeds.\n\n| p | v_p aff | v_p rel | v_s aff | v_s rel |\n|---|---|---|---|---|\n",
    );
    let p: Vec<f64> = e.named(scene, "p").iter().map(|x| x.mean).collect();
    let cols = ["v_p_aff", "v_p_rel", "v_s_aff", "v_s_rel"].map(|c| e.named(scene, c));
    for (k, q) in p.iter().enumerate() {
        let _ = writeln!(
            s,
            "| {q:.3e} | {} | {} | {} | {} |",
            pm(cols[0][k], 1),
            pm(cols[1][k], 1),
            pm(cols[2][k], 1),
            pm(cols[3][k], 1)
        );
    }
    s += "\nFitted exponents b of v ~ p^b (least squares in log-log over the pressures); EMT \
          (K, mu ~ p^(1/3)) gives b = 1/6 = 0.167, and the experiments the paper cites rise \
          faster than EMT (moduli faster than p^(1/3)):\n\n";
    for (name, c) in ["v_p affine", "v_p relaxed", "v_s affine", "v_s relaxed"]
        .iter()
        .zip(&cols)
    {
        let v: Vec<f64> = c.iter().map(|x| x.mean).collect();
        match exponent(&p, &v) {
            Some(b) => {
                let _ = writeln!(s, "- {name}: b = {b:.3} ({:+.3} from 1/6)", b - 1.0 / 6.0);
            }
            None => {
                let _ = writeln!(s, "- {name}: fewer than two pressures, no fit");
            }
        }
    }
    s
}

/// K/mu relaxed of a row.
fn kmu_rel(r: &PressureRow) -> f64 {
    let [_, l] = moduli_of(&r.moduli);
    l[0] / mu_iso(l[1], l[2])
}

fn verdict_section(scene: &Scene, e: &Ensemble) -> String {
    let m = &scene.material;
    let mut s = format!(
        "\n## Verdicts against the paper, in standard errors\n\nOver {} seed(s) {:?}: mean ± \
         standard error of the mean, and how many standard errors (SE) the mean lies from the \
         paper's value.{}\n\n| p | K/mu relaxed (paper 1.05 ± 0.1) | vs 1.05 | in 0.95-1.15 | K aff / mEMT | vs 1 | mu aff / mEMT | vs 1 | Z | Eq. 2 | vs Eq. 2 |\n|---|---|---|---|---|---|---|---|---|---|---|\n",
        e.seeds.len(),
        e.seeds,
        if e.seeds.len() < 2 {
            " With one seed there is no standard error: run `paper --seeds K`."
        } else {
            ""
        }
    );
    let p = e.by_pressure(|r| r.moduli.pressure);
    let kmu = e.by_pressure(kmu_rel);
    let ratio = |which: usize| {
        e.by_pressure(move |r| {
            let mm = &r.moduli;
            let [a, _] = moduli_of(mm);
            let (mk, mu) = emt(m, 1.0, mm.phi, mm.z, mm.pressure);
            if which == 0 {
                a[0] / mk
            } else {
                mu_iso(a[1], a[2]) / mu
            }
        })
    };
    let (rk, rmu) = (ratio(0), ratio(1));
    let z = e.by_pressure(|r| r.moduli.z);
    for k in 0..p.len() {
        let eq2 = z_eq2(p[k].mean);
        let inside = (kmu[k].mean - 1.05).abs() <= 0.1;
        let _ = writeln!(
            s,
            "| {:.3e} | {} | {} | {} | {} | {} | {} | {} | {} | {eq2:.3} | {} |",
            p[k].mean,
            pm(kmu[k], 3),
            apart(kmu[k], 1.05),
            if inside { "yes" } else { "no" },
            pm(rk[k], 4),
            apart(rk[k], 1.0),
            pm(rmu[k], 4),
            apart(rmu[k], 1.0),
            pm(z[k], 3),
            apart(z[k], eq2)
        );
    }
    s += "\nmEMT: the EMT of the paper's Eq. 1 with the measured Z and phi of each packing \
          (affine = EMT is the paper's statement that EMT is the affine approximation).\n";
    s += &alpha_verdict(scene, e);
    s
}

/// K independent of alpha: K(smallest alpha) / K(alpha = 1), relaxed, per seed.
fn alpha_verdict(scene: &Scene, e: &Ensemble) -> String {
    let al = &e.first().alpha;
    let lo = al
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.alpha.total_cmp(&b.1.alpha));
    let one = al.iter().position(|a| a.alpha == 1.0);
    let (Some((lo, low)), Some(one)) = (lo, one) else {
        return "\nK independent of alpha: the alpha scan lacks alpha = 1, no verdict.\n".into();
    };
    let k = |a: &AlphaRow| moduli_of(&a.moduli)[1][0];
    let r = stat(
        &e.runs
            .iter()
            .map(|r| k(&r.alpha[lo]) / k(&r.alpha[one]))
            .collect::<Vec<_>>(),
    );
    format!(
        "\n**K independent of alpha** (the paper) at {:e} Pa: K(alpha = {}) / K(alpha = 1), \
         relaxed, {}: {} from 1.\n",
        scene.study.alpha_pressure,
        low.alpha,
        pm(r, 4),
        apart(r, 1.0)
    )
}

fn experiment_section(scene: &Scene, e: &Ensemble, x: &Experiment) -> String {
    let mut s = format!(
        "\n## Laboratory data\n\n`{}`. Per quantity, the simulation (mean over the seeds) \
         interpolated at each measured pressure linearly in (log p, log value), and the \
         geometric mean of simulated / measured with the rms of log10 of that ratio; measured \
         pressures outside the simulated range are not compared.\n\n| quantity | simulated | \
         points compared | outside | simulated / measured | rms log10 |\n|---|---|---|---|---|---|\n",
        x.file.display()
    );
    let p: Vec<f64> = e.named(scene, "p").iter().map(|v| v.mean).collect();
    for q in Lab::ALL {
        let lab = x.points(q);
        if lab.is_empty() {
            continue;
        }
        for (stage, col) in [("relaxed", "rel"), ("affine", "aff")] {
            let name = match q {
                Lab::K => format!("k_{col}"),
                Lab::Mu => format!("mu_{col}"),
                Lab::Vp => format!("v_p_{col}"),
                Lab::Vs => format!("v_s_{col}"),
            };
            let sim: Vec<(f64, f64)> = if q == Lab::Mu {
                let ps = e.named(scene, &format!("mu_ps_{col}"));
                let b = e.named(scene, &format!("mu_b_{col}"));
                p.iter()
                    .zip(ps.iter().zip(&b))
                    .map(|(p, (a, b))| (*p, mu_iso(a.mean, b.mean)))
                    .collect()
            } else {
                p.iter()
                    .copied()
                    .zip(e.named(scene, &name).iter().map(|v| v.mean))
                    .collect()
            };
            match distance(&sim, &lab) {
                Some(d) => {
                    let _ = writeln!(
                        s,
                        "| {} | {stage} | {} | {} | {:.3} | {:.3} |",
                        q.column(),
                        d.compared,
                        d.outside,
                        d.ratio,
                        d.rms_log10
                    );
                }
                None => {
                    let _ = writeln!(
                        s,
                        "| {} | {stage} | 0 | {} | no measured pressure inside the simulated range | |",
                        q.column(),
                        lab.len()
                    );
                }
            }
        }
    }
    s
}

fn size_section(e: &Ensemble) -> String {
    if e.sizes.is_empty() {
        return String::new();
    }
    let mut s = String::from(
        "\n## Finite size\n\nK/mu relaxed and Z per number of grains N and pressure (mean ± \
         standard error over the seeds; `finite_size.csv`).\n\n| N | p target | K/mu relaxed | Z | Z no rattlers |\n|---|---|---|---|---|\n",
    );
    for r in &e.sizes {
        for k in 0..r.p.len() {
            let _ = writeln!(
                s,
                "| {} | {:.1e} | {} | {} | {} |",
                r.n,
                r.p[k],
                pm(r.k_over_mu[k], 3),
                pm(r.z[k], 3),
                pm(r.z_nr[k], 3)
            );
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exponent_of_a_power_law() {
        let p = [1e5, 1e6, 1e7];
        let v: Vec<f64> = p.iter().map(|q: &f64| 3.0 * q.powf(1.0 / 6.0)).collect();
        assert!((exponent(&p, &v).unwrap() - 1.0 / 6.0).abs() < 1e-12);
        assert_eq!(exponent(&p[..1], &v[..1]), None);
    }

    #[test]
    fn standard_errors_apart() {
        let s = Stat {
            mean: 1.2,
            sem: 0.05,
            n: 3,
        };
        assert_eq!(apart(s, 1.05), "+3.0 SE");
        assert_eq!(pm(s, 2), "1.20 ± 0.05");
    }
}
