//! Measurements on a state: Love-Weber stress, contacts, coordination with and without rattlers,
//! packing fraction, force imbalance, kinetic and elastic energy. Sums run in a fixed order.
//!
//! Stress is compression positive: sigma = (1/V) sum_c f_c (x) d_c, with f_c the force on j from i
//! and d_c = x_j - x_i the branch vector (current positions, current volume).

pub mod stable_step;
pub mod survey;

pub use stable_step::frictionless_dt_crit;

use crate::physics::ContactLaw;
use crate::system::{Contacts, PairGeometry, System};
use nalgebra::Matrix3;

/// The full (not symmetrised) Love-Weber stress tensor, Pa (in 2D over the cell's area, N/m),
/// compression positive.
pub fn stress_tensor<L: ContactLaw>(sys: &System, c: &Contacts<L>) -> Matrix3<f64> {
    let mut s = Matrix3::zeros();
    let at = PairGeometry::new(sys);
    for (k, f) in c.pair_forces().enumerate() {
        if f.norm_squared() > 0.0 {
            s += (-f) * at.separation_of(k).transpose();
        }
    }
    if sys.dim == 2 {
        return s / crate::plane::area(&sys.cell);
    }
    s / sys.cell.volume()
}

/// Symmetric part of a tensor.
pub fn symmetric(m: &Matrix3<f64>) -> Matrix3<f64> {
    (m + m.transpose()) * 0.5
}

/// Largest magnitude of the antisymmetric part of a tensor.
pub fn antisymmetric_max(m: &Matrix3<f64>) -> f64 {
    let a = (m - m.transpose()) * 0.5;
    a.iter().fold(0.0f64, |x, v| x.max(v.abs()))
}

/// A tensor as rows.
pub fn rows(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]))
}

/// Touching pairs (i, j) in list order.
pub fn contact_pairs<L: ContactLaw>(sys: &System, c: &Contacts<L>) -> Vec<(usize, usize)> {
    sys.nl
        .pairs
        .iter()
        .zip(c.pair_forces())
        .filter(|(_, f)| f.norm_squared() > 0.0)
        .map(|(p, _)| (p.i as usize, p.j() as usize))
        .collect()
}

/// Rattlers: grains left with fewer than `min_contacts` contacts after iteratively removing such
/// grains and their contacts.
pub fn rattlers(n: usize, pairs: &[(usize, usize)], min_contacts: usize) -> Vec<bool> {
    let mut deg = vec![0usize; n];
    let mut nbrs: Vec<Vec<usize>> = vec![Vec::new(); n];
    for &(i, j) in pairs {
        deg[i] += 1;
        deg[j] += 1;
        nbrs[i].push(j);
        nbrs[j].push(i);
    }
    let mut removed = vec![false; n];
    let mut stack: Vec<usize> = (0..n).filter(|&i| deg[i] < min_contacts).collect();
    while let Some(i) = stack.pop() {
        if removed[i] {
            continue;
        }
        removed[i] = true;
        for &j in &nbrs[i] {
            if !removed[j] {
                deg[j] -= 1;
                if deg[j] < min_contacts {
                    stack.push(j);
                }
            }
        }
    }
    removed
}

/// Coordination numbers from a contact list: (Z, Z without rattlers, number of rattlers).
pub fn coordination(n: usize, pairs: &[(usize, usize)]) -> (f64, f64, usize) {
    coordination_in(n, pairs, 3)
}

/// [`coordination`] in `dim` dimensions: a rattler keeps fewer than dim + 1 contacts.
pub fn coordination_in(n: usize, pairs: &[(usize, usize)], dim: usize) -> (f64, f64, usize) {
    let rat = rattlers(n, pairs, dim + 1);
    let nr = rat.iter().filter(|r| **r).count();
    let kept = pairs.iter().filter(|(i, j)| !rat[*i] && !rat[*j]).count();
    let z = 2.0 * pairs.len() as f64 / n as f64;
    let z_nr = if n > nr {
        2.0 * kept as f64 / (n - nr) as f64
    } else {
        0.0
    };
    (z, z_nr, nr)
}

/// Mean magnitude of the per-pair contact force over touching pairs, N.
pub fn mean_contact_force<L: ContactLaw>(c: &Contacts<L>) -> f64 {
    let (mut s, mut k) = (0.0, 0usize);
    for f in c.pair_forces() {
        let m = f.norm();
        if m > 0.0 {
            s += m;
            k += 1;
        }
    }
    if k == 0 {
        0.0
    } else {
        s / k as f64
    }
}

