//! `prepare --method minimize`: the target pressure and imbalance from re-evaluated forces, a
//! jammed packing (the exact solver's Hessian positive definite, Z without rattlers at the
//! isostatic bound at low pressure), the same bits on 1 and 2 threads and after a resumed run.

use crossdem::io::{Packing, PackingFile};
use crossdem::linear;
use crossdem::material::Material;
use crossdem::measure;
use crossdem::physics::Hertz;
use crossdem::protocol::prepare::{prepare, Method, PrepareJob, Prepared, Stage};
use crossdem::system::{Contacts, System};
use std::path::Path;

fn job(n: usize, p: f64, dir: &Path) -> PrepareJob {
    let mut j = PrepareJob::paper(n, p, 3, Method::Minimize, dir.to_path_buf());
    j.settings.tol_imbalance = 1e-10;
    j
}

fn on_threads(threads: usize, job: &PrepareJob) -> Option<Prepared> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(|| prepare(job).unwrap())
}

#[test]
fn minimize_reaches_the_target_static_and_jammed_at_10_kpa() {
    let dir = tempfile::tempdir().unwrap();
    let (n, target) = (250, 1e4);
    let done = prepare(&job(n, target, dir.path())).unwrap().unwrap();
    // re-evaluated from the file, not the minimiser's bookkeeping
    let p = Packing::read(&done.path).unwrap();
    let m = Material::default();
    let mut sys = System::from_packing(&p, &m, 0.1 * p.max_radius());
    let mut c = Contacts::new(Hertz::from_material(&m));
    sys.compute_forces(&mut c, 0.0, false);
    let s = measure::snapshot(&sys, &c);
    assert!(
        ((s.pressure - target) / target).abs() < 1e-3,
        "p {}",
        s.pressure
    );
    assert!(s.imbalance < 1e-10, "imbalance {}", s.imbalance);
    // jammed: Z without rattlers at least the isostatic count 6 (1 - 1/N') and near it at low
    // pressure, and the exact solver finds the Hessian positive definite (no floppy mode)
    let nr = (n - s.rattlers) as f64;
    assert!(
        s.z_no_rattlers >= 6.0 * (1.0 - 1.0 / nr) && s.z_no_rattlers < 6.4,
        "Z without rattlers {} ({} rattlers)",
        s.z_no_rattlers,
        s.rattlers
    );
    let k = linear::stiffness(&sys, &c).expect("a jammed packing's Hessian has a factor");
    assert!(linear::bulk(&k.relaxed) > 0.0 && linear::shear(&k.relaxed) > 0.0);
    // the packing says what the stage chose and did: Newton finished it
    let detail = &done.packing.meta["minimize"];
    let newton = detail["newton"].as_array().unwrap();
    assert!(!newton.is_empty() && newton.len() < 20, "{detail}");
    assert!(newton.last().unwrap()["merit_after"].as_f64().unwrap() < 1e-9);
    assert!(!detail["handoffs"].as_array().unwrap().is_empty());
}

#[test]
fn the_same_bits_on_one_and_two_threads_and_after_a_resumed_run() {
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let whole = on_threads(2, &job(200, 1e5, a.path())).unwrap();
    let mut first = job(200, 1e5, b.path());
    first.stop_after = Some(Stage::CompressPastRcp);
    assert!(on_threads(1, &first).is_none());
    let resumed = on_threads(1, &job(200, 1e5, b.path())).unwrap();
    let flags: Vec<bool> = resumed.stages.iter().map(|s| s.resumed).collect();
    assert_eq!(flags, [true, true, true, true, false]);
    assert_eq!(resumed.packing.pos, whole.packing.pos);
    assert_eq!(resumed.packing.cell, whole.packing.cell);
}
