//! Newton's method for a frictionless packing at a target pressure: the unknowns are the grains'
//! translations and the isotropic cell strain, the equations force balance and p = P.
//!
//! Linearised about the current state (forces f0, pressure p0), translations u and an isotropic
//! strain e (compression positive, F = (1 - e) I) give forces f0 - H u + e g and pressure
//! p0 + b(u) + e a, with H the Hessian the exact solver assembles ([`crate::linear::assemble`]:
//! rattlers left out, one grain pinned per cluster), g its coupling to the unit isotropic strain, a
//! the affine pressure change and b the pressure change of a displacement. One sparse Cholesky
//! factor of H (in the exact solver's ordering) solves H u1 = f0 and H u2 = g; the step is
//! u = u1 + e u2 with e from the pressure equation. Where H is not positive definite (an indefinite
//! or singular Hessian: a contact about to open, a floppy mode) the factor is taken of H + s D, D
//! the diagonal of H, with the shift s raised tenfold from 1e-8 until it exists (up to the caller's
//! largest shift; beyond it the step is not taken and reported unfactored). Rattlers, outside H,
//! carry no force at a frictionless equilibrium: each steps along its net force clear of its
//! contacts, and the others balance without those contacts (a rattler stepping by its force over
//! its stiffness leaves a third of a Hertz overlap each step, and its neighbours that force: a
//! linear tail that stalled Newton near imbalance 1e-9 at N = 10^4). A backtracking
//! line search on the merit imbalance + |p / P - 1| keeps the step that lowers it (full, half,
//! quarter, ...); a step that lowers it at none of them is undone and reported, so the caller can
//! relax further by FIRE and try again.

use crate::linear::assemble::{
    contacts, generalized_force, hessian_lower, number_dofs, stress_change, Contact, Dofs,
};
use crate::linear::order;
use crate::linear::solve::{Factor, Ordering};
use crate::measure::{imbalance, stress_tensor};
use crate::physics::ContactLaw;
use crate::system::{Contacts, System};
use crate::EngineError;
use faer::sparse::{SparseColMat, Triplet};
use faer::Mat;
use nalgebra::{Matrix3, Vector3};

/// The merit a Newton step lowers: imbalance plus the relative pressure error.
pub fn merit<L: ContactLaw>(sys: &System, c: &Contacts<L>, target: f64) -> f64 {
    imbalance(sys, c) + (stress_tensor(sys, c).trace() / (3.0 * target) - 1.0).abs()
}

/// What one Newton step did.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct NewtonStep {
    /// Merit before the step.
    pub merit_before: f64,
    /// Merit after it (equal to `merit_before` when no step length lowered it).
    pub merit_after: f64,
    /// Step length taken (1 for the full step, 0 when the step was undone).
    pub length: f64,
    /// Shift of the diagonal that made the factor exist (0: none needed).
    pub shift: f64,
    /// Whether the factor existed within the largest shift allowed (else no step was taken).
    pub factored: bool,
    /// Unknown translations (three per grain that is neither a rattler nor pinned).
    pub unknowns: usize,
    /// Isotropic strain of the full step (compression positive).
    pub strain: f64,
}

/// Halvings of the step the line search tries after the full step.
const HALVINGS: u32 = 6;

