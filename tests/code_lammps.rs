#![allow(clippy::neg_cmp_op_on_partial_ord)] // `!(x <= tol)` also fails on NaN, which is the point
//! The real LAMMPS (`lmp`) on the crossdem protocol: the FCC crystal against its lattice sum (serial,
//! two MPI processes, frictionless), the random 500-grain packing against the crossdem engine, and
//! a planted wrong Poisson ratio that both sets of checks must catch. LAMMPS must be installed
//! (apt-get install -y lammps): these tests fail, not skip, without it.

mod common;

use common::fcc::LatticeSum;
use common::packing_path;
use crossdem::codes::lammps::output::read_contacts;
use crossdem::codes::lammps::Lammps;
use crossdem::codes::{Job, Launcher, ReferenceCode, TestSpec};
use crossdem::compare::{ModuliResult, ModuliSet};
use crossdem::dynamics::Damping;
use crossdem::io::{Packing, PackingFile};
use crossdem::material::Material;
use crossdem::physics::Hertz;
use crossdem::protocol::moduli::{run_moduli, ModuliSettings, RelaxChoice};
use crossdem::system::{Contacts, System};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Stdio;

fn fcc_path() -> PathBuf {
    packing_path("fcc")
}

fn require_lammps() {
    common::require(&Lammps);
}

/// `x <= limit`, false when either is NaN (so a missing number fails a check).
fn within(x: f64, limit: f64) -> bool {
    x <= limit
}

