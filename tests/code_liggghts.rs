//! LIGGGHTS-PUBLIC 3.8 itself on the moduli tests. These run the real program: when `liggghts`
//! is not on PATH they fail (install it with `apt-get install -y liggghts`), they never skip.
//!
//! On the FCC crystal every answer is known: the stress and the affine stress changes follow from
//! a lattice sum over the crystal's contacts (`tests/common/fcc.rs`: from the law, first order in
//! the strain with the geometric terms of the Cauchy stress), and FCC is centro-symmetric, so the
//! relaxed response equals the affine one.

mod common;

use common::fcc::LatticeSum;
use common::packing_path;
use crossdem::codes::liggghts::{Liggghts, INPUT};
use crossdem::codes::{Job, Launcher, ReferenceCode, TestSpec};
use crossdem::compare::ModuliResult;
use crossdem::io::{Packing, PackingFile};
use crossdem::material::Material;
use crossdem::protocol::moduli::{run_moduli, ModuliSettings, RelaxChoice};
use nalgebra::{Matrix3, Vector3};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

fn fcc_path() -> PathBuf {
    packing_path("fcc")
}

fn fcc() -> Packing {
    Packing::read(&fcc_path()).expect("the committed FCC packing")
}

fn run(p: &Packing, spec: &TestSpec, dir: &Path, np: usize) -> ModuliResult {
    common::moduli::run(&Liggghts, (p, &fcc_path()), spec, dir, np)
}

fn sym(m: &Matrix3<f64>) -> Matrix3<f64> {
    (m + m.transpose()) * 0.5
}

fn mat(t: &[[f64; 3]; 3]) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| t[i][j])
}

/// Every FCC check of the issue; the failures, empty when all pass.
fn fcc_failures(r: &ModuliResult, p: &Packing, alpha: f64) -> Vec<String> {
    let lat = LatticeSum::of(p, &Material::default(), alpha);
    let mut bad = Vec::new();
    if r.contacts != 648 || lat.contacts() != 648 {
        bad.push(format!(
            "contacts: LIGGGHTS {}, lattice {}, expected 648",
            r.contacts,
            lat.contacts()
        ));
    }
    let stress = lat.stress();
    let p0 = stress.trace() / 3.0;
    let dev = (mat(&r.stress) - stress).abs().max() / p0;
    eprintln!("stress: p = {p0:e} Pa, largest deviation {dev:e} of p");
    if dev > 1e-9 {
        bad.push(format!(
            "stress differs from the lattice value by {dev:e} of p"
        ));
    }
    // per unit strain: the lattice sum is linear in the strain
    let uni = Matrix3::from_diagonal(&Vector3::new(1.0, 0.0, 0.0));
    let bi = Matrix3::from_diagonal(&Vector3::new(-1.0, 1.0, 0.0));
    let (u, b) = (
        sym(&lat.affine_dstress(&uni)),
        sym(&lat.affine_dstress(&bi)),
    );
    let want = [
        ("M", u[(0, 0)], r.moduli.affine.m),
        ("K", u.trace() / 3.0, r.moduli.affine.k),
        (
            "mu_biaxial",
            (b[(1, 1)] - b[(0, 0)]) / 4.0,
            r.moduli.affine.mu_biaxial,
        ),
    ];
    for (name, exact, got) in want {
        let got = got.unwrap_or(f64::NAN);
        let rel = (got / exact - 1.0).abs();
        eprintln!("affine {name}: LIGGGHTS {got:e} Pa, lattice {exact:e} Pa, rel {rel:e}");
        if rel.is_nan() || rel >= 1e-3 {
            bad.push(format!(
                "affine {name} = {got:e} Pa, lattice sum {exact:e} Pa (rel {rel:e})"
            ));
        }
    }
    for (name, t) in [
        ("uniaxial", &r.tests.uniaxial),
        ("biaxial", &r.tests.biaxial),
    ] {
        let Some(t) = t else {
            bad.push(format!("no {name} test"));
            continue;
        };
        let (a, x) = (mat(&t.affine_dstress), mat(&t.relaxed_dstress));
        let rel = (x - a).norm() / a.norm();
        if rel.is_nan() || rel >= 1e-9 {
            bad.push(format!("{name}: relaxed differs from affine by {rel:e}"));
        }
    }
    bad
}

fn assert_common(r: &ModuliResult) {
    assert!(
        r.code_version.starts_with("LIGGGHTS-PUBLIC 3.8"),
        "version {:?}",
        r.code_version
    );
    assert!(r.tests.pure_shear.is_none());
    assert!(r.moduli.affine.mu_pure_shear.is_none() && r.moduli.relaxed.mu_pure_shear.is_none());
    let why = r.unavailable["pure_shear"].as_str().unwrap();
    assert!(why.contains("triclinic"), "{why}");
}