/// One Newton step towards force balance at pressure `target` (Pa); forces must be current and
/// are on return. A frictionless law only (rotations are not unknowns).
pub fn newton_step<L: ContactLaw>(
    sys: &mut System,
    c: &mut Contacts<L>,
    target: f64,
    max_shift: f64,
) -> Result<NewtonStep, EngineError> {
    if L::FRICTIONAL {
        return Err(EngineError::Solve(
            "the Newton finish is for frictionless packings".into(),
        ));
    }
    let merit_before = merit(sys, c, target);
    let cs = contacts(sys, c);
    let dofs = number_dofs(sys.len(), &cs, false);
    let n = dofs.len;
    let mut f0 = vec![0.0; n];
    for (g, t) in dofs.trans.iter().enumerate() {
        if let Some(t) = *t {
            f0[t..t + 3].copy_from_slice(sys.force[g].as_slice());
        }
    }
    // the forces the unknowns must balance: those of the contacts the rattlers leave are gone
    let out = rattlers_out(sys, &cs, &dofs);
    let mut p_left = 0.0;
    for (ct, _) in cs.iter().zip(&out.opens).filter(|(_, o)| **o) {
        for (g, f) in [(ct.i, ct.n * ct.f_n), (ct.j, -(ct.n * ct.f_n))] {
            if let Some(t) = dofs.trans[g] {
                f0[t..t + 3]
                    .iter_mut()
                    .zip(f.iter())
                    .for_each(|(x, y)| *x += y);
            }
        }
        p_left += ct.f_n * ct.d.norm();
    }
    let iso = Matrix3::identity();
    let zero = vec![0.0; n];
    let g = generalized_force(&cs, &dofs, &zero, &iso);
    let layout = order::layout(&sys.cell, &sys.pos);
    let ordering = Ordering::auto(&dofs, &layout);
    let Some((u, shift)) = factor_and_solve((&cs, &dofs, ordering), [&f0, &g], max_shift)? else {
        return Ok(NewtonStep {
            merit_before,
            merit_after: merit_before,
            length: 0.0,
            shift: max_shift,
            factored: false,
            unknowns: n,
            strain: 0.0,
        });
    };
    let sigma = stress_tensor(sys, c);
    let volume = sys.cell.volume();
    let p_of = |q: &[f64], e: &Matrix3<f64>| {
        stress_change(&cs, &dofs, q, e, &sigma, volume, false).trace() / 3.0
    };
    let p0 = sigma.trace() / 3.0 - p_left / (3.0 * volume);
    let from_u1 = p_of(&u[0], &Matrix3::zeros());
    let per_strain = p_of(&u[1], &iso);
    let strain = if per_strain != 0.0 {
        (target - p0 - from_u1) / per_strain
    } else {
        0.0
    };
    let step: Vec<Vector3<f64>> = (0..sys.len())
        .map(|i| match dofs.trans[i] {
            Some(t) => Vector3::from_fn(|a, _| u[0][t + a] + strain * u[1][t + a]),
            None => out.step[i],
        })
        .collect();
    let (pos0, cell0) = (sys.pos.clone(), sys.cell);
    let mut length = 1.0;
    for _ in 0..=HALVINGS {
        for (x, (x0, d)) in sys.pos.iter_mut().zip(pos0.iter().zip(&step)) {
            *x = (x0 + d * length) * (1.0 - strain * length);
        }
        sys.cell = cell0;
        sys.cell.deform(&(iso * (1.0 - strain * length)))?;
        sys.compute_forces(c, 0.0, false);
        let merit_after = merit(sys, c, target);
        if merit_after < merit_before {
            return Ok(NewtonStep {
                merit_before,
                merit_after,
                length,
                shift,
                factored: true,
                unknowns: n,
                strain,
            });
        }
        length *= 0.5;
    }
    sys.pos = pos0;
    sys.cell = cell0;
    sys.compute_forces(c, 0.0, false);
    Ok(NewtonStep {
        merit_before,
        merit_after: merit_before,
        length: 0.0,
        shift,
        factored: true,
        unknowns: n,
        strain,
    })
}

/// How far past its farthest contact a rattler steps out: to a gap as wide as that overlap.
const RATTLER_CLEARANCE: f64 = 2.0;

/// A rattler steps out only where each of its contacts opens at least this fast along its force
/// (cosine of the angle between the force and the contact's outward normal), so the step is at
/// most `RATTLER_CLEARANCE` / `RATTLER_MIN_RATE` times its deepest overlap.
const RATTLER_MIN_RATE: f64 = 0.05;

/// The rattlers' steps and which contacts they leave.
struct RattlersOut {
    /// Each grain's step (zero but for rattlers).
    step: Vec<Vector3<f64>>,
    /// Per contact (in the order of the contacts): whether a rattler steps out of it.
    opens: Vec<bool>,
}

