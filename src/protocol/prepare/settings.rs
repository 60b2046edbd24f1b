//! The job of a preparation: the method of its last stage, its settings (the scene's `[prepare]`
//! table), and the fingerprint naming everything that determines a stage's result.

use super::{checkpoint, Stage};
use crate::material::Material;
use crate::material::PAPER_RADII;
use crate::progress::{silent, Reporter};
use serde::{Deserialize, Serialize};
use serde_json::json;
use std::path::PathBuf;

/// How the last stage reaches the target pressure.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// The paper's servo: strain rate from the pressure error, viscous damping.
    Servo,
    /// Quasi-static cell scaling steps, FIRE at fixed cell after each.
    Fire,
    /// FIRE 2.0 on grains and cell strain under the target pressure, then Newton steps.
    Minimize,
}

impl Method {
    /// The name used in files and reports.
    pub fn name(&self) -> &'static str {
        match self {
            Method::Servo => "servo",
            Method::Fire => "fire",
            Method::Minimize => "minimize",
        }
    }
}

/// Rates, damping and tolerances of the preparation (the scene's `[prepare]` table).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PrepareSettings {
    /// Packing fraction of the initial gas.
    pub phi_gas: f64,
    /// Packing fraction of the stop below random close packing.
    pub phi_stop: f64,
    /// Compression past RCP fails above this packing fraction.
    pub phi_max: f64,
    /// Linear strain rate of the gas compression, 1/s.
    pub gas_rate: f64,
    /// Linear strain rate of the compression past RCP, 1/s.
    pub jam_rate: f64,
    /// The compression past RCP hands over when the pressure reaches this fraction of the target.
    pub handoff: f64,
    /// Viscous damping rate gamma (F -= gamma m v), 1/s.
    pub gamma: f64,
    /// The servo's largest strain rate, 1/s.
    pub servo_rate_max: f64,
    /// Steps over which the servo's strain closes the affine pressure error.
    pub servo_tau: f64,
    /// Target reached when |p - P| / P is below this.
    pub tol_pressure: f64,
    /// Static when the force-imbalance ratio is below this.
    pub tol_imbalance: f64,
    /// Static when the kinetic energy per grain is below this fraction of the mean elastic energy
    /// per contact.
    pub ke_fraction: f64,
    /// A pressure below this fraction of the target counts as zero.
    pub zero_pressure: f64,
    /// Time step as a fraction of the stable limit of the stiffest contact.
    pub dt_factor: f64,
    /// Step budget per stage.
    pub max_steps: u64,
    /// FIRE stage: each unjammed try compresses this many times as far as the last (the first by
    /// half this many target mean overlaps).
    pub unjam_growth: f64,
}

/// The default `unjam_growth`.
const UNJAM_GROWTH: f64 = 2.0;

impl Default for PrepareSettings {
    fn default() -> Self {
        PrepareSettings {
            phi_gas: 0.3,
            phi_stop: 0.62,
            phi_max: 0.75,
            gas_rate: 200.0,
            jam_rate: 20.0,
            handoff: 0.5,
            gamma: 2e5,
            servo_rate_max: 20.0,
            servo_tau: 100.0,
            tol_pressure: 1e-3,
            tol_imbalance: 1e-6,
            ke_fraction: 1e-6,
            zero_pressure: 1e-4,
            dt_factor: 0.5,
            max_steps: 5_000_000,
            unjam_growth: UNJAM_GROWTH,
        }
    }
}

impl PrepareSettings {
    /// Check ranges in 3D; the error is (key, message).
    pub fn validate(&self) -> Result<(), (String, String)> {
        self.validate_in(3)
    }

    /// The settings of a 2D preparation: these with the packing fractions still at their 3D
    /// defaults replaced by the 2D ones (gas 0.4, stop 0.80 below jamming near 0.84 for the
    /// bidisperse disks, limit 0.95).
    pub fn for_dim(mut self, dim: usize) -> Self {
        let d = PrepareSettings::default();
        if dim == 2 {
            let two = |v: &mut f64, was: f64, now: f64| {
                if *v == was {
                    *v = now;
                }
            };
            two(&mut self.phi_gas, d.phi_gas, 0.4);
            two(&mut self.phi_stop, d.phi_stop, 0.80);
            two(&mut self.phi_max, d.phi_max, 0.95);
        }
        self
    }

    /// Check ranges in `dim` dimensions (packing fractions of disks in 2D); the error is (key,
    /// message).
    pub fn validate_in(&self, dim: usize) -> Result<(), (String, String)> {
        let (rcp, top) = if dim == 2 { (0.84, 0.99) } else { (0.64, 0.9) };
        let check = |k: &str, v: f64, lo: f64, hi: f64| {
            if v.is_finite() && v > lo && v < hi {
                Ok(())
            } else {
                Err((k.to_string(), format!("must be in ({lo}, {hi}), got {v}")))
            }
        };
        check("phi_gas", self.phi_gas, 0.0, 0.45)?;
        check("phi_stop", self.phi_stop, self.phi_gas, rcp)?;
        check("phi_max", self.phi_max, rcp, top)?;
        check("gas_rate", self.gas_rate, 0.0, 1e6)?;
        check("jam_rate", self.jam_rate, 0.0, 1e6)?;
        check("handoff", self.handoff, 0.0, 1.0)?;
        check("gamma", self.gamma, 0.0, 1e12)?;
        check("servo_rate_max", self.servo_rate_max, 0.0, 1e6)?;
        check("servo_tau", self.servo_tau, 1.0, 1e9)?;
        check("tol_pressure", self.tol_pressure, 0.0, 0.5)?;
        check("tol_imbalance", self.tol_imbalance, 0.0, 1.0)?;
        check("ke_fraction", self.ke_fraction, 0.0, 1.0)?;
        check("zero_pressure", self.zero_pressure, 0.0, 0.1)?;
        check("dt_factor", self.dt_factor, 0.0, 1.0 + 1e-12)?;
        check("unjam_growth", self.unjam_growth, 1.0, 100.0)?;
        if self.max_steps == 0 {
            return Err(("max_steps".into(), "must be > 0".into()));
        }
        Ok(())
    }
}