/// Force-imbalance ratio: mean |net force| over grains / mean contact force (YADE's
/// `unbalancedForce`). With a frictional law the torque ratio mean |T| / (mean contact force x
/// mean radius) is folded in as a maximum. Infinity when nothing touches.
pub fn imbalance<L: ContactLaw>(sys: &System, c: &Contacts<L>) -> f64 {
    let fc = mean_contact_force(c);
    if fc == 0.0 {
        return f64::INFINITY;
    }
    let n = sys.len() as f64;
    let fnet: f64 = sys.force.iter().map(|f| f.norm()).sum::<f64>() / n;
    let mut r = fnet / fc;
    if L::FRICTIONAL {
        let rmean = sys.radius.iter().sum::<f64>() / n;
        let tnet: f64 = sys.torque.iter().map(|t| t.norm()).sum::<f64>() / n;
        r = r.max(tnet / (fc * rmean));
    }
    r
}

/// Translational plus rotational kinetic energy, J.
pub fn kinetic_energy(sys: &System, rotations: bool) -> f64 {
    let mut e = 0.0;
    for i in 0..sys.len() {
        e += 0.5 * sys.mass[i] * sys.vel[i].norm_squared();
        if rotations {
            e += 0.5 * sys.inertia[i] * sys.omega[i].norm_squared();
        }
    }
    e
}

/// Elastic energy of the normal springs, sum (2/5) F_n delta (Hertz), J; and the number of contacts.
pub fn normal_elastic_energy<L: ContactLaw>(sys: &System, c: &Contacts<L>) -> (f64, usize) {
    let (mut e, mut k) = (0.0, 0);
    for t in sys.touching(c) {
        let f_n = -c.pair_force(t.k).dot(&t.d) / t.dist;
        e += 0.4 * f_n * t.delta;
        k += 1;
    }
    (e, k)
}

/// Solid volume fraction (in 2D the disks' area fraction).
pub fn packing_fraction(sys: &System) -> f64 {
    if sys.dim == 2 {
        return crate::plane::disk_fraction(&sys.radius, &sys.cell);
    }
    sys.radius
        .iter()
        .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3))
        .sum::<f64>()
        / sys.cell.volume()
}

/// Mean overlap ratio delta / (r_i + r_j) over touching pairs.
pub fn mean_overlap_ratio<L: ContactLaw>(sys: &System, c: &Contacts<L>) -> f64 {
    let (mut s, mut k) = (0.0, 0usize);
    for t in sys.touching(c) {
        s += t.delta / (sys.radius[t.i] + sys.radius[t.j]);
        k += 1;
    }
    if k == 0 {
        0.0
    } else {
        s / k as f64
    }
}

/// A summary of a static state.
#[derive(Debug, Clone)]
pub struct Snapshot {
    /// Touching pairs.
    pub contacts: usize,
    /// 2 contacts / N.
    pub z: f64,
    /// Z without rattlers.
    pub z_no_rattlers: f64,
    /// Rattlers.
    pub rattlers: usize,
    /// Packing fraction.
    pub phi: f64,
    /// Full Love-Weber stress.
    pub stress: Matrix3<f64>,
    /// tr(sigma)/3 of the symmetric stress (2D: (sigma_xx + sigma_yy)/2, N/m).
    pub pressure: f64,
    /// Force-imbalance ratio.
    pub imbalance: f64,
}

/// Measure a state whose forces are current.
pub fn snapshot<L: ContactLaw>(sys: &System, c: &Contacts<L>) -> Snapshot {
    let pairs = contact_pairs(sys, c);
    let (z, z_nr, nr) = coordination_in(sys.len(), &pairs, sys.dim);
    let stress = stress_tensor(sys, c);
    Snapshot {
        contacts: pairs.len(),
        z,
        z_no_rattlers: z_nr,
        rattlers: nr,
        phi: packing_fraction(sys),
        pressure: crate::plane::mean_normal(&stress, sys.dim),
        stress,
        imbalance: imbalance(sys, c),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rattler_removal_cascades() {
        // grain 4 has 3 contacts; removing it leaves 3 with three contacts, and so on: a tetrahedron
        // (each grain 3 contacts) is all rattlers under the 4-contact rule.
        let pairs = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)];
        let r = rattlers(4, &pairs, 4);
        assert!(r.iter().all(|x| *x));
        let r3 = rattlers(4, &pairs, 3);
        assert!(r3.iter().all(|x| !*x));
        let (z, _, nr) = coordination(4, &pairs);
        assert_eq!((z, nr), (3.0, 4));
    }
}
