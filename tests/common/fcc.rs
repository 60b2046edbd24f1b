//! The lattice-sum oracle: the stress and the first-order affine stress change of a crystal (the
//! FCC packing of `crossdem fcc`), summed over every touching pair from the Hertz-Mindlin law,
//! independent of the engine. Compression positive: the strain `eps` maps x to (I - eps) x.
//!
//! sigma = (1/V) sum F_n |d| n(x)n with F_n = 4/3 E* sqrt(R*) delta^1.5, and
//! dsigma = sigma tr(eps) + (1/V) sum |d| { k_n |d| (n.eps.n) n(x)n
//!          + F_n [(n.eps.n) n(x)n - (eps n)(x)n - n(x)(eps n)] + k_t |d| (eps n - (n.eps.n) n)(x)n }
//! with k_n = 2 E* sqrt(R* delta), k_t = kt_coef sqrt(R* delta) (kt_coef = alpha 8 G*): the
//! normal spring, the turn of the normal and the change of branch vector (geometric terms), the
//! tangential spring, and the change of volume.

use crossdem::compare::ModuliSet;
use crossdem::io::Packing;
use crossdem::material::Material;
use nalgebra::{Matrix3, Vector3};

/// One touching pair of the crystal.
struct Pair {
    /// Unit normal from i to j.
    n: Vector3<f64>,
    /// Centre distance |d|, m.
    dist: f64,
    /// Normal force, N.
    f_n: f64,
    /// Normal stiffness, N/m.
    k_n: f64,
    /// Tangential stiffness, N/m.
    k_t: f64,
}

/// Every touching pair of a packing (minimum image), with its force and stiffnesses.
pub struct LatticeSum {
    pairs: Vec<Pair>,
    volume: f64,
}

impl LatticeSum {
    /// The pairs of `p` under the law with effective modulus `e_star` and tangential coefficient
    /// `kt_coef` (k_t = kt_coef sqrt(R* delta)).
    pub fn new(p: &Packing, e_star: f64, kt_coef: f64) -> LatticeSum {
        let mut pairs = Vec::new();
        for i in 0..p.len() {
            for j in i + 1..p.len() {
                let d = p.cell.min_image(&(p.pos[j] - p.pos[i]));
                let dist = d.norm();
                let (ri, rj) = (p.radius[i], p.radius[j]);
                let delta = ri + rj - dist;
                if delta <= 0.0 {
                    continue;
                }
                let a = (ri * rj / (ri + rj) * delta).sqrt();
                pairs.push(Pair {
                    n: d / dist,
                    dist,
                    f_n: 4.0 / 3.0 * e_star * a * delta,
                    k_n: 2.0 * e_star * a,
                    k_t: kt_coef * a,
                });
            }
        }
        LatticeSum {
            pairs,
            volume: p.cell.volume(),
        }
    }

    /// The pairs of `p` with grains of material `m` at tangential stiffness ratio `alpha`.
    pub fn of(p: &Packing, m: &Material, alpha: f64) -> LatticeSum {
        LatticeSum::new(p, m.e_star(), alpha * 8.0 * m.g_star())
    }

    /// Number of touching pairs.
    pub fn contacts(&self) -> usize {
        self.pairs.len()
    }

    /// The Love-Weber stress, Pa.
    pub fn stress(&self) -> Matrix3<f64> {
        let s: Matrix3<f64> = self
            .pairs
            .iter()
            .map(|c| c.n * c.n.transpose() * (c.f_n * c.dist))
            .sum();
        s / self.volume
    }

    /// The first-order stress change under strain `eps` (not symmetrized), Pa.
    pub fn affine_dstress(&self, eps: &Matrix3<f64>) -> Matrix3<f64> {
        let mut ds = Matrix3::zeros();
        for c in &self.pairs {
            let (n, d) = (c.n, c.dist);
            let en = eps * n;
            let nen = n.dot(&en);
            let nn = n * n.transpose();
            ds += (nn * (c.k_n * d * nen)
                + (nn * nen - en * n.transpose() - n * en.transpose()) * c.f_n
                + (en - n * nen) * n.transpose() * (c.k_t * d))
                * d;
        }
        self.stress() * eps.trace() + ds / self.volume
    }

    /// The affine moduli from the symmetrized stress changes of the three tests at strain `e`.
    pub fn affine_moduli(&self, e: f64) -> ModuliSet {
        let t = |eps: Matrix3<f64>| -> [[f64; 3]; 3] {
            let s = self.affine_dstress(&eps);
            let s = (s + s.transpose()) * 0.5;
            std::array::from_fn(|i| std::array::from_fn(|j| s[(i, j)]))
        };
        let uni = t(Matrix3::from_diagonal(&Vector3::new(e, 0.0, 0.0)));
        let ps = t(Matrix3::new(0.0, e, 0.0, e, 0.0, 0.0, 0.0, 0.0, 0.0));
        let bi = t(Matrix3::from_diagonal(&Vector3::new(-e, e, 0.0)));
        ModuliSet::from_dstress(Some(&uni), Some(&ps), Some(&bi), e)
    }
}
