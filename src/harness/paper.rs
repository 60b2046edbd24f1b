//! `crossdem paper`: the whole study of the paper from a scene. For each pressure: prepare a
//! static frictionless packing, then the moduli at alpha = 1 (affine and relaxed) with the stress
//! recorded after the pure-shear affine step; the alpha scan at one pressure; EMT and the modified
//! EMT; tables, dumps, figures and a report. Every packing and moduli run is kept in the output
//! folder and reused when the study is run again there (a killed study resumes).

use crate::compare::ModuliResult;
use crate::dynamics::Damping;
use crate::harness::scene::Scene;
use crate::io::dump::{write_contacts, write_grains, DumpContact};
use crate::io::{reuse, write_atomic, Packing, PackingFile};
use crate::physics::Hertz;
use crate::progress::Reporter;
use crate::protocol::emt::{emt, emt_2d, emt_paper};
use crate::protocol::moduli::{run_moduli, ModuliSettings, RelaxChoice, SeriesPoint, TestKind};
use crate::protocol::prepare::{
    prepare, stage_names, stage_path, PrepareJob, StageRecord, SHARED_STAGES,
};
use crate::spec::TestSpec;
use crate::system::{Contacts, System};
use anyhow::{anyhow, Context};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// One pressure of the study.
#[derive(Debug, Clone)]
pub struct PressureRow {
    /// Target pressure, Pa.
    pub target: f64,
    /// The prepared packing's stages.
    pub stages: Vec<StageRecord>,
    /// Moduli at alpha = 1.
    pub moduli: ModuliResult,
    /// Wall time of this pressure (preparation and moduli, as run or as recorded), s.
    pub wall_s: f64,
}

/// One alpha of the scan.
#[derive(Debug, Clone)]
pub struct AlphaRow {
    /// alpha.
    pub alpha: f64,
    /// Moduli at this alpha.
    pub moduli: ModuliResult,
}

/// A finished study.
#[derive(Debug, Clone)]
pub struct PaperResult {
    /// Per pressure, in the scene's order.
    pub pressures: Vec<PressureRow>,
    /// The alpha scan, in the scene's order.
    pub alpha: Vec<AlphaRow>,
    /// Wall time of this invocation, s.
    pub wall_s: f64,
}

/// A short label of a pressure for file names: `1e5`, `3e6`.
pub fn label(p: f64) -> String {
    format!("{p:e}").replace('.', "p")
}

/// The isotropic shear modulus from the two tests: mu_ps probes the three off-diagonal shear
/// modes, mu_b the two deviatoric diagonal ones, so the five-mode average is (3 mu_ps + 2 mu_b)/5.
pub fn mu_iso(mu_ps: f64, mu_b: f64) -> f64 {
    (3.0 * mu_ps + 2.0 * mu_b) / 5.0
}

/// The isotropic shear modulus of a scene's packings: [`mu_iso`] in 3D; in 2D the mean of the
/// two in-plane modes, (mu_ps + mu_b)/2.
pub fn mu_avg(scene: &Scene, mu_ps: f64, mu_b: f64) -> f64 {
    if scene.grains.dim == 2 {
        0.5 * (mu_ps + mu_b)
    } else {
        mu_iso(mu_ps, mu_b)
    }
}

/// The EMT moduli of a row's packing at `alpha`: the paper's (Z = 6, phi = 0.64) and the
/// modified one (the measured Z and phi); in 2D [`emt_2d`] at the isostatic Z = 4, phi = 0.84,
/// and at the measured Z and phi.
pub fn emt_pair(scene: &Scene, alpha: f64, m: &ModuliResult) -> [(f64, f64); 2] {
    let mat = &scene.material;
    if scene.grains.dim == 2 {
        let r = 0.5 * (scene.grains.radii[0] + scene.grains.radii[1]);
        [
            emt_2d(mat, alpha, 0.84, 4.0, m.pressure, r),
            emt_2d(mat, alpha, m.phi, m.z, m.pressure, r),
        ]
    } else {
        [
            emt_paper(mat, alpha, m.pressure),
            emt(mat, alpha, m.phi, m.z, m.pressure),
        ]
    }
}

