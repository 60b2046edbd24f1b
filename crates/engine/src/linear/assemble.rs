//! The linear elastic problem of a static packing: per-contact stiffness, the degrees of freedom
//! left after removing the null space, the Hessian over them and its coupling to strain, and the
//! first-order stress change of the Love-Weber stress.
//!
//! A contact (i, j) with branch d = x_j + h n - x_i, |d| = l, normal n, normal force F_n and
//! tangential spring k_t (zero force in the reference state) has, to first order in the grain
//! displacements u, rotations theta and strain eps (compression positive, F = I - eps):
//!
//! * branch change  Dd = -eps d + u_j - u_i,
//! * contact-point change  Dc = Dd + l_i n x theta_i + l_j n x theta_j (lever arms r - delta/2),
//! * force change on i  Df_i = K_n Dd + k_t P Dc, with K_n = k_n n n^T - (F_n / l) P, P = I - n n^T,
//! * torque change on grain g in {i, j}: l_g n x (k_t P Dc).
//!
//! These are the gradients of E = sum_c 1/2 Dd^T K_n Dd + 1/2 k_t |P Dc|^2, so the Hessian is
//! symmetric. Rotations enter as phi = r theta (length units) so all blocks have the scale of a
//! spring stiffness.

use crate::measure::rattlers;
use crate::physics::ContactLaw;
use crate::system::{Contacts, System, Touch};
use faer::sparse::Triplet;
use nalgebra::{Matrix3, SymmetricEigen, Vector3};

/// One touching pair of the reference state.
#[derive(Debug, Clone, Copy)]
pub struct Contact {
    /// First grain.
    pub i: usize,
    /// Second grain.
    pub j: usize,
    /// Branch vector x_j + h n - x_i, m.
    pub d: Vector3<f64>,
    /// Unit normal d / |d|.
    pub n: Vector3<f64>,
    /// Normal force magnitude, N (repulsive positive).
    pub f_n: f64,
    /// Normal and geometric stiffness K_n = k_n n n^T - (F_n / |d|) P, N/m.
    pub k_normal: Matrix3<f64>,
    /// Tangential spring k_t, N/m (0 for a frictionless law).
    pub k_t: f64,
    /// Lever arm of i over its radius, (r_i - delta/2) / r_i.
    pub arm_i: f64,
    /// Lever arm of j over its radius.
    pub arm_j: f64,
}

impl Contact {
    /// The projector onto the tangent plane.
    pub fn tangent_projector(&self) -> Matrix3<f64> {
        Matrix3::identity() - self.n * self.n.transpose()
    }
}

/// The touching pairs of a state whose forces are current, in neighbor-list order.
pub fn contacts<L: ContactLaw>(sys: &System, c: &Contacts<L>) -> Vec<Contact> {
    let mut out = Vec::new();
    for t in sys.touching(c) {
        let Touch {
            i,
            j,
            d,
            dist: l,
            delta,
            r_star,
            ..
        } = t;
        let n = t.normal();
        let (ri, rj) = (sys.radius[i], sys.radius[j]);
        let f_n = c.law.normal_force(delta, r_star);
        let k_n = c.law.normal_stiffness(delta, r_star);
        let proj = Matrix3::identity() - n * n.transpose();
        out.push(Contact {
            i,
            j,
            d,
            n,
            f_n,
            k_normal: n * n.transpose() * k_n - proj * (f_n / l),
            k_t: c.law.tangential_stiffness(delta, r_star),
            arm_i: (ri - 0.5 * delta) / ri,
            arm_j: (rj - 0.5 * delta) / rj,
        });
    }
    out
}

/// The strain tensor of unit Voigt component `k` (xx, yy, zz, yz, xz, xy; tensor shear strain,
/// both off-diagonal entries set).
pub fn voigt_strain(k: usize) -> Matrix3<f64> {
    let mut e = Matrix3::zeros();
    match k {
        0..=2 => e[(k, k)] = 1.0,
        3 => {
            e[(1, 2)] = 1.0;
            e[(2, 1)] = 1.0;
        }
        4 => {
            e[(0, 2)] = 1.0;
            e[(2, 0)] = 1.0;
        }
        _ => {
            e[(0, 1)] = 1.0;
            e[(1, 0)] = 1.0;
        }
    }
    e
}

