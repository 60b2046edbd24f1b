//! The study's scene: every parameter of `crossdem paper` (material, grains, pressures, the alpha
//! scan, the preparation's rates, damping and tolerances, the moduli tests) in one TOML file.
//! A file may give any subset of the tables and keys: the rest take their `paper --quick` values.
//! Unknown keys are refused by serde; out-of-range values by [`Scene::validate`], naming the key.

use crate::io::physics::{self, LawPatch, Origin, PhysicsPatch};
use crate::io::InputError;
use crate::material::Material;
use crate::material::{DISK_RADII, PAPER_RADII};
use crate::protocol::prepare::{Method, PrepareSettings};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The grains.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Grains {
    /// Number of grains.
    pub n: usize,
    /// The two radii, m (half the grains each).
    pub radii: [f64; 2],
    /// Dimension: 3 (spheres, pressures in Pa) or 2 (disks in the plane, pressures and moduli in
    /// N/m); written only when 2.
    #[serde(skip_serializing_if = "is_three")]
    pub dim: usize,
}

fn is_three(d: &usize) -> bool {
    *d == 3
}

/// What the study runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Study {
    /// Target pressures, Pa.
    pub pressures: Vec<f64>,
    /// The tangential multipliers of the alpha scan.
    pub alpha: Vec<f64>,
    /// The pressure of the alpha scan, Pa (must be one of `pressures`).
    pub alpha_pressure: f64,
    /// Seed of the random gas.
    pub seed: u64,
    /// Preparation method.
    pub method: Method,
    /// Seeds of an ensemble: every pressure is prepared with each (empty: `seed` alone).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub seeds: Vec<u64>,
    /// Grain counts of a finite-size scan of K/mu and Z (empty: none).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub sizes: Vec<usize>,
    /// A laboratory data file to overlay (CSV: `p` and any of `K, mu, v_p, v_s`, SI units), its
    /// path relative to the scene file.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub experiment: Option<std::path::PathBuf>,
}

/// The moduli tests.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ModuliScene {
    /// Coulomb friction coefficient of the tests.
    pub friction: f64,
    /// Relaxation stops when the force-imbalance ratio is below this.
    pub tol: f64,
    /// Relaxation step budget per run.
    pub max_steps: u64,
    /// Also run +-2e for the linearity error (doubles the work).
    pub linearity: bool,
    /// Cundall local damping coefficient of the frictional relaxations (alpha > 0); alpha = 0
    /// relaxes by FIRE. (FIRE with friction did not converge on these packings: residual 1e-3 to
    /// 5e-2 after 20,000 steps, where local damping 0.7 reaches 1e-8 in ~500.)
    pub local_damping: f64,
}

/// A whole scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Scene {
    /// Grain material.
    pub material: Material,
    /// Grains.
    pub grains: Grains,
    /// The study.
    pub study: Study,
    /// The preparation.
    pub prepare: PrepareSettings,
    /// The moduli tests.
    pub moduli: ModuliScene,
    /// The contact law of `moduli`, `validate`, `run`, `emit` and `speed-vs-error` (`name`,
    /// `kn`, `kt`); `prepare` and `paper` run the paper's law and refuse another.
    pub law: LawPatch,
}

impl Default for Grains {
    fn default() -> Self {
        Grains {
            n: 1000,
            radii: PAPER_RADII,
            dim: 3,
        }
    }
}

impl Default for Study {
    fn default() -> Self {
        Study {
            pressures: vec![1e5, 1e6, 1e7],
            alpha: vec![0.0, 0.25, 0.5, 1.0],
            alpha_pressure: 1e5,
            seed: 1,
            method: Method::Fire,
            seeds: Vec::new(),
            sizes: Vec::new(),
            experiment: None,
        }
    }
}

impl Default for ModuliScene {
    fn default() -> Self {
        ModuliScene {
            friction: 0.3,
            tol: 1e-8,
            max_steps: 2_000_000,
            linearity: false,
            local_damping: 0.7,
        }
    }
}