/// Run the study into `out`.
pub fn run_paper(scene: &Scene, out: &Path, progress: &Reporter) -> anyhow::Result<PaperResult> {
    let t0 = Instant::now();
    std::fs::create_dir_all(out).map_err(|e| anyhow!("{}: {e}", out.display()))?;
    let mut pressures = Vec::new();
    let mut first_dir: Option<PathBuf> = None;
    for &p in &scene.study.pressures {
        let tp = Instant::now();
        let dir = out.join("packings").join(format!("p{}", label(p)));
        if let Some(src) = &first_dir {
            share_stages(scene, src, &dir)?;
        }
        first_dir.get_or_insert(dir.clone());
        let job = PrepareJob {
            n: scene.grains.n,
            pressure: p,
            dim: scene.grains.dim,
            seed: scene.study.seed,
            method: scene.study.method,
            material: scene.material,
            radii: scene.grains.radii,
            settings: scene.prepare.clone().for_dim(scene.grains.dim),
            dir: dir.clone(),
            progress: progress.clone(),
            stop_after: None,
            checkpoint_every: crate::protocol::prepare::checkpoint::EVERY,
        };
        let prep = prepare(&job)?.context("preparation stopped early")?;
        write_dumps(scene, &prep.packing, &dir)?;
        let json = out
            .join("moduli")
            .join(format!("p{}_alpha1.json", label(p)));
        let series = out.join(format!("relaxation_p{}.csv", label(p)));
        let moduli = moduli_cached(scene, &prep.path, 1.0, &json, Some(&series), progress)?;
        let wall = if prep.stages.iter().all(|s| !s.resumed) {
            tp.elapsed().as_secs_f64()
        } else {
            prep.stages.iter().map(|s| s.wall_s).sum::<f64>() + moduli.wall_s
        };
        pressures.push(PressureRow {
            target: p,
            stages: prep.stages,
            moduli,
            wall_s: wall,
        });
    }
    let ap = scene.study.alpha_pressure;
    let apath = out
        .join("packings")
        .join(format!("p{}", label(ap)))
        .join("packing.csv");
    let mut alpha = Vec::new();
    for &a in &scene.study.alpha {
        let moduli = if a == 1.0 {
            let row = pressures
                .iter()
                .find(|r| r.target == ap)
                .context("alpha_pressure is one of the pressures")?;
            row.moduli.clone()
        } else {
            let json = out
                .join("moduli")
                .join(format!("p{}_alpha{a}.json", label(ap)));
            moduli_cached(scene, &apath, a, &json, None, progress)?
        };
        alpha.push(AlphaRow { alpha: a, moduli });
    }
    let result = PaperResult {
        pressures,
        alpha,
        wall_s: t0.elapsed().as_secs_f64(),
    };
    write_results_csv(scene, &result, &out.join("results.csv"))?;
    write_alpha_csv(scene, &result, &out.join("alpha.csv"))?;
    Ok(result)
}

/// Copy the pressure-independent stage files of the first preparation into `dir` (if missing).
fn share_stages(scene: &Scene, src: &Path, dir: &Path) -> anyhow::Result<()> {
    let names = stage_names(scene.study.method);
    for (k, name) in names.iter().enumerate().take(SHARED_STAGES + 1) {
        let from = stage_path(src, k, name);
        let to = stage_path(dir, k, name);
        if !to.exists() && from.exists() {
            let p = Packing::read(&from)?;
            p.write(&to).map_err(|e| anyhow!("{}: {e}", to.display()))?;
        }
    }
    Ok(())
}

/// The key of a moduli result's fingerprint in the study's folder.
const FINGERPRINT: &str = "paper_fingerprint";