/// A frictionless static packing's rattlers carry no force, so each rattler steps along its net
/// force out of all its contacts (`RATTLER_CLEARANCE` times the length that opens the farthest,
/// to first order) and the others balance without those contacts; a rattler whose net force
/// would press it deeper into one of its contacts, or open one only at a grazing angle, steps
/// along that force over the summed normal stiffness of its contacts instead, and keeps them.
fn rattlers_out(sys: &System, cs: &[Contact], dofs: &Dofs) -> RattlersOut {
    let n = sys.len();
    let (mut open_at, mut stays, mut k_sum) = (vec![0.0_f64; n], vec![false; n], vec![0.0; n]);
    for ct in cs {
        let overlap = sys.radius[ct.i] + sys.radius[ct.j] - ct.d.norm();
        // moving i by v changes the overlap by +v.n, moving j by -v.n
        for (g, sign) in [(ct.i, 1.0), (ct.j, -1.0)] {
            if !dofs.rattler[g] {
                continue;
            }
            k_sum[g] += ct.n.dot(&(ct.k_normal * ct.n));
            let f = sys.force[g];
            let rate = sign * f.dot(&ct.n) / f.norm();
            if rate < -RATTLER_MIN_RATE {
                open_at[g] = open_at[g].max(overlap / -rate);
            } else {
                stays[g] = true;
            }
        }
    }
    let leaves = |g: usize| dofs.rattler[g] && !stays[g] && open_at[g] > 0.0;
    let step = (0..n)
        .map(|g| {
            if leaves(g) {
                sys.force[g].normalize() * (RATTLER_CLEARANCE * open_at[g])
            } else if dofs.rattler[g] && k_sum[g] > 0.0 {
                sys.force[g] / k_sum[g]
            } else {
                Vector3::zeros()
            }
        })
        .collect();
    let opens = cs.iter().map(|ct| leaves(ct.i) || leaves(ct.j)).collect();
    RattlersOut { step, opens }
}

/// The solutions for both right-hand sides and the shift that gave the factor.
type Solved = ([Vec<f64>; 2], f64);