/// The FCC crystal at `alpha` (friction 0.3) in one process: the result, checked against the
/// lattice sum, and its spec.
fn fcc_matching_the_lattice_sum(alpha: f64) -> (ModuliResult, TestSpec) {
    let p = fcc();
    let spec = TestSpec::for_packing(&p, Material::default(), alpha, 0.3, None);
    let dir = tempfile::tempdir().unwrap();
    let r = run(&p, &spec, dir.path(), 1);
    assert_common(&r);
    let bad = fcc_failures(&r, &p, alpha);
    assert!(bad.is_empty(), "{bad:#?}");
    (r, spec)
}

#[test]
fn fcc_frictional_matches_the_lattice_sum() {
    let (r, spec) = fcc_matching_the_lattice_sum(1.0);
    let t = r.tests.uniaxial.as_ref().unwrap();
    assert!(t.residual < spec.tol && t.relax_steps == 0, "{t:?}");
}

#[test]
fn fcc_frictionless_matches_the_lattice_sum() {
    fcc_matching_the_lattice_sum(0.0);
}

#[test]
fn two_mpi_processes_give_the_serial_answer() {
    let p = fcc();
    let spec = TestSpec::for_packing(&p, Material::default(), 1.0, 0.3, None);
    let (d1, d2) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let serial = run(&p, &spec, d1.path(), 1);
    let mpi = run(&p, &spec, d2.path(), 2);
    assert!(
        std::fs::read_to_string(d2.path().join("log.liggghts"))
            .unwrap()
            .contains("on 2 procs"),
        "the run did not use two processes"
    );
    assert_eq!(serial.contacts, mpi.contacts);
    let close = |a: &[[f64; 3]; 3], b: &[[f64; 3]; 3], scale: f64| {
        (mat(a) - mat(b)).abs().max() <= 1e-9 * scale
    };
    assert!(close(&serial.stress, &mpi.stress, serial.pressure));
    for (s, m) in [
        (&serial.tests.uniaxial, &mpi.tests.uniaxial),
        (&serial.tests.biaxial, &mpi.tests.biaxial),
    ] {
        let (s, m) = (s.as_ref().unwrap(), m.as_ref().unwrap());
        let scale = mat(&s.affine_dstress).abs().max();
        assert!(close(&s.affine_dstress, &m.affine_dstress, scale));
        assert!(close(&s.relaxed_dstress, &m.relaxed_dstress, scale));
    }
}

/// Emit a run directory, replace nu = 0.2 by 0.25 in its input and run LIGGGHTS on it.
fn plant_poisson_and_run(p: &Packing, path: &Path, spec: &TestSpec, dir: &Path) {
    Liggghts
        .emit(
            &Job {
                packing: p,
                packing_path: path,
                spec,
            },
            dir,
        )
        .unwrap();
    let input = dir.join(INPUT);
    let text = std::fs::read_to_string(&input).unwrap();
    let line = "variable        nu equal 0.2\n";
    assert!(text.contains(line), "the input sets nu on one line");
    std::fs::write(
        &input,
        text.replace(line, "variable        nu equal 0.25\n"),
    )
    .unwrap();
    let log = std::fs::File::create(dir.join("log.txt")).unwrap();
    let status = Liggghts
        .command(dir, &Launcher::default())
        .current_dir(dir)
        .stdout(log.try_clone().unwrap())
        .stderr(log)
        .status()
        .expect("liggghts must be installed (apt-get install -y liggghts)");
    assert!(status.success(), "LIGGGHTS failed on the planted input");
}

#[test]
fn a_wrong_poisson_ratio_in_the_input_fails_the_checks() {
    let p = fcc();
    let spec = TestSpec::for_packing(&p, Material::default(), 1.0, 0.3, None);
    let dir = tempfile::tempdir().unwrap();
    plant_poisson_and_run(&p, &fcc_path(), &spec, dir.path());
    let r = Liggghts
        .parse(
            dir.path(),
            &Job {
                packing: &p,
                packing_path: &fcc_path(),
                spec: &spec,
            },
        )
        .unwrap();
    let bad = fcc_failures(&r, &p, 1.0);
    assert!(
        bad.iter().any(|b| b.starts_with("stress differs"))
            && bad.iter().any(|b| b.starts_with("affine M")),
        "a planted nu = 0.25 went unnoticed: {bad:#?}"
    );
}
// ---- the canonical random packing against the crossdem engine

fn random_path() -> PathBuf {
    packing_path("random500")
}

