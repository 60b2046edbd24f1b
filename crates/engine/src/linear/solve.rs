//! The constrained solve H q = f(eps) for the six unit strains over the unknowns left after
//! removing the null space: sparse Cholesky (faer; the unknowns in approximate-minimum-degree
//! order, or by geometric nested dissection over the grains, [`super::order`], which fills the
//! factor far less at N = 10^4 and beyond) followed by iterative refinement against the
//! matrix-free generalized force, or block-Jacobi preconditioned conjugate gradients (see
//! [`super::pcg`]), which is much faster with friction (6 unknowns per grain fill a Cholesky
//! factor heavily while the frictional network is well conditioned).

use super::assemble::{generalized_force, hessian_lower, voigt_strain, Contact, Dofs};
use crate::EngineError;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::perm::PermRef;
use faer::prelude::Reborrow;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, LltRef, SymbolicCholesky, SymmetricOrdering,
};
use faer::sparse::SparseColMat;
use faer::{get_global_parallelism, Conj, Mat, MatMut, Side};
use nalgebra::{Matrix3, Vector3};

/// How the linear system is solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Sparse Cholesky with iterative refinement (direct; best for the 3N frictionless system).
    Cholesky,
    /// Block-Jacobi preconditioned conjugate gradients to a relative residual of 1e-12.
    Pcg,
}

impl Method {
    /// Conjugate gradients when rotations are unknowns (friction), Cholesky otherwise: near
    /// isostaticity the frictionless system is too ill-conditioned for CG.
    pub fn auto(dofs: &Dofs) -> Method {
        if dofs.rot.iter().any(|r| r.is_some()) {
            Method::Pcg
        } else {
            Method::Cholesky
        }
    }
}

/// How the Cholesky factor orders the unknowns (conjugate gradients ignore it).
#[derive(Debug, Clone, Copy)]
pub enum Ordering<'a> {
    /// faer's approximate minimum degree over the unknowns.
    Amd,
    /// Nested dissection over the grains at these positions (one per grain, coordinates on a
    /// common scale: see [`super::order::layout`]).
    Dissection(&'a [Vector3<f64>]),
}

/// Unknowns from which [`Ordering::auto`] orders by nested dissection.
pub const DISSECTION_MIN: usize = 20_000;