/// Solve H x = b for both right-hand sides with one sparse Cholesky factor of H, the Hessian of
/// the contacts `cs` over the unknowns `dofs`, in `ordering` (the exact solver's: nested dissection
/// from [`crate::linear::solve::DISSECTION_MIN`] unknowns), shifting the diagonal by s D where the
/// factor does not exist; returns the solutions and the shift s, or `None` where no shift up to
/// `max_shift` (below 1) gives a factor.
fn factor_and_solve(
    (cs, dofs, ordering): (&[Contact], &Dofs, Ordering),
    rhs: [&[f64]; 2],
    max_shift: f64,
) -> Result<Option<Solved>, EngineError> {
    let n = dofs.len;
    let lower = hessian_lower(cs, dofs);
    if n == 0 {
        return Ok(Some(([Vec::new(), Vec::new()], 0.0)));
    }
    let mut diag = vec![0.0; n];
    for t in lower.iter().filter(|t| t.row == t.col) {
        diag[t.row] += t.val;
    }
    let mut shift = 0.0;
    loop {
        let mut trip = lower.clone();
        if shift > 0.0 {
            trip.extend((0..n).map(|i| Triplet::new(i, i, shift * diag[i].abs().max(1e-300))));
        }
        let h = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &trip).map_err(|e| {
            EngineError::Solve(format!("cannot assemble the stiffness matrix: {e:?}"))
        })?;
        if let Ok(llt) = Factor::try_new(&h, cs, dofs, ordering)? {
            let mut b = Mat::<f64>::from_fn(n, 2, |i, k| rhs[k][i]);
            llt.solve_in_place(b.as_mut());
            let x = std::array::from_fn(|k| (0..n).map(|i| b[(i, k)]).collect());
            return Ok(Some((x, shift)));
        }
        shift = if shift == 0.0 { 1e-8 } else { shift * 10.0 };
        if shift > max_shift && max_shift < 1.0 {
            return Ok(None);
        }
        if shift > 1.0 {
            return Err(EngineError::Solve(
                "the stiffness matrix has no Cholesky factor even shifted by its diagonal".into(),
            ));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lattice::fcc;
    use crate::material::Material;
    use crate::physics::Hertz;

    #[test]
    fn newton_balances_a_shaken_crystal_at_twice_its_pressure_quadratically() {
        let mut p = fcc(2, 1e-4, 1e-3);
        for (i, x) in p.pos.iter_mut().enumerate() {
            x.x += 2e-8 * (1.3 * i as f64).sin();
            x.y += 2e-8 * (0.7 * i as f64).cos();
        }
        let m = Material::default();
        let mut sys = System::from_packing(&p, &m, 1e-5);
        let mut c = Contacts::new(Hertz::from_material(&m));
        sys.compute_forces(&mut c, 0.0, false);
        let target = 2.0 * stress_tensor(&sys, &c).trace() / 3.0;
        // the rounding floor here is eps L / delta ~ 6e-13: go to 1e-11
        let mut merits = vec![merit(&sys, &c, target)];
        while *merits.last().unwrap() > 1e-11 {
            let s = newton_step(&mut sys, &mut c, target, 1.0).unwrap();
            assert_eq!((s.length, s.shift), (1.0, 0.0), "{s:?}");
            merits.push(s.merit_after);
            assert!(merits.len() < 8, "merits {merits:?}");
        }
        // quadratic: each merit below the previous one's square (on the scale of 1) times 10
        for w in merits.windows(2).skip(1) {
            assert!(
                w[1] < 10.0 * w[0] * w[0] || w[1] < 1e-13,
                "merits {merits:?}"
            );
        }
        let p_now = stress_tensor(&sys, &c).trace() / 3.0;
        assert!((p_now / target - 1.0).abs() < 1e-11);
        assert!(imbalance(&sys, &c) < 1e-11);
    }

    #[test]
    fn a_rattler_pressed_on_one_grain_steps_clear_and_newton_stays_quadratic() {
        // a small grain in an octahedral hole of the crystal, moved towards one neighbour until
        // it overlaps it as the crystal's own contacts overlap (one contact: a rattler); at a
        // frictionless equilibrium it carries no force. Stepping along its force over its
        // stiffness (2/3 of a Hertz overlap) would leave a third of the overlap each step, a
        // linear tail of ~14 steps to 1e-11
        let r = 1e-4;
        let mut p = fcc(2, r, 1e-3);
        for (i, x) in p.pos.iter_mut().enumerate() {
            x.y += 2e-8 * (0.7 * i as f64).cos();
        }
        let half_a = 2f64.sqrt() * r * (1.0 - 1e-3);
        let site = p.pos[0] + Vector3::new(half_a, 0.0, 0.0);
        let rho = 0.4 * r;
        let overlap = 2e-3 * r;
        p.pos
            .push(site + Vector3::new(half_a - r - rho + overlap, 0.0, 0.0));
        p.radius.push(rho);
        p.ids.push(p.ids.iter().max().unwrap() + 1);
        let m = Material::default();
        let mut sys = System::from_packing(&p, &m, 1e-5);
        let mut c = Contacts::new(Hertz::from_material(&m));
        sys.compute_forces(&mut c, 0.0, false);
        let rattler = sys.len() - 1;
        assert_eq!(
            sys.touching(&c)
                .filter(|t| t.j == rattler || t.i == rattler)
                .count(),
            1
        );
        let target = 1.5 * stress_tensor(&sys, &c).trace() / 3.0;
        let mut merits = vec![merit(&sys, &c, target)];
        while *merits.last().unwrap() > 1e-11 {
            let s = newton_step(&mut sys, &mut c, target, 1.0).unwrap();
            assert_eq!((s.length, s.shift), (1.0, 0.0), "{s:?}");
            merits.push(s.merit_after);
            assert!(merits.len() < 7, "merits {merits:?}");
        }
        assert_eq!(sys.force[rattler], Vector3::zeros(), "merits {merits:?}");
        // quadratic down to the rounding floor, eps L / delta ~ 1e-12 here
        for w in merits.windows(2).skip(1) {
            assert!(
                w[1] < 10.0 * w[0] * w[0] || w[1] < 1e-12,
                "merits {merits:?}"
            );
        }
    }
}