fn random_spec(p: &Packing) -> TestSpec {
    TestSpec::for_packing(p, Material::default(), 1.0, 0.3, None)
}

/// crossdem's own moduli on the random packing, computed once for all tests of this file.
fn crossdem_random() -> &'static ModuliResult {
    static RESULT: OnceLock<ModuliResult> = OnceLock::new();
    RESULT.get_or_init(|| {
        let p = Packing::read(&random_path()).expect("the committed random packing");
        let settings = ModuliSettings::new(random_spec(&p), RelaxChoice::Auto);
        run_moduli(&p, &random_path(), &settings)
            .expect("crossdem moduli")
            .result
    })
}

/// The checks of a LIGGGHTS result against crossdem's on the same packing.
fn random_failures(lig: &ModuliResult, cd: &ModuliResult) -> Vec<String> {
    let mut bad = Vec::new();
    if (lig.contacts, lig.rattlers) != (cd.contacts, cd.rattlers)
        || lig.z_no_rattlers != cd.z_no_rattlers
    {
        bad.push(format!(
            "contacts/rattlers/Z: LIGGGHTS {} {} {}, crossdem {} {} {}",
            lig.contacts,
            lig.rattlers,
            lig.z_no_rattlers,
            cd.contacts,
            cd.rattlers,
            cd.z_no_rattlers
        ));
    }
    let dp = (lig.pressure / cd.pressure - 1.0).abs();
    eprintln!(
        "pressure: LIGGGHTS {:e} Pa, crossdem {:e} Pa, rel {dp:e}",
        lig.pressure, cd.pressure
    );
    if dp.is_nan() || dp >= 1e-9 {
        bad.push(format!("pressure differs by {dp:e}"));
    }
    for (name, l, c) in [
        ("uniaxial", &lig.tests.uniaxial, &cd.tests.uniaxial),
        ("biaxial", &lig.tests.biaxial, &cd.tests.biaxial),
    ] {
        let (Some(l), Some(c)) = (l, c) else {
            bad.push(format!("{name}: a test is missing"));
            continue;
        };
        let (a, b) = (mat(&l.affine_dstress), mat(&c.affine_dstress));
        let rel = (a - b).abs().max() / b.abs().max();
        eprintln!(
            "{name}: affine stress change differs by {rel:e} of crossdem's largest component"
        );
        if rel.is_nan() || rel >= 2e-3 {
            bad.push(format!("{name}: affine stress change differs by {rel:e}"));
        }
        if l.residual >= 1e-8 {
            bad.push(format!("{name}: not relaxed, residual {:e}", l.residual));
        }
    }
    for (name, l, c) in [
        ("K", lig.moduli.relaxed.k, cd.moduli.relaxed.k),
        (
            "mu_biaxial",
            lig.moduli.relaxed.mu_biaxial,
            cd.moduli.relaxed.mu_biaxial,
        ),
    ] {
        let (l, c) = (l.unwrap_or(f64::NAN), c.unwrap_or(f64::NAN));
        let rel = (l / c - 1.0).abs();
        eprintln!("relaxed {name}: LIGGGHTS {l:e} Pa, crossdem {c:e} Pa, rel {rel:e}");
        if rel.is_nan() || rel >= 1e-2 {
            bad.push(format!(
                "relaxed {name} = {l:e} Pa, crossdem {c:e} Pa (rel {rel:e})"
            ));
        }
    }
    bad
}

#[test]
fn random_packing_matches_crossdem() {
    let p = Packing::read(&random_path()).expect("the committed random packing");
    let spec = random_spec(&p);
    let dir = tempfile::tempdir().unwrap();
    let r = common::moduli::run(&Liggghts, (&p, &random_path()), &spec, dir.path(), 1);
    assert_common(&r);
    let bad = random_failures(&r, crossdem_random());
    assert!(bad.is_empty(), "{bad:#?}");
}

#[test]
fn a_wrong_poisson_ratio_fails_the_random_packing_checks() {
    let p = Packing::read(&random_path()).expect("the committed random packing");
    let spec = random_spec(&p);
    let dir = tempfile::tempdir().unwrap();
    plant_poisson_and_run(&p, &random_path(), &spec, dir.path());
    let r = Liggghts
        .parse(
            dir.path(),
            &Job {
                packing: &p,
                packing_path: &random_path(),
                spec: &spec,
            },
        )
        .unwrap();
    let bad = random_failures(&r, crossdem_random());
    assert!(
        bad.iter().any(|b| b.starts_with("pressure"))
            && bad.iter().any(|b| b.contains("affine stress change")),
        "a planted nu = 0.25 went unnoticed: {bad:#?}"
    );
}
