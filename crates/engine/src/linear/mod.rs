//! Exact linear-response moduli of a static packing: the full 6x6 affine and relaxed stiffness
//! from the Hessian over grain translations and rotations (see [`assemble`]) and one sparse
//! Cholesky solve for the non-affine field of each unit strain (see [`solve`]).
//!
//! Voigt order xx, yy, zz, yz, xz, xy with tensor shear strain: dsigma_V = C eps_V where
//! eps_V = (e_xx, e_yy, e_zz, e_yz, e_xz, e_xy), so C_66 = 2 mu. Compression positive; the stress is
//! the symmetric Love-Weber stress of `crossdem moduli`, with its geometric terms (branch vectors
//! and volume change with the strain, pre-stress), so these are the limits e -> 0, tol -> 0 of the
//! dynamical tests.

pub mod assemble;
pub mod order;
pub mod pcg;
pub mod plane;
pub mod solve;

use crate::measure;
use crate::physics::ContactLaw;
use crate::system::{Contacts, System};
use crate::EngineError;
use assemble::{active, contacts, number_dofs, stress_change, voigt_strain, voigt_stress};
use nalgebra::Matrix3;
use std::time::Instant;

/// A 6x6 stiffness in Voigt order (xx, yy, zz, yz, xz, xy), tensor shear strain, Pa.
pub type Voigt6 = [[f64; 6]; 6];

/// The exact stiffness of a packing and how it was obtained.
#[derive(Debug, Clone)]
pub struct Stiffness {
    /// Affine (grains follow the strain, no spin) stiffness, Pa.
    pub affine: Voigt6,
    /// Relaxed (force and torque balance restored at fixed cell) stiffness, Pa.
    pub relaxed: Voigt6,
    /// Largest relative residual of the solve.
    pub residual: f64,
    /// Unknowns in the solve.
    pub unknowns: usize,
    /// Nonzeros of the lower triangle of the Hessian.
    pub nnz: usize,
    /// Contacts in the reference state.
    pub contacts: usize,
    /// Rattlers (left out of the solve).
    pub rattlers: usize,
    /// Contacts touching a rattler.
    pub rattler_contacts: usize,
    /// Grains whose translation was pinned (one per rigid cluster).
    pub pinned: usize,
    /// Rotation directions no contact resists (held at zero).
    pub free_rotations: usize,
    /// How the equations were solved.
    pub method: solve::Method,
    /// Entries of the Cholesky factor (0 for conjugate gradients and for the 2D solve, which does
    /// not count them).
    pub factor_entries: usize,
    /// Refinement steps (Cholesky) or iterations (conjugate gradients) of the solve.
    pub refinements: usize,
    /// Seconds to assemble and factorize (Cholesky) or assemble and iterate (CG).
    pub factor_s: f64,
    /// Seconds for everything.
    pub wall_s: f64,
}

/// The symmetric stress change (Pa) of a 6x6 stiffness for a strain tensor (tensor strain).
pub fn apply(c: &Voigt6, eps: &Matrix3<f64>) -> Matrix3<f64> {
    let e = [
        eps[(0, 0)],
        eps[(1, 1)],
        eps[(2, 2)],
        0.5 * (eps[(1, 2)] + eps[(2, 1)]),
        0.5 * (eps[(0, 2)] + eps[(2, 0)]),
        0.5 * (eps[(0, 1)] + eps[(1, 0)]),
    ];
    let s: [f64; 6] = std::array::from_fn(|a| (0..6).map(|b| c[a][b] * e[b]).sum());
    Matrix3::new(s[0], s[5], s[4], s[5], s[1], s[3], s[4], s[3], s[2])
}

/// Isotropic bulk modulus K = sum_ab C_aabb / 9, Pa.
pub fn bulk(c: &Voigt6) -> f64 {
    (0..3)
        .flat_map(|a| (0..3).map(move |b| c[a][b]))
        .sum::<f64>()
        / 9.0
}

/// Isotropic (orientation-averaged) shear modulus G = (C_ijij - 3 K) / 10, Pa; with tensor shear
/// strain C_ijij = C_11 + C_22 + C_33 + C_44 + C_55 + C_66.
pub fn shear(c: &Voigt6) -> f64 {
    ((0..6).map(|a| c[a][a]).sum::<f64>() - 3.0 * bulk(c)) / 10.0
}

/// The exact stiffness of a state whose forces are current (tangential springs taken at zero
/// force, no sliding); a 2D state's by [`plane::stiffness_2d`].
pub fn stiffness<L: ContactLaw>(sys: &System, c: &Contacts<L>) -> Result<Stiffness, EngineError> {
    if sys.dim == 2 {
        return plane::stiffness_2d(sys, c);
    }
    let t0 = Instant::now();
    let cs = contacts(sys, c);
    let dofs = number_dofs(sys.len(), &cs, L::FRICTIONAL);
    let layout = order::layout(&sys.cell, &sys.pos);
    let ordering = solve::Ordering::auto(&dofs, &layout);
    let sol = solve::solve_ordered(&cs, &dofs, solve::Method::auto(&dofs), ordering)?;
    let sigma = measure::stress_tensor(sys, c);
    let volume = sys.cell.volume();
    let zero = vec![0.0; dofs.len];
    let column = |k: usize, relaxed: bool| {
        let q = if relaxed { &sol.q[k] } else { &zero };
        voigt_stress(&stress_change(
            &cs,
            &dofs,
            q,
            &voigt_strain(k),
            &sigma,
            volume,
            relaxed,
        ))
    };
    let mut affine = [[0.0; 6]; 6];
    let mut relaxed = [[0.0; 6]; 6];
    for k in 0..6 {
        let (a, r) = (column(k, false), column(k, true));
        for row in 0..6 {
            affine[row][k] = a[row];
            relaxed[row][k] = r[row];
        }
    }
    Ok(Stiffness {
        affine,
        relaxed,
        residual: sol.residual,
        unknowns: dofs.len,
        nnz: sol.nnz,
        contacts: cs.len(),
        rattlers: dofs.rattler.iter().filter(|r| **r).count(),
        rattler_contacts: cs.iter().filter(|c| !active(c, &dofs)).count(),
        pinned: dofs.pinned.len(),
        free_rotations: dofs.free_rotations,
        method: sol.method,
        refinements: sol.refinements,
        factor_entries: sol.factor_entries,
        factor_s: sol.factor_s,
        wall_s: t0.elapsed().as_secs_f64(),
    })
}