/// The default scene is `paper --quick`'s.
impl Default for Scene {
    fn default() -> Self {
        Scene {
            material: Material::default(),
            grains: Grains::default(),
            study: Study::default(),
            prepare: PrepareSettings::default(),
            moduli: ModuliScene::default(),
            law: LawPatch::default(),
        }
    }
}

impl Scene {
    /// `paper --quick`: N = 1000, 0.1, 1, 10 MPa, alpha in {0, 0.25, 0.5, 1} at 0.1 MPa.
    pub fn quick() -> Scene {
        Scene::default()
    }

    /// `paper --full`: N = 10^4, seven pressures 0.1 to 100 MPa, six alphas at 0.1 MPa.
    pub fn full() -> Scene {
        let mut s = Scene::quick();
        s.grains.n = 10_000;
        s.study.pressures = vec![1e5, 3e5, 1e6, 3e6, 1e7, 3e7, 1e8];
        s.study.alpha = vec![0.0, 0.1, 0.25, 0.5, 0.75, 1.0];
        s
    }

    /// `paper --quick --dim 2`: N = 400 bidisperse disks (0.14/0.10 mm), 1, 10, 100, 1000 N/m, alpha
    /// in {0, 0.5, 1} at 1 N/m, the preparation's packing fractions at their 2D values.
    pub fn quick_2d() -> Scene {
        let mut s = Scene::quick();
        s.grains = Grains {
            n: 400,
            radii: DISK_RADII,
            dim: 2,
        };
        s.study.pressures = vec![1.0, 10.0, 100.0, 1000.0];
        s.study.alpha = vec![0.0, 0.5, 1.0];
        s.study.alpha_pressure = 1.0;
        s.prepare = s.prepare.for_dim(2);
        s
    }

    /// The seeds of the study: `study.seeds`, or `study.seed` alone.
    pub fn seeds(&self) -> Vec<u64> {
        if self.study.seeds.is_empty() {
            vec![self.study.seed]
        } else {
            self.study.seeds.clone()
        }
    }

    /// Read a scene from TOML (keys not given take their defaults) for `prepare` and `paper`;
    /// unknown keys and bad values are errors naming the key, and so is a `[law]` other than the
    /// paper's. A relative `study.experiment` is taken relative to the file.
    pub fn read(path: &Path) -> Result<Scene, InputError> {
        let (s, _) = Scene::parse(path)?;
        if s.law.name == Some(physics::LawName::Hooke) || s.law.kn.is_some() || s.law.kt.is_some() {
            return Err(InputError::field(
                path,
                "law",
                "prepare and paper run the paper's law (hertz-mindlin) only; give this [law] to \
                 moduli, validate, run, emit or speed-vs-error",
            ));
        }
        Ok(s)
    }

    /// The `[material]` and `[law]` tables of a scene file as given (keys left out stay unset,
    /// for the precedence of `crate::io::physics::resolve`), after the whole file was checked:
    /// unknown keys and bad values are errors naming the file, line and key.
    pub fn read_physics(path: &Path) -> Result<PhysicsPatch, InputError> {
        let (_, text) = Scene::parse(path)?;
        let patch: PhysicsPatch =
            toml::from_str(&text).map_err(|e| InputError::file(path, e.message().trim()))?;
        physics::check(&patch, &Origin::File(path.to_path_buf())).map_err(|mut e| {
            e.line = e.field.as_deref().and_then(|f| line_of(&text, f));
            e
        })?;
        Ok(patch)
    }

