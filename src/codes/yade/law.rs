//! The law hooke in YADE: `FrictMat` + `Ip2_FrictMat_FrictMat_FrictPhys` +
//! `Law2_ScGeom_FrictPhys_CundallStrack` (F_n = kn delta, shearForce rotated with the contact and
//! then -= ks times the shear increment, capped at tan(frictionAngle) F_n). kn and ks of every
//! interaction are set through each grain's material: the Ip2 forms kn = 2 E1 r1 E2 r2 /
//! (E1 r1 + E2 r2) and ks = kn nu for equal Poisson ratios, so a grain of radius r gets
//! E = KN / r and nu = ALPHA KT / KN, and every contact, whatever its radii, gets kn = KN and
//! ks = ALPHA KT (to rounding), from its first step (no contact is rescaled afterwards). The
//! fixed procedure of `moduli_body.py` is kept; the Mindlin-only pieces are swapped here.

use super::input::py;
use anyhow::bail;

/// The law's part of the header, for hooke (replacing the Hertz-Mindlin lines).
const HEADER: &str = "\
# The law hooke (linear springs, N/m; G and nu enter no force, the density sets the masses):
#   F_n = KN delta                          Ip2_FrictMat_FrictMat_FrictPhys + Law2_ScGeom_FrictPhys_
#                                           CundallStrack: F_n = kn delta, kn = KN (see below)
#   k_t = ALPHA KT                          ks = ALPHA KT: the grain of radius r has FrictMat
#                                           young = KN / r, poisson = ALPHA KT / KN
#   dF_t = -k_t v_t dt (incremental)        CundallStrack (shearForce rotated with the contact,
#                                           then -= ks shearIncrement)
#   |F_t| <= mu F_n                         tan(frictionAngle) = mu; ALPHA KT = 0: frictionAngle = 0
#   no contact damping                      (FrictPhys has none)
";

/// Swap every `(from, to)` in `s`, each `from` found exactly once.
fn swap(s: &mut String, pairs: &[(&str, String)]) -> anyhow::Result<()> {
    for (from, to) in pairs {
        if s.matches(from).count() != 1 {
            bail!("yade input: the procedure has no single {from:?} to adapt to the law hooke");
        }
        *s = s.replacen(from, to, 1);
    }
    Ok(())
}

/// Turn the Hertz-Mindlin script `s` into the hooke one with stiffnesses `kn`, `kt` (N/m).
pub(crate) fn hooke_script(s: &mut String, kn: f64, kt: f64) -> anyhow::Result<()> {
    let law_start =
        "# The law (standard notation, equal materials: E* = G/(1-nu), G* = G/(2(2-nu)),";
    let law_end = "# Ig2_Sphere_Sphere_ScGeom(avoidGranularRatcheting=False)";
    let (Some(a), Some(b)) = (s.find(law_start), s.find(law_end)) else {
        bail!("yade input: the header has no law section to adapt to the law hooke");
    };
    s.replace_range(a..b, HEADER);
    let params = format!(
        "KN = {kn}  # normal stiffness kn, N/m
KT = {kt}  # tangential stiffness kt at alpha = 1, N/m
FRICTION_ANGLE = math.atan(FRICTION) if ALPHA * KT > 0.0 else 0.0  # FrictMat.frictionAngle, rad


def hooke_material(r):
    \"\"\"The FrictMat of a grain of radius r: its contacts get kn = KN and ks = ALPHA KT.\"\"\"
    nu = ALPHA * KT / KN if ALPHA * KT > 0.0 else 1.0
    return O.materials.append(
        FrictMat(young=KN / r, poisson=nu, frictionAngle=FRICTION_ANGLE, density=DENSITY)
    )
",
        kn = py("KN", kn)?,
        kt = py("KT", kt)?,
    );
    swap(
        s,
        &[
            (
                "FRICTION_ANGLE = math.atan(FRICTION) if ALPHA > 0.0 else 0.0  # FrictMat.frictionAngle, rad\n",
                params,
            ),
            (
                "SCALE_KSO = ALPHA != 1.0 and FRICTION_ANGLE > 0.0",
                "SCALE_KSO = False  # hooke: kn and ks come from the grains' materials".into(),
            ),
            (
                "r, material=mat)",
                "r, material=hooke_material(r))".into(),
            ),
            (
                "[Ip2_FrictMat_FrictMat_MindlinPhys()],",
                "[Ip2_FrictMat_FrictMat_FrictPhys()],".into(),
            ),
            (
                "[Law2_ScGeom_MindlinPhys_Mindlin()],",
                "[Law2_ScGeom_FrictPhys_CundallStrack()],".into(),
            ),
            (
                "1 if i.phys.isSliding else 0",
                "1 if i.phys.shearForce.norm() >= (1.0 - 1e-12) * i.phys.tangensOfFrictionAngle \
                 * i.phys.normalForce.norm() > 0.0 else 0"
                    .into(),
            ),
        ],
    )
}
