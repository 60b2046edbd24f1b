//! The contact law in LIGGGHTS-PUBLIC 3.8 `pair_style gran`: Hertz-Mindlin as `model
//! hertz/stiffness` (kn = (4/3) Y*, kt = alpha 8 G*, both multiplied by sqrt(R* delta) by
//! LIGGGHTS), hooke as `model hooke/stiffness` (kn, kt = alpha kt in N/m, per type pair), both
//! with `tangential history` and viscous contact dampers that vanish at rest.

use super::emit::{num, ReferenceStats, DAMPING_RATIOS};
use crate::physics::Law;
use crate::spec::TestSpec;

/// The header's description of the law and the dampers.
pub(crate) fn law_doc(spec: &TestSpec, st: &ReferenceStats) -> String {
    let m = &spec.material;
    let (zn, zt) = (num(DAMPING_RATIOS[0]), num(DAMPING_RATIOS[1]));
    let (rd, me) = (st.mean_rdelta, st.mean_meff);
    let Law::Hooke { kn, kt } = spec.law else {
        let e_young = m.youngs();
        let y_star = e_young / (2.0 * (1.0 - m.poisson * m.poisson));
        let g_star = e_young / (4.0 * (2.0 - m.poisson) * (1.0 + m.poisson));
        return format!(
            r#"# The law of Makse, Gland, Johnson & Schwartz, PRL 83, 5070 (1999), in SI units:
#   grains of shear modulus G and Poisson ratio nu (the paper's glass: G = 29 GPa, nu = 0.2);
#   E = 2 G (1 + nu) = {e_young:.6e} Pa.
#   normal: F_n = (4/3) Y* sqrt(R* delta) delta, Y* = E / (2 (1 - nu^2)) = G / (1 - nu)
#     = {y_star:.6e} Pa (the paper's C_n = 4 G / (1 - nu) = 4 Y*), R* = R_i R_j / (R_i + R_j).
#     model hertz/stiffness computes kn sqrt(R* delta) delta from the per-type-pair kn,
#     so kn = (4/3) Y*.
#   tangential: stiffness k_t = alpha 8 G* sqrt(R* delta), G* = G / (2 (2 - nu)) =
#     E / (4 (2 - nu) (1 + nu)) = {g_star:.6e} Pa (the paper's C_t = 8 G / (2 - nu) = 16 G*).
#     hertz/stiffness computes kt sqrt(R* delta) from the per-type-pair kt, so kt = alpha 8 G*
#     realises any alpha (model hertz would fix alpha = 1; the Poisson ratio cannot move it
#     beyond [0.75, 1.125] because 3.8 keeps nu in [0, 0.5]). alpha = 0: kt = 0, friction 0.
#     tangential history keeps the TOTAL tangential displacement (shear += v_t dt, projected on
#     the tangent plane) and F_t = -k_t(delta now) shear; the paper's spring is incremental
#     (dF_t = -k_t dxi). From zero tangential force the two differ only at second order in the
#     strain.
#   Coulomb: |F_t| <= mu F_n, coefficientFriction mu (the cap uses F_n with its damping part).
#   damping: viscous contact dampers gamman, gammat at zeta_n = {zn}, zeta_t = {zt} of critical
#     for the mean reference contact (mean R* delta = {rd:.6e} m^2, mean m* = {me:.6e} kg).
#     LIGGGHTS applies gamman m* sqrt(R* delta) v_n; critical for the tangent normal stiffness
#     2 Y* sqrt(R* delta) is 2 sqrt(2 Y* sqrt(R* delta) m*) (tangential: kt sqrt(R* delta)).
#     Viscous forces vanish at rest: static states unchanged. The dampers are explicit and a
#     grain's spin feels the tangential dampers of all its contacts: zeta_t = 0.4 of critical
#     hardly settles at this time step, 0.5 not at all (normal: 2.0 blows up)."#
        );
    };
    format!(
        r#"# The law hooke (linear springs), in SI units; the grains' density sets their masses only.
#   normal: F_n = kn delta, kn = {kn:.6e} N/m: model hooke/stiffness with the per-type-pair kn.
#   tangential: k_t = alpha kt, alpha = {alpha}, kt = {kt:.6e} N/m: the per-type-pair kt is
#     alpha kt. tangential history keeps the TOTAL tangential displacement (shear += v_t dt,
#     projected on the tangent plane) and F_t = -k_t shear: with a constant k_t this is the
#     incremental spring (dF_t = -k_t dxi) of crossdem. alpha = 0: kt = 0, friction 0.
#   Coulomb: |F_t| <= mu F_n, coefficientFriction mu (the cap uses F_n with its damping part).
#   damping: viscous contact dampers gamman, gammat at zeta_n = {zn}, zeta_t = {zt} of critical
#     for the mean reference contact (mean m* = {me:.6e} kg). hooke/stiffness applies
#     gamman m* v_n; critical for kn is 2 sqrt(kn m*), so gamman = 2 zeta_n sqrt(kn / m*)
#     (tangential: kt). Viscous forces vanish at rest: static states unchanged."#,
        alpha = num(spec.alpha),
    )
}

/// The input's stiffness variables `kn`, `kt`.
pub(crate) fn stiffness(spec: &TestSpec) -> String {
    match spec.law {
        Law::HertzMindlin => "\
variable        E equal 2.0*${G}*(1.0+${nu})
variable        Ystar equal ${E}/(2.0*(1.0-${nu}*${nu}))
variable        Gstar equal ${E}/(4.0*(2.0-${nu})*(1.0+${nu}))
variable        kn equal 4.0/3.0*${Ystar}
variable        kt equal ${alpha}*8.0*${Gstar}
"
        .to_string(),
        Law::Hooke { kn, kt } => format!(
            "\
variable        kn equal {}
variable        kt equal ${{alpha}}*{}
",
            num(kn),
            num(kt)
        ),
    }
}

/// The input's damper variables `gamman`, `gammat` (critical fractions of the mean contact).
pub(crate) fn dampers(spec: &TestSpec) -> &'static str {
    match spec.law {
        Law::HertzMindlin => {
            "\
variable        gamman equal 2.0*${zeta_n}*sqrt(2.0*${Ystar}/${meff_ref})/${rdelta_ref}^0.25
variable        gammat equal 2.0*${zeta_t}*sqrt(${kt}/${meff_ref})/${rdelta_ref}^0.25
"
        }
        Law::Hooke { .. } => {
            "\
variable        gamman equal 2.0*${zeta_n}*sqrt(${kn}/${meff_ref})
variable        gammat equal 2.0*${zeta_t}*sqrt(${kt}/${meff_ref})
"
        }
    }
}

/// The normal model of `pair_style gran`.
pub(crate) fn model(spec: &TestSpec) -> &'static str {
    match spec.law {
        Law::HertzMindlin => "hertz/stiffness",
        Law::Hooke { .. } => "hooke/stiffness",
    }
}
