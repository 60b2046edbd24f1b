//! The preparation protocol and the study: relaxation below RCP, the servo's static end state,
//! isostaticity, resumption, and every output file of `paper`.

mod common;

use common::cli::PAPER_FIGURES;
use crossdem::harness::paper::{run_paper, RESULTS_COLUMNS};
use crossdem::harness::paper_report::{write_figures, write_report};
use crossdem::harness::scene::Scene;
use crossdem::io::{Packing, PackingFile};
use crossdem::material::Material;
use crossdem::measure;
use crossdem::physics::Hertz;
use crossdem::protocol::prepare::{prepare, stage_path, Method, PrepareJob, Stage};
use crossdem::system::{Contacts, System};
use std::path::Path;

fn job(n: usize, p: f64, method: Method, dir: &Path) -> PrepareJob {
    PrepareJob::paper(n, p, 7, method, dir.to_path_buf())
}

/// Pressure, imbalance and Z without rattlers of a packing file, from freshly evaluated forces.
fn reevaluate(path: &Path) -> measure::Snapshot {
    let p = Packing::read(path).unwrap();
    let m = Material::default();
    let mut sys = System::from_packing(&p, &m, 0.1 * p.max_radius());
    let mut c = Contacts::new(Hertz::from_material(&m));
    sys.compute_forces(&mut c, 0.0, false);
    measure::snapshot(&sys, &c)
}

#[test]
fn servo_packing_is_static_at_the_target_and_isostatic() {
    let dir = tempfile::tempdir().unwrap();
    let target = 1e5;
    let done = prepare(&job(250, target, Method::Servo, dir.path()))
        .unwrap()
        .unwrap();
    // stopped below RCP, the packing relaxed to (almost) zero pressure
    let below = reevaluate(&stage_path(dir.path(), 2, "relax_below_rcp"));
    let before = reevaluate(&stage_path(dir.path(), 1, "compress"));
    assert!(below.phi < 0.63, "phi {}", below.phi);
    assert!(
        below.pressure < 1e-3 * target && before.pressure > 100.0 * below.pressure.max(1e-12),
        "p below RCP {} (before relaxing {})",
        below.pressure,
        before.pressure
    );
    // the servo's end state: re-evaluated forces, not the integrator's bookkeeping
    let s = reevaluate(&done.path);
    assert!(
        ((s.pressure - target) / target).abs() < 1e-3,
        "p {}",
        s.pressure
    );
    assert!(s.imbalance < 1e-6, "imbalance {}", s.imbalance);
    // isostaticity at low pressure, with a finite-size margin
    assert!(
        s.z_no_rattlers >= 5.85,
        "Z without rattlers {}",
        s.z_no_rattlers
    );
    let meta = &done.packing.meta;
    for key in [
        "protocol",
        "phi",
        "z",
        "z_no_rattlers",
        "pressure",
        "stress",
        "imbalance",
        "stages",
        "wall_s",
    ] {
        assert!(meta.contains_key(key), "sidecar lacks {key}");
    }
}

#[test]
fn a_stopped_run_resumes_without_redoing_its_stages() {
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let whole = prepare(&job(200, 1e6, Method::Fire, a.path()))
        .unwrap()
        .unwrap();
    let mut first = job(200, 1e6, Method::Fire, b.path());
    first.stop_after = Some(Stage::Compress);
    assert!(prepare(&first).unwrap().is_none());
    assert!(!stage_path(b.path(), 2, "relax_below_rcp").exists());
    let resumed = prepare(&job(200, 1e6, Method::Fire, b.path()))
        .unwrap()
        .unwrap();
    let flags: Vec<bool> = resumed.stages.iter().map(|s| s.resumed).collect();
    assert_eq!(flags, [true, true, false, false, false]);
    assert_eq!(resumed.stages[1].steps, whole.stages[1].steps);
    // every stage starts from its predecessor's file, so the result is the same bits
    assert_eq!(resumed.packing.pos, whole.packing.pos);
    // a stage file of another preparation is refused
    let other = job(200, 1e6, Method::Fire, b.path());
    let mut other = other;
    other.seed = 8;
    assert!(prepare(&other)
        .unwrap_err()
        .to_string()
        .contains("another preparation"));
}

#[test]
fn the_study_writes_every_file_and_they_parse() {
    let dir = tempfile::tempdir().unwrap();
    let mut scene = Scene::quick();
    scene.grains.n = 150;
    scene.study.alpha = vec![0.5, 1.0];
    let r = run_paper(&scene, dir.path(), &crossdem::progress::silent()).unwrap();
    let figs = write_figures(&scene, &r, dir.path()).unwrap();
    write_report(&scene, &r, &figs, &dir.path().join("report.md")).unwrap();
    let text = std::fs::read_to_string(dir.path().join("results.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next().unwrap(), RESULTS_COLUMNS.join(","));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 3);
    for (row, target) in rows.iter().zip(&scene.study.pressures) {
        assert_eq!(row.len(), 21);
        // the appended sound speeds: v_p^2 rho* = K + 4/3 mu, v_s^2 rho* = mu (five-mode mu)
        let rho = row[1] * scene.material.density;
        let (mua, mur) = (row[4] / row[10], row[5] / row[11]);
        assert!((row[17].powi(2) * rho / (row[4] + 4.0 / 3.0 * mua) - 1.0).abs() < 1e-12);
        assert!((row[18].powi(2) * rho / (row[5] + 4.0 / 3.0 * mur) - 1.0).abs() < 1e-12);
        assert!((row[19].powi(2) * rho / mua - 1.0).abs() < 1e-12);
        assert!((row[20].powi(2) * rho / mur - 1.0).abs() < 1e-12);
        assert!(((row[0] - target) / target).abs() < 1e-3);
        assert!(row.iter().all(|v| v.is_finite()));
    }
    let alpha = std::fs::read_to_string(dir.path().join("alpha.csv")).unwrap();
    assert_eq!(alpha.lines().count(), 3);
    let relax = std::fs::read_to_string(dir.path().join("relaxation_p1e5.csv")).unwrap();
    assert!(relax.starts_with("step,time,s_xx"));
    assert!(relax.lines().count() > 2);
    for p in ["1e5", "1e6", "1e7"] {
        let d = dir.path().join("packings").join(format!("p{p}"));
        let pk = Packing::read(&d.join("packing.csv")).unwrap();
        let grains = std::fs::read_to_string(d.join("grains.dump")).unwrap();
        assert!(grains.contains("ITEM: ATOMS id type radius x y z fx fy fz"));
        assert_eq!(grains.lines().count(), 9 + pk.len());
        let contacts = std::fs::read_to_string(d.join("contacts.dump")).unwrap();
        let m: usize = contacts.lines().nth(3).unwrap().parse().unwrap();
        assert_eq!(contacts.lines().count(), 9 + m);
    }
    for f in PAPER_FIGURES {
        for ext in ["png", "svg"] {
            let path = dir.path().join(format!("{f}.{ext}"));
            assert!(std::fs::metadata(&path).unwrap().len() > 1000, "{path:?}");
        }
    }
    let report = std::fs::read_to_string(dir.path().join("report.md")).unwrap();
    assert!(report.contains("K/mu relaxed") && report.contains("Eq. 2"));
}