/// The Voigt vector of the symmetric part of a tensor.
pub fn voigt_stress(s: &Matrix3<f64>) -> [f64; 6] {
    let m = |a: usize, b: usize| 0.5 * (s[(a, b)] + s[(b, a)]);
    [m(0, 0), m(1, 1), m(2, 2), m(1, 2), m(0, 2), m(0, 1)]
}

/// Which unknowns the solve has: per grain the first translation and rotation unknown (or none),
/// and the rotation directions that no contact resists.
#[derive(Debug, Clone)]
pub struct Dofs {
    /// First of three translation unknowns per grain; `None` for rattlers and pinned grains.
    pub trans: Vec<Option<usize>>,
    /// First of three rotation unknowns (phi = r theta) per grain; `None` without friction.
    pub rot: Vec<Option<usize>>,
    /// Per grain, a penalty matrix on its rotation block for the directions no contact resists.
    pub free_rotation: Vec<Option<Matrix3<f64>>>,
    /// Rattlers.
    pub rattler: Vec<bool>,
    /// Grains whose translation is fixed, one per rigid cluster (removes global translation).
    pub pinned: Vec<usize>,
    /// Rotation directions pinned because no contact resists them.
    pub free_rotations: usize,
    /// Total unknowns.
    pub len: usize,
}

/// Number the unknowns: remove rattlers (iteratively fewer than 4 contacts without friction,
/// fewer than 3 with), pin the translation of one grain in each connected cluster, drop
/// rotations without friction, and find rotation directions no contact resists.
///
/// With friction a sphere held by two contacts whose normals n_1, n_2 are not opposite can roll:
/// u along n_1 x n_2 with theta = (n_2 - n_1) / l leaves both contact points and both overlaps
/// unchanged, so the only stiffness of that mode is the geometric -(F_1 / l_1 + F_2 / l_2) < 0.
/// In a frictionless equilibrium such a grain carries no force (two forces balance only when
/// opposite), so it is a rattler, as are grains with fewer than 4 contacts without friction.
pub fn number_dofs(n: usize, cs: &[Contact], frictional: bool) -> Dofs {
    number_dofs_keeping(n, cs, frictional, if frictional { 3 } else { 4 })
}

/// [`number_dofs`] with rattlers the grains left with fewer than `min_contacts` contacts (3
/// without friction in 2D).
pub fn number_dofs_keeping(
    n: usize,
    cs: &[Contact],
    frictional: bool,
    min_contacts: usize,
) -> Dofs {
    let pairs: Vec<(usize, usize)> = cs.iter().map(|c| (c.i, c.j)).collect();
    let rattler = rattlers(n, &pairs, min_contacts);
    // clusters of non-rattlers by union-find
    let mut parent: Vec<usize> = (0..n).collect();
    fn root(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    for c in cs.iter().filter(|c| !rattler[c.i] && !rattler[c.j]) {
        let (a, b) = (root(&mut parent, c.i), root(&mut parent, c.j));
        if a != b {
            parent[a.max(b)] = a.min(b);
        }
    }
    let mut pinned = Vec::new();
    let mut trans = vec![None; n];
    let mut rot = vec![None; n];
    let mut len = 0;
    for g in 0..n {
        if rattler[g] {
            continue;
        }
        if root(&mut parent, g) == g {
            pinned.push(g);
        } else {
            trans[g] = Some(len);
            len += 3;
        }
        if frictional {
            rot[g] = Some(len);
            len += 3;
        }
    }
    // rotation block per grain: sum k_t arm^2 P; a null direction there is null for the whole
    // Hessian (every term coupling it vanishes), so a penalty on it only fixes it at zero.
    let mut free_rotation = vec![None; n];
    let mut free_rotations = 0;
    if frictional {
        let mut block = vec![Matrix3::zeros(); n];
        for c in cs.iter().filter(|c| !rattler[c.i] && !rattler[c.j]) {
            let p = c.tangent_projector();
            block[c.i] += p * (c.k_t * c.arm_i * c.arm_i);
            block[c.j] += p * (c.k_t * c.arm_j * c.arm_j);
        }
        for g in (0..n).filter(|g| !rattler[*g]) {
            let eig = SymmetricEigen::new(block[g]);
            let top = eig.eigenvalues.max();
            let mut pen = Matrix3::zeros();
            let mut any = false;
            for k in 0..3 {
                if eig.eigenvalues[k] <= 1e-9 * top {
                    let v = eig.eigenvectors.column(k);
                    pen += v * v.transpose() * top;
                    any = true;
                    free_rotations += 1;
                }
            }
            if any {
                free_rotation[g] = Some(pen);
            }
        }
    }
    Dofs {
        trans,
        rot,
        free_rotation,
        rattler,
        pinned,
        free_rotations,
        len,
    }
}

/// One grain's part in a contact: its translation and rotation unknowns and how they enter
/// Dd (translations only) and Dc.
struct Slot {
    trans: Option<usize>,
    rot: Option<usize>,
    /// -1 for i, +1 for j.
    sign: f64,
    /// Dc = ... + arm n x phi.
    arm: f64,
}

fn slots(c: &Contact, dofs: &Dofs) -> [Slot; 2] {
    [
        Slot {
            trans: dofs.trans[c.i],
            rot: dofs.rot[c.i],
            sign: -1.0,
            arm: c.arm_i,
        },
        Slot {
            trans: dofs.trans[c.j],
            rot: dofs.rot[c.j],
            sign: 1.0,
            arm: c.arm_j,
        },
    ]
}

/// The cross-product matrix [n]x with [n]x v = n x v.
fn cross_matrix(n: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -n.z, n.y, n.z, 0.0, -n.x, -n.y, n.x, 0.0)
}