/// One preparation to run.
#[derive(Debug, Clone)]
pub struct PrepareJob {
    /// Number of grains.
    pub n: usize,
    /// Target pressure, Pa (in 2D the mean in-plane stress, N/m).
    pub pressure: f64,
    /// 3, or 2 for disks in the x-y plane of a 2D cell (`crate::plane`).
    pub dim: usize,
    /// Seed of the gas.
    pub seed: u64,
    /// Method of the last stage.
    pub method: Method,
    /// Grain material.
    pub material: Material,
    /// The two radii, m.
    pub radii: [f64; 2],
    /// Rates, damping and tolerances.
    pub settings: PrepareSettings,
    /// Output folder: `packing.csv/.json` and `stages/`.
    pub dir: PathBuf,
    /// Where the stages report how far they got.
    pub progress: Reporter,
    /// Stop after this stage (tests of resumption).
    pub stop_after: Option<Stage>,
    /// FIRE steps between checkpoints inside a relaxation (`checkpoint::EVERY`; smaller in
    /// tests of resumption).
    pub checkpoint_every: u64,
}

impl PrepareJob {
    /// The paper's grains (glass, radii 0.105/0.095 mm) with the default settings, reporting
    /// nothing, run to the end.
    pub fn paper(n: usize, pressure: f64, seed: u64, method: Method, dir: PathBuf) -> PrepareJob {
        PrepareJob {
            n,
            pressure,
            dim: 3,
            seed,
            method,
            material: Material::default(),
            radii: PAPER_RADII,
            settings: PrepareSettings::default(),
            dir,
            progress: silent(),
            stop_after: None,
            checkpoint_every: checkpoint::EVERY,
        }
    }
}

/// A string naming everything that determines `stage`'s result, stored in its file.
pub(super) fn fingerprint(job: &PrepareJob, stage: Stage) -> String {
    let mut settings = json!(job.settings);
    if stage != Stage::Target || job.settings.unjam_growth == UNJAM_GROWTH {
        // a setting of the FIRE stage alone leaves the earlier stages' files valid, and at its
        // default it leaves the files written before it existed valid
        settings
            .as_object_mut()
            .expect("settings are a JSON object")
            .remove("unjam_growth");
    }
    let mut v = json!({
        "n": job.n, "seed": job.seed, "material": job.material, "radii": job.radii,
        "settings": settings,
    });
    if !stage.is_shared() {
        v["pressure"] = json!(job.pressure);
    }
    if job.dim == 2 {
        v["dim"] = json!(2);
    }
    if stage != Stage::Gas && job.method == Method::Minimize {
        // the minimisation starts from the gas: its stages 1-3 hold the gas, not the damped
        // compressions of the other methods
        v["method"] = json!(job.method);
    }
    if stage == Stage::Target {
        v["method"] = json!(job.method);
        // a checkpoint changes the last bits (the stage goes on from the state read back), so a
        // cadence other than the default is part of the job; the default is left out, which
        // keeps the fingerprints of stages written before checkpoints existed
        if job.checkpoint_every != checkpoint::EVERY {
            v["checkpoint_every"] = json!(job.checkpoint_every);
        }
    }
    v.to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn job(settings: PrepareSettings) -> PrepareJob {
        let mut j = PrepareJob::paper(100, 1e6, 1, Method::Fire, PathBuf::from("unused"));
        j.settings = settings;
        j
    }

    #[test]
    fn unjam_growth_is_a_setting_of_the_fire_stage_alone() {
        let plain = job(PrepareSettings::default());
        let grown = job(PrepareSettings {
            unjam_growth: 3.0,
            ..PrepareSettings::default()
        });
        for k in &Stage::ALL[..4] {
            assert_eq!(fingerprint(&plain, *k), fingerprint(&grown, *k), "{k:?}");
        }
        assert_ne!(
            fingerprint(&plain, Stage::Target),
            fingerprint(&grown, Stage::Target)
        );
        // at its default the key is left out, so files written before it existed stay valid
        assert!(!fingerprint(&plain, Stage::Target).contains("unjam_growth"));
        assert!(serde_json::to_string(&plain.settings)
            .unwrap()
            .contains("\"unjam_growth\":2.0"));
        assert!(fingerprint(&grown, Stage::Target).contains("\"unjam_growth\":3.0"));
        let bad = PrepareSettings {
            unjam_growth: 1.0,
            ..PrepareSettings::default()
        };
        assert_eq!(bad.validate().unwrap_err().0, "unjam_growth");
        assert!(grown.settings.validate().is_ok());
    }
}