/// The moduli of a packing at one alpha, read from `json` when a previous run left it there with
/// the same inputs (grains and cell, settings, executable); otherwise computed and saved.
fn moduli_cached(
    scene: &Scene,
    packing_path: &Path,
    alpha: f64,
    json: &Path,
    series: Option<&Path>,
    progress: &Reporter,
) -> anyhow::Result<ModuliResult> {
    let packing = Packing::read(packing_path)?;
    let mut spec =
        TestSpec::for_packing(&packing, scene.material, alpha, scene.moduli.friction, None);
    spec.tol = scene.moduli.tol;
    spec.max_steps = scene.moduli.max_steps;
    let settings = ModuliSettings {
        spec,
        relax: if alpha > 0.0 {
            RelaxChoice::Damped(Damping::Local {
                coefficient: scene.moduli.local_damping,
            })
        } else {
            RelaxChoice::Fire
        },
        linearity: scene.moduli.linearity,
        record: series.map(|_| TestKind::PureShear),
        progress: progress.clone(),
    };
    let inputs = format!(
        "{:?} {:?} {} {:?}",
        settings.spec, settings.relax, settings.linearity, settings.record
    );
    let fingerprint = reuse::fingerprint(&packing, &inputs);
    if series.is_some_and(|s| !s.exists()) {
        // The recorded series belongs to the result: without it the result is recomputed.
        let _ = std::fs::remove_file(json);
    }
    let label = format!("moduli at alpha {alpha}");
    let report = (label.as_str(), &**progress);
    reuse::cached(json, FINGERPRINT, &fingerprint, report, || {
        let run = run_moduli(&packing, packing_path, &settings)?;
        if let Some(path) = series {
            write_series(path, &run.series)?;
        }
        Ok(run.result)
    })
}

fn write_series(path: &Path, series: &[SeriesPoint]) -> anyhow::Result<()> {
    let mut s = String::from("step,time,s_xx,s_yy,s_zz,s_xy,s_xz,s_yz\n");
    for pt in series {
        let t = &pt.stress;
        let _ = writeln!(
            s,
            "{},{:e},{:e},{:e},{:e},{:e},{:e},{:e}",
            pt.step, pt.time, t[0][0], t[1][1], t[2][2], t[0][1], t[0][2], t[1][2]
        );
    }
    write_atomic(path, s.as_bytes()).map_err(|e| anyhow!("{}: {e}", path.display()))
}

/// `grains.dump` and `contacts.dump` of a packing in `dir`.
fn write_dumps(scene: &Scene, p: &Packing, dir: &Path) -> anyhow::Result<()> {
    let mut sys = System::from_packing(p, &scene.material, 0.1 * p.max_radius());
    let mut c = Contacts::new(Hertz::from_material(&scene.material));
    sys.compute_forces(&mut c, 0.0, false);
    let mut contacts = Vec::new();
    for (k, f) in c.pair_forces().enumerate() {
        if f.norm_squared() > 0.0 {
            let pr = sys.nl.pairs[k];
            let d = sys.separation(k);
            let (i, j) = (pr.i as usize, pr.j() as usize);
            contacts.push(DumpContact {
                id1: sys.ids[i],
                id2: sys.ids[j],
                force: f,
                f_n: -f.dot(&d) / d.norm(),
                overlap: sys.radius[i] + sys.radius[j] - d.norm(),
            });
        }
    }
    let err = |e: std::io::Error| anyhow!("{}: {e}", dir.display());
    write_grains(
        &dir.join("grains.dump"),
        &sys.cell,
        &sys.ids,
        &sys.radius,
        &sys.pos,
        &sys.force,
    )
    .map_err(err)?;
    write_contacts(&dir.join("contacts.dump"), &sys.cell, &contacts).map_err(err)?;
    Ok(())
}

/// The four moduli (K, mu_ps, mu_b; affine then relaxed) of a result; NaN where missing.
pub fn moduli_of(r: &ModuliResult) -> [[f64; 3]; 2] {
    let get = |v: Option<f64>| v.unwrap_or(f64::NAN);
    let set = |s: &crate::compare::ModuliSet| [get(s.k), get(s.mu_pure_shear), get(s.mu_biaxial)];
    [set(&r.moduli.affine), set(&r.moduli.relaxed)]
}