    fn parse(path: &Path) -> Result<(Scene, String), InputError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| InputError::file(path, format!("cannot read: {e}")))?;
        let s: Scene = toml::from_str(&text).map_err(|e| {
            let at = e.span().map(|sp| sp.start);
            let line = at
                .and_then(|a| text.get(..a))
                .map(|t| t.matches('\n').count() + 1);
            InputError {
                file: path.to_path_buf(),
                line,
                field: at.and_then(|a| key_at(&text, a)),
                message: e.message().trim().replace('\n', " "),
            }
        })?;
        s.validate()
            .map_err(|(key, msg)| InputError::field(path, &key, msg))?;
        let mut s = s;
        if let (Some(e), Some(dir)) = (&s.study.experiment, path.parent()) {
            if e.is_relative() {
                s.study.experiment = Some(dir.join(e));
            }
        }
        Ok((s, text))
    }

    /// The scene as TOML (what `--print-config` prints).
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("a scene is plain data")
    }

    /// Check every value's range; the error is (key, message).
    pub fn validate(&self) -> Result<(), (String, String)> {
        let bad = |k: &str, m: String| Err((k.to_string(), m));
        self.material
            .validate()
            .map_err(|m| ("material".to_string(), m.to_string()))?;
        if self.grains.n < 20 {
            return bad("grains.n", format!("must be >= 20, got {}", self.grains.n));
        }
        if !(self.grains.dim == 2 || self.grains.dim == 3) {
            return bad(
                "grains.dim",
                format!("must be 2 or 3, got {}", self.grains.dim),
            );
        }
        if self
            .grains
            .radii
            .iter()
            .any(|r| !(r.is_finite() && *r > 0.0))
        {
            return bad(
                "grains.radii",
                format!("must be positive, got {:?}", self.grains.radii),
            );
        }
        let st = &self.study;
        if st.pressures.is_empty() {
            return bad("study.pressures", "must list at least one pressure".into());
        }
        if let Some(p) = st.pressures.iter().find(|p| !(p.is_finite() && **p > 0.0)) {
            return bad("study.pressures", format!("must be > 0 Pa, got {p}"));
        }
        if let Some(a) = st.alpha.iter().find(|a| !(a.is_finite() && **a >= 0.0)) {
            return bad("study.alpha", format!("must be >= 0, got {a}"));
        }
        if !st.pressures.contains(&st.alpha_pressure) {
            return bad(
                "study.alpha_pressure",
                format!(
                    "must be one of study.pressures {:?}, got {}",
                    st.pressures, st.alpha_pressure
                ),
            );
        }
        let mut seeds = st.seeds.clone();
        seeds.sort_unstable();
        seeds.dedup();
        if seeds.len() != st.seeds.len() {
            return bad("study.seeds", format!("must differ, got {:?}", st.seeds));
        }
        if let Some(n) = st.sizes.iter().find(|n| **n < 20) {
            return bad("study.sizes", format!("must be >= 20 grains each, got {n}"));
        }
        self.prepare
            .validate_in(self.grains.dim)
            .map_err(|(k, m)| (format!("prepare.{k}"), m))?;
        let m = &self.moduli;
        if !(m.friction.is_finite() && m.friction >= 0.0) {
            return bad(
                "moduli.friction",
                format!("must be >= 0, got {}", m.friction),
            );
        }
        if !(m.tol > 0.0 && m.tol < 1.0) {
            return bad("moduli.tol", format!("must be in (0, 1), got {}", m.tol));
        }
        if !(m.local_damping > 0.0 && m.local_damping < 1.0) {
            return bad(
                "moduli.local_damping",
                format!("must be in (0, 1), got {}", m.local_damping),
            );
        }
        if m.max_steps == 0 {
            return bad("moduli.max_steps", "must be > 0".into());
        }
        Ok(())
    }
}

/// The 1-based line of the dotted key `table.key` in a TOML text (the line where `key =` stands
/// under `[table]`).
fn line_of(text: &str, dotted: &str) -> Option<usize> {
    let (table, key) = dotted.split_once('.')?;
    let mut inside = false;
    for (k, line) in text.lines().enumerate() {
        let l = line.trim();
        if l.starts_with('[') {
            inside = l.trim_matches(|c| c == '[' || c == ']').trim() == table;
        } else if inside && l.split('=').next().map(str::trim) == Some(key) {
            return Some(k + 1);
        }
    }
    None
}