fn pairs(m: &ModuliSet) -> [(&'static str, Option<f64>); 4] {
    [
        ("M", m.m),
        ("K", m.k),
        ("mu_pure_shear", m.mu_pure_shear),
        ("mu_biaxial", m.mu_biaxial),
    ]
}

/// Every way a LAMMPS result on the FCC crystal differs from the lattice sum (empty: none).
fn fcc_failures(r: &ModuliResult, p: &Packing, alpha: f64) -> Vec<String> {
    let mut bad = Vec::new();
    let lat = LatticeSum::of(p, &Material::default(), alpha);
    if r.contacts != 648 || r.z != 12.0 {
        bad.push(format!(
            "contacts {} (z {}), expected 648 (z 12)",
            r.contacts, r.z
        ));
    }
    let s0 = lat.stress();
    let p0 = s0.trace() / 3.0;
    let mut worst: f64 = 0.0;
    for i in 0..3 {
        for j in 0..3 {
            worst = worst.max((r.stress[i][j] - s0[(i, j)]).abs() / p0);
        }
    }
    if worst > 1e-9 {
        bad.push(format!(
            "stress differs from the lattice value by {worst:e} of p"
        ));
    }
    let want = lat.affine_moduli(r.strain);
    for ((name, got), (_, exp)) in pairs(&r.moduli.affine).into_iter().zip(pairs(&want)) {
        let (g, x) = (got.unwrap_or(f64::NAN), exp.unwrap());
        // the lattice sum is exact to first order: LAMMPS agrees far better than the 1e-3 asked
        if !within((g - x).abs(), 1e-6 * x.abs()) {
            bad.push(format!("affine {name} = {g:e}, lattice sum {x:e}"));
        }
    }
    for ((name, aff), (_, rel)) in pairs(&r.moduli.affine)
        .into_iter()
        .zip(pairs(&r.moduli.relaxed))
    {
        let (a, b) = (aff.unwrap_or(f64::NAN), rel.unwrap_or(f64::NAN));
        if !within((a - b).abs(), 1e-6 * a.abs()) {
            bad.push(format!("relaxed {name} = {b:e} differs from affine {a:e}"));
        }
    }
    let v = r.extra["virial_check"].as_f64().unwrap_or(f64::NAN);
    if !within(v, 1e-10) {
        bad.push(format!("pair/local and the virial disagree by {v:e}"));
    }
    bad
}

fn fcc_spec(p: &Packing, alpha: f64) -> TestSpec {
    TestSpec::for_packing(p, Material::default(), alpha, 0.3, None)
}

fn run_fcc(alpha: f64, np: usize) -> (ModuliResult, Packing) {
    require_lammps();
    let path = fcc_path();
    let p = Packing::read(&path).unwrap();
    let spec = fcc_spec(&p, alpha);
    let dir = tempfile::tempdir().unwrap();
    let r = common::moduli::run(&Lammps, (&p, &path), &spec, dir.path(), np);
    (r, p)
}

#[test]
fn fcc_with_friction_matches_the_lattice_sum() {
    let (r, p) = run_fcc(1.0, 1);
    let bad = fcc_failures(&r, &p, 1.0);
    assert!(bad.is_empty(), "{}", bad.join("\n"));
    assert_eq!(r.code, "lammps");
    assert!(
        r.code_version.contains("20"),
        "version {:?}",
        r.code_version
    );
    let t = r.tests.pure_shear.as_ref().unwrap();
    assert!(t.residual < 1e-8 && t.extra["converged"] == true);
}

#[test]
fn fcc_on_two_mpi_processes_matches_the_lattice_sum() {
    let (r, p) = run_fcc(1.0, 2);
    let bad = fcc_failures(&r, &p, 1.0);
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

#[test]
fn fcc_frictionless_relaxed_by_fire_matches_the_lattice_sum() {
    let (r, p) = run_fcc(0.0, 1);
    assert_eq!(r.extra["relax_method"], "fire");
    let bad = fcc_failures(&r, &p, 0.0);
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

/// Emit, replace the Poisson ratio 0.2 of the emitted law by 0.25, run LAMMPS and parse.
fn run_planted(path: &Path, p: &Packing, spec: &TestSpec) -> ModuliResult {
    require_lammps();
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    Lammps
        .emit(
            &Job {
                packing: p,
                packing_path: path,
                spec,
            },
            d,
        )
        .unwrap();
    let setup = std::fs::read_to_string(d.join("setup.lmp")).unwrap();
    let planted = setup.replace(
        "hertz/material 6.96e10 0 2e-1",
        "hertz/material 6.96e10 0 2.5e-1",
    );
    assert_ne!(
        planted, setup,
        "the Poisson ratio was not found in setup.lmp"
    );
    std::fs::write(d.join("setup.lmp"), planted).unwrap();
    let log = std::fs::File::create(d.join("log.txt")).unwrap();
    let status = Lammps
        .command(d, &Launcher::default())
        .current_dir(d)
        .stdin(Stdio::null())
        .stdout(log.try_clone().unwrap())
        .stderr(log)
        .status()
        .unwrap();
    assert!(status.success());
    Lammps
        .parse(
            d,
            &Job {
                packing: p,
                packing_path: path,
                spec,
            },
        )
        .unwrap()
}

#[test]
fn a_wrong_poisson_ratio_in_the_input_is_caught() {
    let path = fcc_path();
    let p = Packing::read(&path).unwrap();
    let r = run_planted(&path, &p, &fcc_spec(&p, 1.0));
    let bad = fcc_failures(&r, &p, 1.0);
    assert!(
        bad.iter().any(|b| b.starts_with("stress")),
        "not caught: {bad:?}"
    );
    assert!(bad.iter().any(|b| b.starts_with("affine K")), "{bad:?}");
}

/// The contacts of the packing as crossdem finds them (packing indices, lower first, sorted).
fn crossdem_contacts(p: &Packing, spec: &TestSpec) -> Vec<(usize, usize)> {
    let mut sys = System::from_packing(p, &spec.material, spec.skin);
    let mut c = Contacts::new(Hertz::from_material(&spec.material));
    sys.compute_forces(&mut c, spec.dt, false);
    let mut v: Vec<(usize, usize)> = crossdem::measure::contact_pairs(&sys, &c)
        .into_iter()
        .map(|(i, j)| (i.min(j), i.max(j)))
        .collect();
    v.sort_unstable();
    v
}

/// The contacts LAMMPS listed in the reference state of a run directory.
fn lammps_contacts(dir: &Path, p: &Packing) -> Vec<(usize, usize)> {
    let index: HashMap<u64, usize> = p.ids.iter().enumerate().map(|(k, id)| (*id, k)).collect();
    let mut v: Vec<(usize, usize)> = read_contacts(&dir.join("contacts_reference_state.txt"))
        .unwrap()
        .iter()
        .map(|c| {
            let (i, j) = (index[&c.ids.0], index[&c.ids.1]);
            (i.min(j), i.max(j))
        })
        .collect();
    v.sort_unstable();
    v
}

/// Every way a LAMMPS result differs from crossdem's on the same packing (empty: none).
fn random_failures(l: &ModuliResult, c: &ModuliResult) -> Vec<String> {
    let mut bad = Vec::new();
    if l.contacts != c.contacts || l.rattlers != c.rattlers {
        bad.push(format!(
            "contacts {} rattlers {}, crossdem {} and {}",
            l.contacts, l.rattlers, c.contacts, c.rattlers
        ));
    }
    let dp = (l.pressure - c.pressure).abs() / c.pressure;
    if !within(dp, 1e-9) {
        bad.push(format!(
            "pressure {:e} vs {:e} ({dp:e})",
            l.pressure, c.pressure
        ));
    }
    let tests = |r: &ModuliResult| {
        [
            r.tests.uniaxial.clone(),
            r.tests.pure_shear.clone(),
            r.tests.biaxial.clone(),
        ]
    };
    for (k, (tl, tc)) in tests(l).into_iter().zip(tests(c)).enumerate() {
        let (tl, tc) = (tl.unwrap(), tc.unwrap());
        let scale = tc
            .affine_dstress
            .iter()
            .flatten()
            .fold(0.0f64, |m, x| m.max(x.abs()));
        let mut diff: f64 = 0.0;
        for i in 0..3 {
            for j in 0..3 {
                diff = diff.max((tl.affine_dstress[i][j] - tc.affine_dstress[i][j]).abs());
            }
        }
        if !within(diff, 2e-3 * scale) {
            bad.push(format!(
                "test {k}: affine stress change differs by {:e} of it",
                diff / scale
            ));
        }
    }
    let (ml, mc) = (&l.moduli.relaxed, &c.moduli.relaxed);
    for (name, a, b) in [
        ("K", ml.k, mc.k),
        ("mu_pure_shear", ml.mu_pure_shear, mc.mu_pure_shear),
        ("mu_biaxial", ml.mu_biaxial, mc.mu_biaxial),
    ] {
        let (a, b) = (a.unwrap_or(f64::NAN), b.unwrap());
        if !within((a - b).abs(), 0.01 * b.abs()) {
            bad.push(format!("relaxed {name} = {a:e}, crossdem {b:e}"));
        }
    }
    bad
}

fn random_spec(p: &Packing) -> TestSpec {
    TestSpec::for_packing(p, Material::default(), 1.0, 0.3, None)
}

/// crossdem's own result on the packing, relaxed by local damping as for any frictional law.
fn crossdem_result(p: &Packing, path: &Path, spec: &TestSpec) -> ModuliResult {
    let settings = ModuliSettings::new(
        *spec,
        RelaxChoice::Damped(Damping::Local { coefficient: 0.7 }),
    );
    run_moduli(p, path, &settings).unwrap().result
}

#[test]
fn random500_with_friction_agrees_with_crossdem() {
    require_lammps();
    let path = packing_path("random500");
    let p = Packing::read(&path).unwrap();
    let spec = random_spec(&p);
    let dir = tempfile::tempdir().unwrap();
    let l = common::moduli::run(&Lammps, (&p, &path), &spec, dir.path(), 1);
    let c = crossdem_result(&p, &path, &spec);
    assert_eq!(
        lammps_contacts(dir.path(), &p),
        crossdem_contacts(&p, &spec)
    );
    let bad = random_failures(&l, &c);
    assert!(bad.is_empty(), "{}", bad.join("\n"));
    for t in [&l.tests.uniaxial, &l.tests.pure_shear, &l.tests.biaxial] {
        assert!(t.as_ref().unwrap().residual < spec.tol);
    }

    // the same packing with a wrong Poisson ratio planted in the input must fail these checks
    let planted = run_planted(&path, &p, &spec);
    let bad = random_failures(&planted, &c);
    assert!(
        bad.iter().any(|b| b.starts_with("pressure")),
        "not caught: {bad:?}"
    );
}
