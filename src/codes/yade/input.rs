//! The YADE input: a parameter block that maps every number to the paper's, then the fixed
//! procedure (`moduli_body.py`). Deterministic: no timestamps, no absolute paths.

use super::INPUT;
use crate::io::Packing;
use crate::physics::Law;
use crate::spec::TestSpec;
use anyhow::bail;
use std::fmt::Write as _;

/// The procedure shared by every packing (Python, run by `yade -x`).
const BODY: &str = include_str!("moduli_body.py");

/// The relaxation at fixed cell (velocities zeroed, every DOF freed, damped dynamics until the
/// imbalance ratio is below TOL or MAX_STEPS), at zero indent: the procedure's tests and the
/// benchmark's `affine_relax` both run it.
const RELAX: &str = include_str!("relax.py");

/// `text` with each line `<indent># <relax.py>` replaced by [`RELAX`] at that indent.
pub(crate) fn with_relax(text: &str) -> String {
    let mut out = String::with_capacity(text.len() + 2 * RELAX.len());
    for line in text.split_inclusive('\n') {
        match line.strip_suffix("# <relax.py>\n") {
            Some(indent) if indent.trim().is_empty() => {
                for l in RELAX.lines() {
                    out.push_str(indent);
                    out.push_str(l);
                    out.push('\n');
                }
            }
            _ => out.push_str(line),
        }
    }
    out
}

/// A float as a Python literal that reads back to the same bits.
pub(crate) fn py(name: &str, x: f64) -> anyhow::Result<String> {
    if !x.is_finite() {
        bail!("yade input: {name} = {x} is not a finite number");
    }
    Ok(format!("{x:?}"))
}

fn py_bool(b: bool) -> &'static str {
    if b {
        "True"
    } else {
        "False"
    }
}

/// The whole `moduli.py` for a packing (`name`: the file name of the packing crossdem read).
pub fn script(p: &Packing, name: &str, spec: &TestSpec) -> anyhow::Result<String> {
    let m = &spec.material;
    m.validate().map_err(anyhow::Error::msg)?;
    if spec.affine_steps == 0 {
        bail!("yade input: affine_steps must be >= 1");
    }
    let mut s = String::with_capacity(BODY.len() + 8192);
    let w = &mut s;
    let _ = writeln!(
        w,
        "# {INPUT}: the three small-strain tests of Makse, Gland, Johnson & Schwartz, PRL 83, 5070 (1999)
# (uniaxial, pure shear, biaxial; affine and relaxed) on one packing, in YADE.
# Written by `crossdem emit --code yade` for {name} ({n} grains); run it here with
#     yade -j1 -n -x {INPUT} > log.txt 2>&1
# SI units; strain and stress compression positive (YADE's own utils.getStress() is tension
# positive: this script builds the Love-Weber stress itself and records -getStress() beside it).
#
# The law (standard notation, equal materials: E* = G/(1-nu), G* = G/(2(2-nu)),
# R* = R1 R2/(R1+R2), delta = overlap), and where YADE realises it:
#   F_n = (4/3) E* sqrt(R*) delta^(3/2)     Ip2_FrictMat_FrictMat_MindlinPhys: kno = 4/3 E* sqrt(R*)
#                                           with E* = E/(2(1-nu^2)); Law2: F_n = kno delta^1.5
#   k_t = alpha 8 G* sqrt(R* delta)         Ip2: kso = 2 sqrt(4 R*) G/(2-nu) = 8 G* sqrt(R*);
#                                           Law2: ks = kso sqrt(delta) every step. alpha: kso of
#                                           every contact is multiplied by ALPHA when it forms
#   dF_t = -k_t v_t dt (incremental)        Law2_ScGeom_MindlinPhys_Mindlin (shearElastic rotated
#                                           with the contact, then -= ks v_t dt)
#   |F_t| <= mu F_n                         tan(frictionAngle) = mu; alpha = 0: frictionAngle = 0
#   no contact damping                      Ip2 betan = betas = 0 (defaults)
# Ig2_Sphere_Sphere_ScGeom(avoidGranularRatcheting=False) gives the textbook tangential increment
# (YADE's default True scales it by (R1+R2)/(R1+R2-delta)); its lever arm is r - delta/2.
#
# Protocol (identical to crossdem's own tests): the reference state is the positions exactly as
# given, velocities and spins zero, tangential springs at zero. Each test and sign starts from a
# fresh scene in that state, strains it affinely by F = I - sign eps over AFFINE_STEPS steps with
# every DOF blocked (grains move only with the cell's velocity field O.cell.velGrad, so the
# tangential springs load from v_rel dt), takes one more step at velGrad = 0 (the affine forces),
# then relaxes at fixed cell with NewtonIntegrator's local (Cundall) damping until the imbalance
# ratio is below TOL or MAX_STEPS.
import math

# ---- parameters ------------------------------------------------------------------------------
G = {g}  # grain shear modulus G, Pa (the paper's glass)
POISSON = {nu}  # grain Poisson ratio nu (FrictMat.poisson)
YOUNG = 2.0 * G * (1.0 + POISSON)  # FrictMat.young E = 2 G (1 + nu) = 69.6 GPa for the paper's glass
DENSITY = {rho}  # kg/m^3; static moduli do not depend on it
ALPHA = {alpha}  # the paper's alpha: k_t = alpha 8 G* sqrt(R* delta)
FRICTION = {mu}  # Coulomb coefficient mu
FRICTION_ANGLE = math.atan(FRICTION) if ALPHA > 0.0 else 0.0  # FrictMat.frictionAngle, rad
STRAIN = {e}  # strain amplitude e (tensor strain)
TOL = {tol}  # stop relaxing when the force-imbalance ratio is below this
MAX_STEPS = {max_steps}  # relaxation step budget per run
DT = {dt}  # time step, s: half the stable limit DT_CRIT of the stiffest contact
DT_CRIT = {dt_crit}  # s, from max sqrt(k/m) over contacts (normal, and rolling with alpha k_t)
SKIN = {skin}  # InsertionSortCollider.verletDist, m (neighbour skin: 0.1 r_max)
AFFINE_STEPS = {affine_steps}  # steps over which the affine strain is applied
AVOID_GRANULAR_RATCHETING = {ratchet}  # False: the paper's law; True: YADE's default
DAMPING = 0.7  # NewtonIntegrator.damping (local damping: no bias of the static state)",
        n = p.len(),
        g = py("G", m.shear_modulus)?,
        nu = py("POISSON", m.poisson)?,
        rho = py("DENSITY", m.density)?,
        alpha = py("ALPHA", spec.alpha)?,
        mu = py("FRICTION", spec.friction)?,
        e = py("STRAIN", spec.strain)?,
        tol = py("TOL", spec.tol)?,
        max_steps = spec.max_steps,
        dt = py("DT", spec.dt)?,
        dt_crit = py("DT_CRIT", spec.dt_crit)?,
        skin = py("SKIN", spec.skin)?,
        affine_steps = spec.affine_steps,
        ratchet = py_bool(spec.yade_ratcheting),
    );
    s.push_str(&with_relax(BODY));
    if let Law::Hooke { kn, kt } = spec.law {
        super::law::hooke_script(&mut s, kn, kt)?;
    }
    Ok(s)
}