/// The sound speeds of a packing (the paper's long-wavelength relations), m/s:
/// v_p = sqrt((K + 4/3 mu) / rho*), v_s = sqrt(mu / rho*), with rho* = phi rho_grain the packing's
/// density (Pa, kg/m^3).
pub fn sound_speeds(k: f64, mu: f64, phi: f64, rho_grain: f64) -> (f64, f64) {
    let rho = phi * rho_grain;
    (((k + 4.0 / 3.0 * mu) / rho).sqrt(), (mu / rho).sqrt())
}

/// The columns of `results.csv` (the last four, the sound speeds, appended to the older ones).
pub const RESULTS_COLUMNS: [&str; 21] = [
    "p",
    "phi",
    "z",
    "z_nr",
    "k_aff",
    "k_rel",
    "mu_ps_aff",
    "mu_ps_rel",
    "mu_b_aff",
    "mu_b_rel",
    "k_over_mu_aff",
    "k_over_mu_rel",
    "emt_k",
    "emt_mu",
    "memt_k",
    "memt_mu",
    "wall_s",
    "v_p_aff",
    "v_p_rel",
    "v_s_aff",
    "v_s_rel",
];

/// One pressure's row of `results.csv`, in [`RESULTS_COLUMNS`]' order. The sound speeds take mu
/// as the isotropic average [`mu_avg`], as K/mu does; in 2D they are not computed (NaN), and
/// the EMT columns are [`emt_pair`]'s.
pub fn results_row(scene: &Scene, row: &PressureRow) -> [f64; 21] {
    let m = &row.moduli;
    let [a, l] = moduli_of(m);
    let [(ek, emu), (mk, mmu)] = emt_pair(scene, 1.0, m);
    let (mua, mur) = (mu_avg(scene, a[1], a[2]), mu_avg(scene, l[1], l[2]));
    let rho = scene.material.density;
    let nan = (f64::NAN, f64::NAN);
    let plane = scene.grains.dim == 2;
    let (vpa, vsa) = if plane {
        nan
    } else {
        sound_speeds(a[0], mua, m.phi, rho)
    };
    let (vpr, vsr) = if plane {
        nan
    } else {
        sound_speeds(l[0], mur, m.phi, rho)
    };
    [
        m.pressure,
        m.phi,
        m.z,
        m.z_no_rattlers,
        a[0],
        l[0],
        a[1],
        l[1],
        a[2],
        l[2],
        a[0] / mua,
        l[0] / mur,
        ek,
        emu,
        mk,
        mmu,
        row.wall_s,
        vpa,
        vpr,
        vsa,
        vsr,
    ]
}

fn write_results_csv(scene: &Scene, r: &PaperResult, path: &Path) -> anyhow::Result<()> {
    let mut s = RESULTS_COLUMNS.join(",") + "\n";
    for row in &r.pressures {
        let line: Vec<String> = results_row(scene, row)
            .iter()
            .map(|v| format!("{v:e}"))
            .collect();
        s += &(line.join(",") + "\n");
    }
    write_atomic(path, s.as_bytes()).map_err(|e| anyhow!("{}: {e}", path.display()))
}

fn write_alpha_csv(scene: &Scene, r: &PaperResult, path: &Path) -> anyhow::Result<()> {
    let mut s = String::from("alpha,k_aff,k_rel,mu_b_aff,mu_b_rel,emt_k,emt_mu\n");
    for row in &r.alpha {
        let [a, l] = moduli_of(&row.moduli);
        let (ek, emu) = emt_pair(scene, row.alpha, &row.moduli)[0];
        let _ = writeln!(
            s,
            "{},{:e},{:e},{:e},{:e},{:e},{:e}",
            row.alpha, a[0], l[0], a[2], l[2], ek, emu
        );
    }
    write_atomic(path, s.as_bytes()).map_err(|e| anyhow!("{}: {e}", path.display()))
}
