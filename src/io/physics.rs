//! The material and the contact law of a run, from up to three places: the command line, a scene
//! file's `[material]` and `[law]` tables and the packing's sidecar JSON (`"material": {...}`,
//! `"law": {...}`). [`resolve`] merges them key by key, flags first, then the scene, then the
//! sidecar, then the paper's glass and Hertz-Mindlin; every value is checked where it was given,
//! so an error names its file (or flag) and key.

use super::InputError;
use crate::material::Material;
use crate::physics::Law;
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};
use std::path::{Path, PathBuf};

/// The laws a run can name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum LawName {
    /// Hertz normal force, incremental Mindlin tangential spring (the paper's).
    HertzMindlin,
    /// Linear springs kn, kt (N/m), incremental tangential spring, Coulomb cap.
    Hooke,
}

/// Material constants, each given or not.
#[derive(Debug, Clone, Copy, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialPatch {
    /// Shear modulus G, Pa.
    pub shear_modulus: Option<f64>,
    /// Poisson ratio nu.
    pub poisson: Option<f64>,
    /// Density, kg/m^3.
    pub density: Option<f64>,
}

/// The law's name and constants, each given or not.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LawPatch {
    /// `hertz-mindlin` or `hooke`.
    pub name: Option<LawName>,
    /// Normal stiffness of hooke, N/m.
    pub kn: Option<f64>,
    /// Tangential stiffness of hooke at alpha = 1, N/m.
    pub kt: Option<f64>,
}

/// What one place gives.
#[derive(Debug, Clone, Copy, Default, PartialEq, Deserialize)]
pub struct PhysicsPatch {
    /// `[material]` / `"material"`.
    #[serde(default)]
    pub material: MaterialPatch,
    /// `[law]` / `"law"`.
    #[serde(default)]
    pub law: LawPatch,
}

/// Where a patch came from, for error messages.
#[derive(Debug, Clone, PartialEq)]
pub enum Origin {
    /// The command line: fields are flags (`--kn`).
    Flags,
    /// A scene or sidecar file: fields are dotted keys (`law.kn`).
    File(PathBuf),
}

impl Origin {
    fn error(&self, table: &str, key: &str, message: String) -> InputError {
        match self {
            Origin::Flags => InputError::flag(&format!("--{}", key.replace('_', "-")), message),
            Origin::File(p) => InputError::field(p, &format!("{table}.{key}"), message),
        }
    }
}

/// The resolved material and law of a run.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Physics {
    /// Grain material.
    pub material: Material,
    /// Contact law.
    pub law: Law,
}

/// The `"material"` and `"law"` objects of a packing's sidecar (`meta`, read from `path`), if any.
pub fn from_sidecar(meta: &Map<String, Value>, path: &Path) -> Result<PhysicsPatch, InputError> {
    let mut patch = PhysicsPatch::default();
    if let Some(m) = meta.get("material") {
        patch.material = serde_json::from_value(m.clone())
            .map_err(|e| InputError::field(path, "material", e.to_string()))?;
    }
    if let Some(l) = meta.get("law") {
        patch.law = serde_json::from_value(l.clone())
            .map_err(|e| InputError::field(path, "law", e.to_string()))?;
    }
    Ok(patch)
}

/// Check each value a patch gives (its `origin` named in the error): G > 0, -1 < nu < 0.5, density > 0, kn > 0, kt >= 0, finite.
pub fn check(p: &PhysicsPatch, origin: &Origin) -> Result<(), InputError> {
    let positive = |table: &str, key: &str, v: Option<f64>, unit: &str| match v {
        Some(x) if !(x.is_finite() && x > 0.0) => Err(origin.error(
            table,
            key,
            format!("must be a positive number ({unit}), got {x}"),
        )),
        _ => Ok(()),
    };
    positive("material", "shear_modulus", p.material.shear_modulus, "Pa")?;
    positive("material", "density", p.material.density, "kg/m^3")?;
    positive("law", "kn", p.law.kn, "N/m")?;
    if let Some(nu) = p.material.poisson {
        if !(nu > -1.0 && nu < 0.5) {
            return Err(origin.error(
                "material",
                "poisson",
                format!("must be in (-1, 0.5), got {nu}"),
            ));
        }
    }
    if let Some(kt) = p.law.kt {
        if !(kt.is_finite() && kt >= 0.0) {
            return Err(origin.error("law", "kt", format!("must be >= 0 (N/m), got {kt}")));
        }
    }
    Ok(())
}