/// The dotted key an error at byte `at` of a TOML text is about: the `[table]` above that line
/// and the key on it (`grains.colour`), or the table itself when the line is its header.
fn key_at(text: &str, at: usize) -> Option<String> {
    let before = text.get(..at)?;
    let line_start = before.rfind('\n').map_or(0, |k| k + 1);
    let line = text[line_start..].lines().next().unwrap_or("").trim();
    let header = |l: &str| l.trim_matches(|c| c == '[' || c == ']').trim().to_string();
    if line.starts_with('[') {
        return Some(header(line));
    }
    let key = line.split('=').next()?.trim();
    let table = text[..line_start]
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| l.starts_with('['))
        .map(header);
    match (table, key.is_empty()) {
        (_, true) => None,
        (Some(t), false) => Some(format!("{t}.{key}")),
        (None, false) => Some(key.to_string()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_round_trip_and_validate() {
        for s in [Scene::quick(), Scene::full(), Scene::quick_2d()] {
            s.validate().unwrap();
            let back: Scene = toml::from_str(&s.to_toml()).unwrap();
            assert_eq!(back, s);
        }
    }

    #[test]
    fn a_partial_scene_takes_the_defaults_for_the_rest() {
        let s: Scene =
            toml::from_str("[prepare]\ntol_imbalance = 1e-10\n[material]\ndensity = 2600.0\n")
                .unwrap();
        let mut want = Scene::quick();
        want.prepare.tol_imbalance = 1e-10;
        want.material.density = 2600.0;
        assert_eq!(s, want);
        assert_eq!(toml::from_str::<Scene>("").unwrap(), Scene::quick());
    }

    #[test]
    fn unknown_and_out_of_range_keys_are_named() {
        let mut text = Scene::quick().to_toml();
        text = text.replace("[grains]", "[grains]\ncolour = 3");
        let e = toml::from_str::<Scene>(&text).unwrap_err();
        assert!(e.message().contains("colour"), "{}", e.message());
        let mut s = Scene::quick();
        s.prepare.phi_stop = 0.7;
        assert_eq!(s.validate().unwrap_err().0, "prepare.phi_stop");
        let mut s = Scene::quick();
        s.study.alpha_pressure = 5.0;
        assert_eq!(s.validate().unwrap_err().0, "study.alpha_pressure");
        let mut s = Scene::quick();
        s.grains.dim = 4;
        assert_eq!(s.validate().unwrap_err().0, "grains.dim");
        assert!(!Scene::quick().to_toml().contains("dim"));
    }

    #[test]
    fn the_material_and_law_tables_are_read_as_given_and_bad_values_named() {
        let dir = std::env::temp_dir().join(format!("crossdem-scene-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("s.toml");
        std::fs::write(
            &path,
            "[material]\npoisson = 0.3\n[law]\nname = \"hooke\"\nkn = 1e6\n",
        )
        .unwrap();
        let p = Scene::read_physics(&path).unwrap();
        assert_eq!(p.material.poisson, Some(0.3));
        assert_eq!(p.material.shear_modulus, None);
        assert_eq!(p.law.kn, Some(1e6));
        assert_eq!(
            Scene::read(&path).unwrap_err().field.as_deref(),
            Some("law")
        );
        std::fs::write(&path, "[law]\nname = \"hooke\"\n\nkn = -2.0\n").unwrap();
        let e = Scene::read_physics(&path).unwrap_err();
        assert_eq!((e.field.as_deref(), e.line), (Some("law.kn"), Some(4)));
        std::fs::write(&path, "[law]\nk_n = 2.0\n").unwrap();
        let e = Scene::read_physics(&path).unwrap_err();
        assert_eq!((e.field.as_deref(), e.line), (Some("law.k_n"), Some(2)));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
