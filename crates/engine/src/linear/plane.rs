//! The exact linear response of a 2D packing (`crate::plane`): the 3D unknowns restricted to the
//! plane's motions, the x and y translations and (with friction) the spin about z. With every
//! branch vector in the plane the Hessian has no term coupling these to z or to the spins about
//! x and y, so the restriction is exact for in-plane strains; it also leaves out the z block,
//! which the compressive pre-stress alone makes negative. Rattlers keep fewer than 3 contacts
//! without friction (d + 1), fewer than 2 with. The stiffness is reported in the 3D Voigt layout
//! with only its in-plane entries (xx, yy, xy) set, N/m.

use super::assemble::{
    active, contacts, generalized_force, hessian_lower, number_dofs_keeping, stress_change,
    voigt_strain, voigt_stress, Dofs,
};
use super::solve::{norm, worst_scaled, Method};
use super::{Stiffness, Voigt6};
use crate::measure;
use crate::physics::ContactLaw;
use crate::system::{Contacts, System};
use crate::EngineError;
use faer::linalg::solvers::Solve;
use faer::sparse::{SparseColMat, Triplet};
use faer::{Mat, Side};
use std::time::Instant;

/// The Voigt components of the plane (xx, yy, xy).
pub const PLANE_VOIGT: [usize; 3] = [0, 1, 5];

/// 2D bulk modulus K = (C_xxxx + C_xxyy + C_yyxx + C_yyyy) / 4 (dsigma_xx + dsigma_yy = 2 K tr eps).
pub fn bulk_2d(c: &Voigt6) -> f64 {
    (c[0][0] + c[0][1] + c[1][0] + c[1][1]) / 4.0
}

/// 2D orientation-averaged shear modulus, the mean of pure shear at 0 and 45 degrees:
/// (C_11 + C_22 - C_12 - C_21) / 8 + C_66 / 4 (tensor shear strain, C_66 = 2 mu).
pub fn shear_2d(c: &Voigt6) -> f64 {
    (c[0][0] + c[1][1] - c[0][1] - c[1][0]) / 8.0 + c[5][5] / 4.0
}

/// For each 3D unknown, its index among the plane's unknowns (x, y translations; z spin).
fn plane_index(dofs: &Dofs) -> (Vec<Option<usize>>, usize) {
    let mut map = vec![None; dofs.len];
    let mut n = 0;
    let mut keep = |k: usize| {
        map[k] = Some(n);
        n += 1;
    };
    for g in 0..dofs.trans.len() {
        if let Some(t) = dofs.trans[g] {
            keep(t);
            keep(t + 1);
        }
        if let Some(r) = dofs.rot[g] {
            keep(r + 2);
        }
    }
    (map, n)
}

/// The root sum square of the contacts' affine force changes under `eps`: the scale a residual
/// is measured on when the strain loads no grain (a crystal).
fn affine_load(cs: &[super::assemble::Contact], eps: &nalgebra::Matrix3<f64>) -> f64 {
    let each = |c: &super::assemble::Contact| {
        let a = -(eps * c.d);
        (c.k_normal * a + c.tangent_projector() * a * c.k_t).norm_squared()
    };
    cs.iter().map(each).sum::<f64>().sqrt()
}