/// Where the procedure's main part (the reference state and the tests) starts.
const MAIN: &str = "# ---- 1. the reference state";

/// The parameter block and the procedure's functions of [`script`], without its main part: for
/// inputs that run their own sequence with the same scene and stopping rule.
pub(crate) fn functions(p: &Packing, name: &str, spec: &TestSpec) -> anyhow::Result<String> {
    let mut s = script(p, name, spec)?;
    match s.find(MAIN) {
        Some(k) => {
            s.truncate(k);
            Ok(s)
        }
        None => bail!("yade input: the procedure has no line {MAIN:?}"),
    }
}

/// The run directory's README.md.
pub fn readme(p: &Packing, name: &str, spec: &TestSpec) -> String {
    format!(
        "# YADE run: moduli of {name}

Written by `crossdem emit --code yade`: the three small-strain tests of Makse et al., PRL 83,
5070 (1999) on a packing of {n} grains (alpha = {alpha}, friction = {mu}, strain = {e:e}).

- `packing.csv`, `packing.json`: the packing (`id,x,y,z,r` in metres; cell `L` or `h`), read
  directly by the input; YADE body id k is row k of the CSV.
- `{INPUT}`: the input. Its header maps every parameter to the paper's law.

Run it here (YADE 2023.02a; one OpenMP thread keeps it deterministic; it opens local ports
9000 and 21000, so run one YADE at a time):

    yade -j1 -n -x {INPUT} > log.txt 2>&1

It writes, with full precision (%.17g):

- `reference.txt`: version, grains, contacts, cell volume and the Love-Weber stress of the
  reference state (Pa, compression positive, not symmetrised), with `-utils.getStress()` beside it;
- `contacts.txt`: the touching pairs of the reference state (0-based body ids);
- `uniaxial_plus.txt` ... `biaxial_minus.txt`: for each test and sign the affine and relaxed
  stress, relaxation steps, final imbalance ratio, wall time and checks.

`crossdem run --code yade` runs this and reads those files into a `crossdem.moduli.v1` result.
",
        n = p.len(),
        alpha = spec.alpha,
        mu = spec.friction,
        e = spec.strain,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::Material;

    #[test]
    fn parameters_are_exact_python_literals_and_refuse_non_finite() {
        for x in [29e9, 0.2, 1e-7, 6.220093624635758e-8, 0.1 + 0.2] {
            let s = py("x", x).unwrap();
            assert_eq!(s.parse::<f64>().unwrap().to_bits(), x.to_bits());
        }
        assert!(py("DT", f64::INFINITY).is_err());
        assert!(py("DT", f64::NAN).is_err());
    }

    #[test]
    fn the_script_carries_the_spec_and_no_paths() {
        let p = crate::lattice::fcc(3, 1e-4, 1e-4);
        let mut spec = TestSpec::for_packing(&p, Material::default(), 0.5, 0.3, Some(1e-7));
        let s = script(&p, "fcc.csv", &spec).unwrap();
        assert!(s.contains("\nALPHA = 0.5  #"));
        assert!(s.contains("\nSTRAIN = 1e-7  #"));
        assert!(s.contains("\nAVOID_GRANULAR_RATCHETING = False  #"));
        assert!(!s.contains("/work") && !s.contains("/tmp"));
        spec.yade_ratcheting = true;
        assert!(script(&p, "fcc.csv", &spec)
            .unwrap()
            .contains("\nAVOID_GRANULAR_RATCHETING = True  #"));
        spec.affine_steps = 0;
        assert!(script(&p, "fcc.csv", &spec).is_err());
    }
}