impl<'a> Ordering<'a> {
    /// Nested dissection over `layout` for systems of [`DISSECTION_MIN`] unknowns or more,
    /// minimum degree below (where its factor is small and its bits are the established ones).
    pub fn auto(dofs: &Dofs, layout: &'a [Vector3<f64>]) -> Ordering<'a> {
        if dofs.len >= DISSECTION_MIN {
            Ordering::Dissection(layout)
        } else {
            Ordering::Amd
        }
    }
}

/// Relative residual conjugate gradients stop at.
const PCG_TOL: f64 = 1e-12;

/// The non-affine fields of the six unit strains and how well they solve the equations.
#[derive(Debug, Clone)]
pub struct Solution {
    /// Unknowns per Voigt strain component (xx, yy, zz, yz, xz, xy).
    pub q: [Vec<f64>; 6],
    /// Largest relative residual over the six: |f(eps) - H q| / |f(eps)|, with |f(eps)| no smaller
    /// than the root sum square of the per-contact affine force changes (so a strain that loads no
    /// grain, as in a crystal, is measured on the contact scale).
    pub residual: f64,
    /// The method used.
    pub method: Method,
    /// Refinement steps (Cholesky) or iterations (conjugate gradients) taken.
    pub refinements: usize,
    /// Entries of the assembled lower triangle (Cholesky: nonzeros after summing duplicates; CG:
    /// the per-contact entries as assembled, duplicates counted).
    pub nnz: usize,
    /// Entries of the Cholesky factor (0 for CG).
    pub factor_entries: usize,
    /// Seconds to assemble and factorize (Cholesky) or to assemble and iterate (CG).
    pub factor_s: f64,
}

/// The scale of the affine load of strain `eps`: root sum square of the per-contact force changes.
fn load_scale(cs: &[Contact], eps: &Matrix3<f64>) -> f64 {
    cs.iter()
        .map(|c| {
            let a = -(eps * c.d);
            (c.k_normal * a + c.tangent_projector() * a * c.k_t).norm_squared()
        })
        .sum::<f64>()
        .sqrt()
}

/// The Euclidean norm of a vector of unknowns.
pub(super) fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// The largest residual norm relative to its right-hand side's scale (a zero scale counts 0).
pub(super) fn worst_scaled(r: &[Vec<f64>], scale: &[f64]) -> f64 {
    r.iter()
        .zip(scale)
        .map(|(r, s)| if *s > 0.0 { norm(r) / s } else { 0.0 })
        .fold(0.0, f64::max)
}

/// Solve for the non-affine response to the six unit strains (Cholesky in minimum-degree order).
pub fn solve(cs: &[Contact], dofs: &Dofs, method: Method) -> Result<Solution, EngineError> {
    solve_ordered(cs, dofs, method, Ordering::Amd)
}

/// A sparse Cholesky factor L L^T of H (its symbolic structure and values).
pub(crate) struct Factor {
    symbolic: SymbolicCholesky<usize>,
    values: Vec<f64>,
}

impl Factor {
    /// Factor the lower triangle `h` with the unknowns in `ordering`.
    fn new(
        h: &SparseColMat<usize, f64>,
        cs: &[Contact],
        dofs: &Dofs,
        ordering: Ordering,
    ) -> Result<Factor, EngineError> {
        Factor::try_new(h, cs, dofs, ordering)?.map_err(|e| {
            EngineError::Solve(format!(
                "the stiffness matrix is not positive definite after removing rattlers, free \
                 rotations and global translation ({e:?}): the packing has a floppy mode or is \
                 not in equilibrium"
            ))
        })
    }

    /// As [`Factor::new`], with a matrix that is not positive definite as the inner error.
    pub(crate) fn try_new(
        h: &SparseColMat<usize, f64>,
        cs: &[Contact],
        dofs: &Dofs,
        ordering: Ordering,
    ) -> Result<Result<Factor, faer::linalg::cholesky::llt::factor::LltError>, EngineError> {
        let n = h.nrows();
        let (fwd, inv) = match ordering {
            Ordering::Amd => (Vec::new(), Vec::new()),
            Ordering::Dissection(pos) => {
                let fwd = super::order::nested_dissection(pos, cs, dofs);
                let mut inv = vec![0usize; n];
                for (new, &old) in fwd.iter().enumerate() {
                    inv[old] = new;
                }
                (fwd, inv)
            }
        };
        let ord = match ordering {
            Ordering::Amd => SymmetricOrdering::Amd,
            Ordering::Dissection(_) => {
                SymmetricOrdering::Custom(PermRef::new_checked(&fwd, &inv, n))
            }
        };
        let symbolic =
            factorize_symbolic_cholesky(h.symbolic(), Side::Lower, ord, Default::default())
                .map_err(|e| {
                    EngineError::Solve(format!("cannot order the stiffness matrix: {e:?}"))
                })?;
        let oom = || {
            EngineError::Solve(format!(
                "out of memory for the Cholesky factor of {n} unknowns ({} entries)",
                symbolic.len_val()
            ))
        };
        let mut values = Vec::new();
        values
            .try_reserve_exact(symbolic.len_val())
            .map_err(|_| oom())?;
        values.resize(symbolic.len_val(), 0.0);
        let par = get_global_parallelism();
        let mut mem = MemBuffer::try_new(
            symbolic.factorize_numeric_llt_scratch::<f64>(par, Default::default()),
        )
        .map_err(|_| oom())?;
        if let Err(e) = symbolic.factorize_numeric_llt(
            &mut values,
            h.rb(),
            Side::Lower,
            Default::default(),
            par,
            MemStack::new(&mut mem),
            Default::default(),
        ) {
            return Ok(Err(e));
        }
        Ok(Ok(Factor { symbolic, values }))
    }