/// Whether a contact is in the linear problem (neither grain a rattler).
pub fn active(c: &Contact, dofs: &Dofs) -> bool {
    !dofs.rattler[c.i] && !dofs.rattler[c.j]
}

/// The lower triangle of the Hessian as triplets (duplicates are summed by the caller).
pub fn hessian_lower(cs: &[Contact], dofs: &Dofs) -> Vec<Triplet<usize, usize, f64>> {
    let mut out = Vec::with_capacity(cs.len() * 90);
    let mut push = |r: usize, c: usize, m: &Matrix3<f64>| {
        for a in 0..3 {
            for b in 0..3 {
                let (row, col) = (r + a, c + b);
                if row >= col && m[(a, b)] != 0.0 {
                    out.push(Triplet::new(row, col, m[(a, b)]));
                }
            }
        }
    };
    for c in cs.iter().filter(|c| active(c, dofs)) {
        let kt_p = c.tangent_projector() * c.k_t;
        let nx = cross_matrix(&c.n);
        let s = slots(c, dofs);
        // the pieces of Dd and Dc per unknown block, as (first unknown, T, C) with Dd = T q,
        // Dc = C q
        let mut blocks: Vec<(usize, Matrix3<f64>, Matrix3<f64>)> = Vec::with_capacity(4);
        for sl in &s {
            if let Some(t) = sl.trans {
                let id = Matrix3::identity() * sl.sign;
                blocks.push((t, id, id));
            }
            if let Some(r) = sl.rot {
                blocks.push((r, Matrix3::zeros(), nx * sl.arm));
            }
        }
        for (ra, ta, ca) in &blocks {
            for (cb, tb, cb_m) in &blocks {
                if ra < cb {
                    continue;
                }
                let m = ta.transpose() * c.k_normal * tb + ca.transpose() * kt_p * cb_m;
                push(*ra, *cb, &m);
            }
        }
    }
    for (g, pen) in dofs.free_rotation.iter().enumerate() {
        if let (Some(p), Some(r)) = (pen, dofs.rot[g]) {
            push(r, r, p);
        }
    }
    out
}

/// The first-order changes of one contact for unknowns `q` (unknowns per `dofs`) and strain
/// `eps`: (Dd, Dc).
fn changes(
    c: &Contact,
    dofs: &Dofs,
    q: &[f64],
    eps: &Matrix3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let mut dd = -(eps * c.d);
    let mut dc = dd;
    for sl in &slots(c, dofs) {
        if let Some(t) = sl.trans {
            let u = Vector3::new(q[t], q[t + 1], q[t + 2]) * sl.sign;
            dd += u;
            dc += u;
        }
        if let Some(r) = sl.rot {
            let phi = Vector3::new(q[r], q[r + 1], q[r + 2]);
            dc += c.n.cross(&phi) * sl.arm;
        }
    }
    (dd, dc)
}

