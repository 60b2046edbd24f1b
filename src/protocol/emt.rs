//! Effective medium theory of the paper (Eq. 3) and the fit of Z(p) (Eq. 2's form).
//!
//! K = C_n / (12 pi) (phi Z)^(2/3) (6 pi p / C_n)^(1/3) and
//! mu = (C_n + (3/2) alpha C_t) / (20 pi) (phi Z)^(2/3) (6 pi p / C_n)^(1/3), so that
//! K / mu = (5/3) C_n / (C_n + (3/2) alpha C_t), 5/3 (2 - nu)/(5 - 4 nu) = 0.714 at alpha = 1.

use crate::material::Material;

/// EMT bulk and shear moduli (Pa) at pressure `p` (Pa), packing fraction `phi`, coordination `z`
/// and tangential multiplier `alpha`.
pub fn emt(m: &Material, alpha: f64, phi: f64, z: f64, p: f64) -> (f64, f64) {
    let (cn, ct) = (m.c_n(), m.c_t());
    let common = (phi * z).powf(2.0 / 3.0) * (6.0 * std::f64::consts::PI * p / cn).cbrt();
    let k = cn / (12.0 * std::f64::consts::PI) * common;
    let mu = (cn + 1.5 * alpha * ct) / (20.0 * std::f64::consts::PI) * common;
    (k, mu)
}

/// EMT of a 2D packing of Hertz-Mindlin disks (moduli in N/m at the mean in-plane stress `p`,
/// N/m): the affine response of an isotropic network of Z contacts per disk of radius `r`,
/// K = Z phi k_n / (2 pi), mu = Z phi (k_n + alpha k_t) / (4 pi), prestress left out, with
/// k_n = 2 E* sqrt(R* delta) at the overlap delta that carries the mean contact force
/// f = 2 pi r p / (Z phi) (R* = r/2) and k_t / k_n = C_t / C_n. So K/mu = 2 C_n / (C_n + alpha C_t),
/// 2 (2 - nu) / (4 - 3 nu) at alpha = 1. On a triangular crystal (Z = 6, phi = pi / (2 sqrt 3))
/// it is the lattice sum sqrt(3)/2 k_n, sqrt(3)/4 (k_n + k_t) without the prestress terms.
pub fn emt_2d(m: &Material, alpha: f64, phi: f64, z: f64, p: f64, r: f64) -> (f64, f64) {
    let pi = std::f64::consts::PI;
    let (e_star, r_star) = (m.e_star(), 0.5 * r);
    let f = 2.0 * pi * r * p / (z * phi);
    let delta = (0.75 * f / (e_star * r_star.sqrt())).powf(2.0 / 3.0);
    let kn = 2.0 * e_star * (r_star * delta).sqrt();
    let kt = alpha * m.c_t() / m.c_n() * kn;
    (z * phi * kn / (2.0 * pi), z * phi * (kn + kt) / (4.0 * pi))
}

/// The paper's EMT: Z = 6 and phi = 0.64, independent of pressure.
pub fn emt_paper(m: &Material, alpha: f64, p: f64) -> (f64, f64) {
    emt(m, alpha, 0.64, 6.0, p)
}

/// The paper's Eq. 2 as printed: Z = 6 + (p / 0.06 MPa)^(1/3).
pub fn z_eq2(p: f64) -> f64 {
    6.0 + (p / 0.06e6).cbrt()
}

/// A fit Z - Z0 = (p / p0)^beta.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PowerFit {
    /// Z0.
    pub z0: f64,
    /// p0, Pa.
    pub p0: f64,
    /// beta.
    pub beta: f64,
    /// Root-mean-square residual in Z.
    pub rms: f64,
}

impl PowerFit {
    /// The fitted Z at pressure `p`.
    pub fn z(&self, p: f64) -> f64 {
        self.z0 + (p / self.p0).powf(self.beta)
    }
}

/// Least squares in Z of Z - Z0 = (p/p0)^beta: for each Z0 on a fine grid below min Z, a straight
/// line in log-log; the Z0 with the smallest residual wins. None with fewer than 3 points.
pub fn fit_z(p: &[f64], z: &[f64]) -> Option<PowerFit> {
    if p.len() < 3 || p.len() != z.len() {
        return None;
    }
    let zmin = z.iter().cloned().fold(f64::INFINITY, f64::min);
    let mut best: Option<PowerFit> = None;
    for k in 1..=6000 {
        let z0 = zmin - 6.0 * k as f64 / 6000.0;
        let xs: Vec<f64> = p.iter().map(|v| v.ln()).collect();
        let ys: Vec<f64> = z.iter().map(|v| (v - z0).ln()).collect();
        let n = xs.len() as f64;
        let (mx, my) = (xs.iter().sum::<f64>() / n, ys.iter().sum::<f64>() / n);
        let sxx: f64 = xs.iter().map(|x| (x - mx).powi(2)).sum();
        let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
        if sxx == 0.0 {
            return None;
        }
        let beta = sxy / sxx;
        if beta <= 0.0 {
            continue;
        }
        let p0 = (mx - my / beta).exp();
        let f = PowerFit {
            z0,
            p0,
            beta,
            rms: 0.0,
        };
        let rms = (p
            .iter()
            .zip(z)
            .map(|(pp, zz)| (f.z(*pp) - zz).powi(2))
            .sum::<f64>()
            / n)
            .sqrt();
        if best.is_none_or(|b| rms < b.rms) {
            best = Some(PowerFit { rms, ..f });
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn emt_ratio_is_the_papers() {
        let m = Material::default();
        let (k, mu) = emt_paper(&m, 1.0, 1e5);
        assert!((k / mu - 5.0 / 3.0 * 1.8 / 4.2).abs() < 1e-12);
        assert!((k / mu - 0.714).abs() < 1e-3);
    }

    #[test]
    fn fit_recovers_a_power_law() {
        let p = [1e5, 3e5, 1e6, 3e6, 1e7];
        let z: Vec<f64> = p.iter().map(|v| 6.1 + (v / 2e6_f64).powf(0.4)).collect();
        let f = fit_z(&p, &z).unwrap();
        assert!(
            (f.z0 - 6.1).abs() < 2e-3 && (f.beta - 0.4).abs() < 0.01,
            "{f:?}"
        );
        assert!((f.p0 / 2e6 - 1.0).abs() < 0.05, "{f:?}");
    }
}