    /// Overwrite `b` with H^-1 b.
    pub(crate) fn solve_in_place(&self, b: MatMut<'_, f64>) {
        let par = get_global_parallelism();
        let mut mem = MemBuffer::new(self.symbolic.solve_in_place_scratch::<f64>(b.ncols(), par));
        LltRef::new(&self.symbolic, &self.values).solve_in_place_with_conj(
            Conj::No,
            b,
            par,
            MemStack::new(&mut mem),
        );
    }

    /// Entries of the factor.
    fn len(&self) -> usize {
        self.values.len()
    }
}

/// Solve for the non-affine response to the six unit strains, the Cholesky factor's unknowns in
/// `ordering`.
pub fn solve_ordered(
    cs: &[Contact],
    dofs: &Dofs,
    method: Method,
    ordering: Ordering,
) -> Result<Solution, EngineError> {
    let t0 = std::time::Instant::now();
    let n = dofs.len;
    let eps: [Matrix3<f64>; 6] = std::array::from_fn(voigt_strain);
    let zero = vec![0.0; n];
    let rhs: Vec<Vec<f64>> = eps
        .iter()
        .map(|e| generalized_force(cs, dofs, &zero, e))
        .collect();
    let scale: Vec<f64> = eps
        .iter()
        .zip(&rhs)
        .map(|(e, r)| norm(r).max(load_scale(cs, e)))
        .collect();
    if n == 0 {
        return Ok(Solution {
            q: std::array::from_fn(|_| Vec::new()),
            residual: 0.0,
            method,
            refinements: 0,
            nnz: 0,
            factor_entries: 0,
            factor_s: t0.elapsed().as_secs_f64(),
        });
    }
    let trip = hessian_lower(cs, dofs);
    let residuals = |q: &[Vec<f64>; 6]| -> (Vec<Vec<f64>>, f64) {
        let r: Vec<Vec<f64>> = (0..6)
            .map(|k| generalized_force(cs, dofs, &q[k], &eps[k]))
            .collect();
        let worst = worst_scaled(&r, &scale);
        (r, worst)
    };
    if method == Method::Pcg {
        let sol = super::pcg::solve(n, &trip, &rhs, &scale, PCG_TOL, 20 * n + 1000)?;
        let (_, residual) = residuals(&sol.q);
        return Ok(Solution {
            q: sol.q,
            residual,
            method,
            refinements: sol.iterations,
            nnz: trip.len(),
            factor_entries: 0,
            factor_s: t0.elapsed().as_secs_f64(),
        });
    }
    let h = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &trip)
        .map_err(|e| EngineError::Solve(format!("cannot assemble the stiffness matrix: {e:?}")))?;
    let nnz = h.compute_nnz();
    drop(trip);
    let llt = Factor::new(&h, cs, dofs, ordering)?;
    drop(h);
    let factor_s = t0.elapsed().as_secs_f64();
    let mut b = Mat::<f64>::from_fn(n, 6, |i, k| rhs[k][i]);
    llt.solve_in_place(b.as_mut());
    let mut q: [Vec<f64>; 6] = std::array::from_fn(|k| (0..n).map(|i| b[(i, k)]).collect());
    let (mut r, mut residual) = residuals(&q);
    let mut refinements = 0;
    while residual > 1e-14 && refinements < 3 {
        let mut db = Mat::<f64>::from_fn(n, 6, |i, k| r[k][i]);
        llt.solve_in_place(db.as_mut());
        let trial: [Vec<f64>; 6] =
            std::array::from_fn(|k| (0..n).map(|i| q[k][i] + db[(i, k)]).collect());
        let (r2, res2) = residuals(&trial);
        refinements += 1;
        if res2 >= residual {
            break;
        }
        q = trial;
        r = r2;
        residual = res2;
    }
    Ok(Solution {
        q,
        residual,
        method,
        refinements,
        nnz,
        factor_entries: llt.len(),
        factor_s,
    })
}
