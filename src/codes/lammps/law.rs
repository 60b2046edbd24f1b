//! The contact law in LAMMPS `pair_style granular`, and its comments in the inputs.
//! Hertz-Mindlin: `hertz/material E 0 nu` with `tangential mindlin/force alpha 8 G* 0 mu`.
//! hooke: `hooke kn 0` with `tangential linear_history alpha kt 0 mu` (F_t = -k_t xi, xi the
//! stored tangential displacement, projected on the tangent plane with its magnitude kept and
//! rescaled at the Coulomb cap: with a constant k_t this is crossdem's incremental spring).
//! Without tangential force (alpha = 0 or friction = 0) `linear_nohistory 0 0`; no damping.

use super::input::{frictionless, num};
use crate::physics::Law;
use crate::spec::TestSpec;

/// The `pair_style` and `pair_coeff` lines of the law (see the module comment).
pub fn pair_lines(spec: &TestSpec) -> String {
    let m = &spec.material;
    let tangential = if frictionless(spec) {
        "tangential linear_nohistory 0 0".to_string()
    } else {
        match spec.law {
            Law::HertzMindlin => format!(
                "tangential mindlin/force {} 0 {}",
                num(spec.alpha * 8.0 * m.g_star()),
                num(spec.friction)
            ),
            Law::Hooke { kt, .. } => format!(
                "tangential linear_history {} 0 {}",
                num(spec.alpha * kt),
                num(spec.friction)
            ),
        }
    };
    let normal = match spec.law {
        Law::HertzMindlin => format!("hertz/material {} 0 {}", num(m.youngs()), num(m.poisson)),
        Law::Hooke { kn, .. } => format!("hooke {} 0", num(kn)),
    };
    format!(
        "\
pair_style      granular
pair_coeff      * * {normal} &
                {tangential} &
                damping viscoelastic
"
    )
}

/// The comment above the law in `setup.lmp`.
pub(crate) fn setup_doc(spec: &TestSpec) -> &'static str {
    match spec.law {
        Law::HertzMindlin => {
            "\
# hertz/material E eta_n0 nu: F_n = (4/3) E_eff sqrt(R* delta) delta with
# E_eff = E / (2 (1 - nu^2)) = E*. Tangential law: see the header of in.moduli.
# No contact damping: eta_n0 = 0 and x_gamma,t = 0."
        }
        Law::Hooke { .. } => {
            "\
# hooke k_n eta_n0: F_n = k_n delta (k_n in N/m). Tangential law: see the header of in.moduli.
# No contact damping: eta_n0 = 0 and x_gamma,t = 0."
        }
    }
}

/// The driver's comment on the normal law.
pub(crate) fn normal_doc(spec: &TestSpec) -> String {
    let m = &spec.material;
    match spec.law {
        Law::HertzMindlin => format!(
            "\
# Normal: F_n = (4/3) E* sqrt(R*) delta^(3/2), E* = G / (1 - nu) = {estar} Pa: hertz/material
#   with E = 2 G (1 + nu) = {e} Pa and nu (LAMMPS forms E / (2 (1 - nu^2)) = E*).",
            estar = num(m.e_star()),
            e = num(m.youngs()),
        ),
        Law::Hooke { kn, .. } => format!(
            "\
# Normal: F_n = k_n delta, k_n = {} N/m: hooke k_n 0 (the law hooke; G and nu enter no
#   force, the density sets the masses).",
            num(kn)
        ),
    }
}

/// The driver's comment on the tangential law.
pub(crate) fn tangential_doc(spec: &TestSpec) -> String {
    let m = &spec.material;
    if frictionless(spec) {
        return format!(
            "# Tangential: none (alpha = {}, friction = {}): tangential linear_nohistory 0 0.",
            num(spec.alpha),
            num(spec.friction)
        );
    }
    match spec.law {
        Law::HertzMindlin => format!(
            "\
# Tangential: k_t = alpha 8 G* sqrt(R* delta), G* = G / (2 (2 - nu)), alpha = {}:
#   tangential mindlin/force k_t x_gamma,t mu with numeric k_t = alpha 8 G*
#   = {} Pa (LAMMPS multiplies it by a = sqrt(R* delta)). mindlin/force stores
#   the elastic tangential force and adds -k_t a v_t dt each step: incremental, as the paper.
#   Coulomb: mu = {}.",
            num(spec.alpha),
            num(spec.alpha * 8.0 * m.g_star()),
            num(spec.friction)
        ),
        Law::Hooke { kt, .. } => format!(
            "\
# Tangential: k_t = alpha kt, alpha = {}, kt = {} N/m: tangential linear_history
#   {} 0 mu. linear_history stores the tangential displacement xi (projected on the new
#   tangent plane, magnitude kept) and F_t = -k_t xi; with a constant k_t that is the
#   incremental spring dF_t = -k_t v_t dt of crossdem. Coulomb: mu = {}.",
            num(spec.alpha),
            num(kt),
            num(spec.alpha * kt),
            num(spec.friction)
        ),
    }
}

/// What sets the stiffest contact, for the driver's time-step comment.
pub(crate) fn stiffest_doc(spec: &TestSpec) -> &'static str {
    match spec.law {
        Law::HertzMindlin => "alpha 8 G* a",
        Law::Hooke { .. } => "k_n and alpha k_t",
    }
}

/// LAMMPS's known law terms of one test (`law_term_affine`, `law_term_relaxed`, see
/// [`crate::compare::tolerance::KEY_LAW_AFFINE`]): pair granular takes the contact-point velocity
/// with the full radii, v_t = v_j - v_i - (r_i w_i + r_j w_j) x n, where the paper's lever arms
/// are r - delta/2. A spin w then moves the contact point by (delta/2) w dt per grain more than in
/// crossdem: relative to the tangential displacement the spin gives, an error delta / (r_i +
/// r_j), in the tangential forces the law loads through k_t. `overlap` is that ratio weighted
/// with k_t (`Survey::tangential_overlap_ratio`; 0 without tangential force). The tangential
/// forces are at most the whole stress change, so:
/// - affine: only pure shear spins the grains (LAMMPS's frame turns with R, and the grains with
///   it, so the spin's displacement w x n (r_i + r_j) exceeds the branch vector's w x n |d| by
///   w x n delta, a tangential displacement e delta against the shear's e |d|): `overlap`;
///   uniaxial and biaxial have R = I and no spin: 0;
/// - relaxed: the affine term carried over, plus `overlap` times the part of the response that
///   the relaxation (where the grains turn) changes, `unrelaxed` = |affine - relaxed| /
///   |relaxed| of the test's stress change.
pub fn contact_point_terms(overlap: f64, pure_shear: bool, unrelaxed: f64) -> (f64, f64) {
    let affine = if pure_shear { overlap } else { 0.0 };
    (affine, affine + overlap * unrelaxed)
}