/// Merge the patches, highest precedence first (flags, scene, sidecar), onto the paper's glass
/// and Hertz-Mindlin. hooke needs kn from some place; kt defaults to 2/7 kn (LAMMPS's
/// gran/hooke/history). kn or kt given in the place that chose hertz-mindlin (or above it, or
/// anywhere when no place names a law) is refused: it would be ignored.
pub fn resolve(layers: &[(PhysicsPatch, Origin)]) -> Result<Physics, InputError> {
    for (p, o) in layers {
        check(p, o)?;
    }
    let first = |f: &dyn Fn(&PhysicsPatch) -> Option<f64>| layers.iter().find_map(|(p, _)| f(p));
    let glass = Material::default();
    let material = Material {
        shear_modulus: first(&|p| p.material.shear_modulus).unwrap_or(glass.shear_modulus),
        poisson: first(&|p| p.material.poisson).unwrap_or(glass.poisson),
        density: first(&|p| p.material.density).unwrap_or(glass.density),
    };
    let named = layers.iter().position(|(p, _)| p.law.name.is_some());
    let name = named
        .and_then(|k| layers[k].0.law.name)
        .unwrap_or(LawName::HertzMindlin);
    let law = match name {
        LawName::HertzMindlin => {
            // a constant of hooke in the place that chose hertz-mindlin, or above it
            let stray = layers
                .iter()
                .take(named.map_or(layers.len(), |k| k + 1))
                .find(|(p, _)| given(p));
            if let Some((p, o)) = stray {
                let key = if p.law.kn.is_some() { "kn" } else { "kt" };
                return Err(o.error(
                    "law",
                    key,
                    "is a constant of the law hooke, but the law is hertz-mindlin (give --law \
                     hooke, or leave it out)"
                        .into(),
                ));
            }
            Law::HertzMindlin
        }
        LawName::Hooke => {
            let Some(kn) = first(&|p| p.law.kn) else {
                let o = layers.first().map_or(Origin::Flags, |(_, o)| o.clone());
                return Err(o.error(
                    "law",
                    "kn",
                    "the law hooke needs its normal stiffness in N/m (--kn, `kn` in the scene's \
                     [law] table, or \"law\": {\"kn\": ...} in the packing's sidecar)"
                        .into(),
                ));
            };
            let kt = first(&|p| p.law.kt).unwrap_or(2.0 / 7.0 * kn);
            Law::Hooke { kn, kt }
        }
    };
    Ok(Physics { material, law })
}

/// Whether a patch gives a hooke constant.
fn given(p: &PhysicsPatch) -> bool {
    p.law.kn.is_some() || p.law.kt.is_some()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(name: &str) -> Origin {
        Origin::File(PathBuf::from(name))
    }

    fn patch(g: Option<f64>, name: Option<LawName>, kn: Option<f64>) -> PhysicsPatch {
        PhysicsPatch {
            material: MaterialPatch {
                shear_modulus: g,
                ..Default::default()
            },
            law: LawPatch { name, kn, kt: None },
        }
    }

    #[test]
    fn flags_then_scene_then_sidecar_then_the_papers_glass() {
        let none = resolve(&[]).unwrap();
        assert_eq!(none, Physics::default());
        let flags = patch(Some(1e9), None, None);
        let scene = patch(Some(2e9), Some(LawName::Hooke), Some(7e5));
        let mut sidecar = patch(Some(3e9), Some(LawName::HertzMindlin), Some(1.0));
        sidecar.material.density = Some(7800.0);
        let r = resolve(&[
            (flags, Origin::Flags),
            (scene, file("s.toml")),
            (sidecar, file("p.json")),
        ])
        .unwrap();
        assert_eq!(r.material.shear_modulus, 1e9);
        assert_eq!(r.material.density, 7800.0);
        assert_eq!(r.material.poisson, 0.2);
        assert_eq!(
            r.law,
            Law::Hooke {
                kn: 7e5,
                kt: 2.0 / 7.0 * 7e5
            }
        );
        // the sidecar alone
        let r = resolve(&[(sidecar, file("p.json"))]);
        assert!(r.is_err(), "kn with hertz-mindlin in one place is refused");
        let r = resolve(&[
            (patch(None, None, None), Origin::Flags),
            (sidecar, file("p.json")),
        ]);
        assert!(r.is_err());
        let sidecar = patch(Some(3e9), None, None);
        let r = resolve(&[
            (patch(None, None, None), Origin::Flags),
            (sidecar, file("p.json")),
        ]);
        assert_eq!(r.unwrap().material.shear_modulus, 3e9);
    }

    #[test]
    fn bad_values_and_missing_kn_name_their_place() {
        let e = resolve(&[(patch(Some(-1.0), None, None), file("s.toml"))]).unwrap_err();
        assert_eq!(e.field.as_deref(), Some("material.shear_modulus"));
        assert_eq!(e.file, PathBuf::from("s.toml"));
        let e =
            resolve(&[(patch(None, Some(LawName::Hooke), Some(0.0)), Origin::Flags)]).unwrap_err();
        assert_eq!(e.field.as_deref(), Some("--kn"));
        let e = resolve(&[(patch(None, Some(LawName::Hooke), None), Origin::Flags)]).unwrap_err();
        assert_eq!(e.field.as_deref(), Some("--kn"));
        let mut p = PhysicsPatch::default();
        p.material.poisson = Some(0.5);
        let e = resolve(&[(p, Origin::Flags)]).unwrap_err();
        assert_eq!(e.field.as_deref(), Some("--poisson"));
        p.material.poisson = None;
        p.law.kt = Some(-1.0);
        let e = resolve(&[(p, file("p.json"))]).unwrap_err();
        assert_eq!(e.field.as_deref(), Some("law.kt"));
    }

    #[test]
    fn the_sidecar_keys_are_read_and_unknown_ones_refused() {
        let meta: Map<String, Value> = serde_json::from_str(
            r#"{"n": 2, "material": {"shear_modulus": 79e9, "poisson": 0.3, "density": 7800},
                "law": {"name": "hooke", "kn": 1e6}}"#,
        )
        .unwrap();
        let p = from_sidecar(&meta, Path::new("p.json")).unwrap();
        assert_eq!(p.material.shear_modulus, Some(79e9));
        assert_eq!(p.law.name, Some(LawName::Hooke));
        let bad: Map<String, Value> =
            serde_json::from_str(r#"{"law": {"name": "hooke", "k_n": 1e6}}"#).unwrap();
        let e = from_sidecar(&bad, Path::new("p.json")).unwrap_err();
        assert_eq!(e.field.as_deref(), Some("law"));
        assert!(e.message.contains("k_n"), "{}", e.message);
    }
}