/// The generalized force (forces and torques over radius) on every unknown for unknowns `q` and
/// strain `eps`: zero at equilibrium. Matrix-free, so it also checks the assembled Hessian.
pub fn generalized_force(cs: &[Contact], dofs: &Dofs, q: &[f64], eps: &Matrix3<f64>) -> Vec<f64> {
    let mut f = vec![0.0; dofs.len];
    for c in cs.iter().filter(|c| active(c, dofs)) {
        let (dd, dc) = changes(c, dofs, q, eps);
        let ft = c.tangent_projector() * dc * c.k_t;
        let fi = c.k_normal * dd + ft;
        let arm = c.n.cross(&ft);
        for sl in &slots(c, dofs) {
            if let Some(t) = sl.trans {
                for a in 0..3 {
                    f[t + a] -= sl.sign * fi[a];
                }
            }
            if let Some(r) = sl.rot {
                for a in 0..3 {
                    f[r + a] += sl.arm * arm[a];
                }
            }
        }
    }
    for (g, pen) in dofs.free_rotation.iter().enumerate() {
        if let (Some(p), Some(r)) = (pen, dofs.rot[g]) {
            let phi = p * Vector3::new(q[r], q[r + 1], q[r + 2]);
            for a in 0..3 {
                f[r + a] -= phi[a];
            }
        }
    }
    f
}

/// The first-order change of the full Love-Weber stress (compression positive, current volume
/// and branch vectors) for unknowns `q` and strain `eps`. With `relaxed`, contacts of rattlers
/// are left out (a rattler relaxes until its contacts carry no force change); without it, every
/// contact counts and `q` should be zero (the affine change).
pub fn stress_change(
    cs: &[Contact],
    dofs: &Dofs,
    q: &[f64],
    eps: &Matrix3<f64>,
    sigma: &Matrix3<f64>,
    volume: f64,
    relaxed: bool,
) -> Matrix3<f64> {
    let mut s = Matrix3::zeros();
    for c in cs.iter().filter(|c| !relaxed || active(c, dofs)) {
        let (dd, dc) = changes(c, dofs, q, eps);
        let dfi = c.k_normal * dd + c.tangent_projector() * dc * c.k_t;
        let fi = -c.n * c.f_n;
        s -= dfi * c.d.transpose() + fi * dd.transpose();
    }
    s / volume + sigma * eps.trace()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Grain 2 (radius 1, arm 1) touching grains 0 and 1 along normals n_a, n_b from them,
    /// no normal force, k_n = 3, k_t = 2.
    fn two_contacts(n_a: Vector3<f64>, n_b: Vector3<f64>) -> Vec<Contact> {
        let contact = |i: usize, n: Vector3<f64>| Contact {
            i,
            j: 2,
            d: n * 2.0,
            n,
            f_n: 0.0,
            k_normal: n * n.transpose() * 3.0,
            k_t: 2.0,
            arm_i: 1.0,
            arm_j: 1.0,
        };
        vec![contact(0, n_a), contact(1, n_b)]
    }

    #[test]
    fn a_frictional_grain_on_two_contacts_rolls_freely_and_is_a_rattler() {
        let (n_a, n_b) = (Vector3::x(), Vector3::new(0.6, 0.8, 0.0));
        let cs = two_contacts(n_a, n_b);
        let dofs = number_dofs_keeping(3, &cs, true, 1);
        let (t, r) = (dofs.trans[2].unwrap(), dofs.rot[2].unwrap());
        let mut q = vec![0.0; dofs.len];
        let (u, phi) = (n_a.cross(&n_b), n_a - n_b);
        for k in 0..3 {
            q[t + k] = u[k];
            q[r + k] = phi[k];
        }
        let energy: f64 = hessian_lower(&cs, &dofs)
            .iter()
            .map(|e| e.val * q[e.row] * q[e.col] * if e.row == e.col { 1.0 } else { 2.0 })
            .sum();
        let scale = 3.0 * q.iter().map(|v| v * v).sum::<f64>();
        assert!(energy.abs() < 1e-12 * scale, "rolling costs {energy}");
        assert!(number_dofs(3, &cs, true).rattler[2]);
    }
}