/// The exact stiffness of a 2D state whose forces are current, by sparse Cholesky over the
/// plane's unknowns with up to three steps of iterative refinement.
pub fn stiffness_2d<L: ContactLaw>(
    sys: &System,
    c: &Contacts<L>,
) -> Result<Stiffness, EngineError> {
    let t0 = Instant::now();
    let cs = contacts(sys, c);
    let min = if L::FRICTIONAL { 2 } else { 3 };
    let dofs = number_dofs_keeping(sys.len(), &cs, L::FRICTIONAL, min);
    let (map, n) = plane_index(&dofs);
    let trip: Vec<Triplet<usize, usize, f64>> = hessian_lower(&cs, &dofs)
        .into_iter()
        .filter_map(|t| match (map[t.row], map[t.col]) {
            (Some(r), Some(c)) => Some(Triplet::new(r.max(c), r.min(c), t.val)),
            _ => None,
        })
        .collect();
    let reduce = |full: &[f64]| -> Vec<f64> {
        let mut out = vec![0.0; n];
        for (k, m) in map.iter().enumerate() {
            if let Some(m) = m {
                out[*m] = full[k];
            }
        }
        out
    };
    let expand =
        |q: &[f64]| -> Vec<f64> { map.iter().map(|m| m.map(|m| q[m]).unwrap_or(0.0)).collect() };
    let eps: Vec<_> = PLANE_VOIGT.iter().map(|&k| voigt_strain(k)).collect();
    let zero = vec![0.0; dofs.len];
    let rhs: Vec<Vec<f64>> = eps
        .iter()
        .map(|e| reduce(&generalized_force(&cs, &dofs, &zero, e)))
        .collect();
    let scale: Vec<f64> = rhs
        .iter()
        .zip(&eps)
        .map(|(r, e)| norm(r).max(affine_load(&cs, e)))
        .collect();
    let mut q: Vec<Vec<f64>> = vec![vec![0.0; n]; 3];
    let (mut nnz, mut refinements, mut residual) = (0, 0, 0.0);
    if n > 0 {
        let h = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &trip).map_err(|e| {
            EngineError::Solve(format!("cannot assemble the 2D stiffness matrix: {e:?}"))
        })?;
        nnz = h.compute_nnz();
        let llt = h.sp_cholesky(Side::Lower).map_err(|e| {
            EngineError::Solve(format!(
                "the 2D stiffness matrix is not positive definite after removing rattlers and \
                 global translation ({e:?}): the packing has a floppy mode or is not in \
                 equilibrium"
            ))
        })?;
        let residuals = |q: &[Vec<f64>]| -> (Vec<Vec<f64>>, f64) {
            let r: Vec<Vec<f64>> = (0..3)
                .map(|k| reduce(&generalized_force(&cs, &dofs, &expand(&q[k]), &eps[k])))
                .collect();
            let worst = worst_scaled(&r, &scale);
            (r, worst)
        };
        let mut r = rhs.clone();
        residual = f64::INFINITY;
        while refinements < 4 {
            let mut b = Mat::<f64>::from_fn(n, 3, |i, k| r[k][i]);
            llt.solve_in_place(b.as_mut());
            let trial: Vec<Vec<f64>> = (0..3)
                .map(|k| (0..n).map(|i| q[k][i] + b[(i, k)]).collect())
                .collect();
            let (r2, res2) = residuals(&trial);
            refinements += 1;
            if res2 >= residual {
                break;
            }
            (q, r, residual) = (trial, r2, res2);
            if residual <= 1e-14 {
                break;
            }
        }
        refinements -= 1;
    }
    let factor_s = t0.elapsed().as_secs_f64();
    let sigma = measure::stress_tensor(sys, c);
    let area = crate::plane::area(&sys.cell);
    let mut affine = [[0.0; 6]; 6];
    let mut relaxed = [[0.0; 6]; 6];
    for (k, &col) in PLANE_VOIGT.iter().enumerate() {
        let change = |q: &[f64], rel: bool| {
            voigt_stress(&stress_change(&cs, &dofs, q, &eps[k], &sigma, area, rel))
        };
        let (a, r) = (change(&zero, false), change(&expand(&q[k]), true));
        for row in PLANE_VOIGT {
            affine[row][col] = a[row];
            relaxed[row][col] = r[row];
        }
    }
    Ok(Stiffness {
        affine,
        relaxed,
        residual,
        unknowns: n,
        nnz,
        factor_entries: 0,
        contacts: cs.len(),
        rattlers: dofs.rattler.iter().filter(|r| **r).count(),
        rattler_contacts: cs.iter().filter(|c| !active(c, &dofs)).count(),
        pinned: dofs.pinned.len(),
        free_rotations: 0,
        method: Method::Cholesky,
        refinements,
        factor_s,
        wall_s: t0.elapsed().as_secs_f64(),
    })
}
