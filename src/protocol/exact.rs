//! `crossdem moduli --relax exact`: the paper's three tests read off the engine's exact linear
//! stiffness (`crate::linear`), as a `crossdem.moduli.v1` result with a `"stiffness"` block.
//! Compression positive, Pa.

use crate::compare::{ModuliSet, TestResult, Tests};
use crate::io::Packing;
use crate::linear::{apply, bulk, plane, shear, stiffness, Stiffness, Voigt6};
use crate::measure::{self, rows};
use crate::physics::ContactLaw;
use crate::protocol::moduli::{
    crossdem_result, reference_state, ModuliRun, ModuliSettings, TestKind,
};
use serde_json::{json, Map, Value};
use std::path::Path;
use std::time::Instant;

/// The paper's four moduli of a stiffness (its tests at unit strain) in `dim` dimensions (2 or
/// 3: the 2D definitions of `ModuliSet::from_dstress_in`).
pub fn paper_moduli(c: &Voigt6, dim: usize) -> ModuliSet {
    let d = |t: TestKind| rows(&apply(c, &t.strain(1.0)));
    ModuliSet::from_dstress_in(
        Some(&d(TestKind::Uniaxial)),
        Some(&d(TestKind::PureShear)),
        Some(&d(TestKind::Biaxial)),
        1.0,
        dim,
    )
}

/// The `"stiffness"` block of the result JSON for a `dim`-dimensional packing (2D: N/m, the
/// in-plane bulk and orientation-averaged shear moduli).
pub fn stiffness_json(st: &Stiffness, dim: usize) -> Value {
    let set = |c: &Voigt6| {
        let (k, g) = if dim == 2 {
            (plane::bulk_2d(c), plane::shear_2d(c))
        } else {
            (bulk(c), shear(c))
        };
        json!({
            "C": c,
            "moduli": paper_moduli(c, dim),
            "K": k,
            "G": g,
        })
    };
    let convention = if dim == 2 {
        "dsigma_V = C eps_V, eps_V = (e_xx, e_yy, e_zz, e_yz, e_xz, e_xy) tensor strain, only the \
            xx, yy, xy rows and columns in 2D, compression positive, N/m; K = (C_11 + C_12 + C_21 + \
            C_22) / 4, G = (C_11 + C_22 - C_12 - C_21) / 8 + C_66 / 4"
    } else {
        "dsigma_V = C eps_V, eps_V = (e_xx, e_yy, e_zz, e_yz, e_xz, e_xy) tensor strain, \
            compression positive, Pa; K = sum_ab C_aabb / 9, G = (C_ijij - 3K) / 10"
    };
    json!({
        "voigt_order": ["xx", "yy", "zz", "yz", "xz", "xy"],
        "convention": convention,
        "affine": set(&st.affine),
        "relaxed": set(&st.relaxed),
        "residual": st.residual,
        "unknowns": st.unknowns,
        "nnz": st.nnz,
        "contacts": st.contacts,
        "rattlers": st.rattlers,
        "rattler_contacts": st.rattler_contacts,
        "pinned_grains": st.pinned,
        "free_rotations": st.free_rotations,
        "solver": st.method,
        "refinements": st.refinements,
        "factor_entries": st.factor_entries,
        "factor_s": st.factor_s,
        "wall_s": st.wall_s,
    })
}

/// `crossdem moduli --relax exact` with a given law: the schema result of the three tests at the
/// run's strain from the exact stiffness, with a `"stiffness"` block.
pub fn run_exact<L: ContactLaw>(
    law: L,
    packing: &Packing,
    packing_path: &Path,
    s: &ModuliSettings,
) -> anyhow::Result<ModuliRun> {
    let start = Instant::now();
    let spec = &s.spec;
    let (base, c0) = reference_state(packing, spec, law);
    let snap = measure::snapshot(&base, &c0);
    let st = stiffness(&base, &c0)?;
    let e = spec.strain;
    let test = |t: TestKind| {
        let eps = t.strain(e);
        Some(TestResult {
            affine_dstress: rows(&apply(&st.affine, &eps)),
            relaxed_dstress: rows(&apply(&st.relaxed, &eps)),
            relax_steps: 0,
            residual: st.residual,
            extra: Map::new(),
        })
    };
    let tests = Tests {
        uniaxial: test(TestKind::Uniaxial),
        pure_shear: test(TestKind::PureShear),
        biaxial: test(TestKind::Biaxial),
    };
    let mut extra = Map::new();
    extra.insert("stiffness".into(), stiffness_json(&st, packing.dim()));
    Ok(ModuliRun {
        result: crossdem_result::<L>(
            (packing, packing_path),
            spec,
            &snap,
            tests,
            "exact",
            extra,
            start.elapsed().as_secs_f64(),
        ),
        series: Vec::new(),
        unconverged: Vec::new(),
    })
}
