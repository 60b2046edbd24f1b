//! The real YADE on the FCC crystal, against the analytic lattice sums (contact count, reference
//! stress, affine moduli with the tangential springs loaded, relaxed = affine) and against the
//! crossdem engine; on the random packing against the crossdem engine (contacts, pressure, affine
//! stress changes, relaxed moduli). A planted error (a wrong Poisson ratio in the emitted input)
//! must be caught on both; YADE's default `avoidGranularRatcheting=True` must show the predicted
//! change of the tangential stiffness.
//!
//! YADE must be installed (`apt-get install -y yade`): these tests fail, they do not skip.
//! The runs are serialised: every `yade -x` opens the local ports 9000 and 21000.

mod common;

use common::fcc::LatticeSum;
use common::packing_path;
use crossdem::codes::{yade::Yade, Job, Launcher, ReferenceCode, TestSpec};
use crossdem::compare::{ModuliResult, ModuliSet};
use crossdem::dynamics::Damping;
use crossdem::io::{Packing, PackingFile};
use crossdem::material::Material;
use crossdem::measure::contact_pairs;
use crossdem::physics::Hertz;
use crossdem::protocol::moduli::{run_moduli, ModuliSettings, RelaxChoice};
use crossdem::system::{Contacts, System};
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::sync::Mutex;

static ONE_YADE_AT_A_TIME: Mutex<()> = Mutex::new(());

fn fcc_path() -> PathBuf {
    packing_path("fcc")
}

fn require_yade() {
    common::require(&Yade);
}

fn spec(p: &Packing) -> TestSpec {
    TestSpec::for_packing(p, Material::default(), 1.0, 0.3, None)
}

fn run(p: &Packing, path: &Path, spec: &TestSpec, dir: &Path) -> ModuliResult {
    let _one = ONE_YADE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    common::moduli::run(&Yade, (p, path), spec, dir, 1)
}

/// Emit, plant `nu = 0.25` in the input (and `max_steps` relaxation steps), run and parse.
fn run_planted(p: &Packing, path: &Path, spec: &TestSpec, max_steps: u64) -> ModuliResult {
    let dir = tempfile::tempdir().unwrap();
    Yade.emit(
        &Job {
            packing: p,
            packing_path: path,
            spec,
        },
        dir.path(),
    )
    .unwrap();
    let input = dir.path().join("moduli.py");
    let text = std::fs::read_to_string(&input).unwrap();
    let budget = format!("\nMAX_STEPS = {max_steps} ");
    let planted = text
        .replacen("\nPOISSON = 0.2 ", "\nPOISSON = 0.25 ", 1)
        .replacen(&format!("\nMAX_STEPS = {} ", spec.max_steps), &budget, 1);
    assert!(
        planted.contains("\nPOISSON = 0.25 ") && planted.contains(&budget),
        "the Poisson ratio or step budget line was not found"
    );
    std::fs::write(&input, planted).unwrap();
    let _one = ONE_YADE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let log = std::fs::File::create(dir.path().join("log.txt")).unwrap();
    let status = Yade
        .command(dir.path(), &Launcher::default())
        .current_dir(dir.path())
        .stdin(Stdio::null())
        .stdout(log.try_clone().unwrap())
        .stderr(log)
        .status()
        .expect("start yade");
    assert!(status.success(), "yade failed on the planted input");
    Yade.parse(
        dir.path(),
        &Job {
            packing: p,
            packing_path: path,
            spec,
        },
    )
    .unwrap()
}

/// crossdem's own tests on the same packing with the same spec and the same relaxation as YADE's
/// (local damping 0.7). With friction the relaxed state depends on the path: crossdem's default
/// FIRE can end elsewhere (on one jammed packing it opened 5 contacts in pure shear and gave a
/// relaxed mu 10 % above both damped runs, which agree to 1e-6).
fn crossdem(p: &Packing, path: &Path, spec: &TestSpec) -> ModuliResult {
    let settings = ModuliSettings::new(
        *spec,
        RelaxChoice::Damped(Damping::Local { coefficient: 0.7 }),
    );
    run_moduli(p, path, &settings)
        .expect("crossdem moduli")
        .result
}

/// What the lattice sums (`tests/common/fcc.rs`) say of the FCC crystal of `crossdem fcc`: every
/// grain has 12 contacts of overlap delta along the (110) directions.
struct Lattice {
    pressure: f64,
    affine: ModuliSet,
    normal_only_m: f64,
    /// The tangential part of the uniaxial modulus.
    tangential_m: f64,
}

fn lattice(p: &Packing, spec: &TestSpec) -> Lattice {
    let m = &spec.material;
    let sum = LatticeSum::of(p, m, spec.alpha);
    let affine = sum.affine_moduli(spec.strain);
    let normal_only_m = LatticeSum::of(p, m, 0.0)
        .affine_moduli(spec.strain)
        .m
        .unwrap();
    Lattice {
        pressure: sum.stress().trace() / 3.0,
        tangential_m: affine.m.unwrap() - normal_only_m,
        affine,
        normal_only_m,
    }
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// Every way a YADE result on the FCC crystal can disagree with the lattice sums (empty: none).
fn fcc_failures(r: &ModuliResult, lat: &Lattice) -> Vec<String> {
    let mut bad = Vec::new();
    let mut check = |ok: bool, what: String| {
        if !ok {
            bad.push(what);
        }
    };
    check(r.contacts == 648, format!("contacts {} != 648", r.contacts));
    for i in 0..3 {
        for j in 0..3 {
            let want = if i == j { lat.pressure } else { 0.0 };
            check(
                (r.stress[i][j] - want).abs() <= 1e-9 * lat.pressure,
                format!("stress[{i}][{j}] = {} != {want}", r.stress[i][j]),
            );
        }
    }
    let pairs = [
        ("M", r.moduli.affine.m, lat.affine.m),
        ("K", r.moduli.affine.k, lat.affine.k),
        (
            "mu_pure_shear",
            r.moduli.affine.mu_pure_shear,
            lat.affine.mu_pure_shear,
        ),
        (
            "mu_biaxial",
            r.moduli.affine.mu_biaxial,
            lat.affine.mu_biaxial,
        ),
    ];
    for (name, got, want) in pairs {
        let (got, want) = (got.unwrap(), want.unwrap());
        check(
            rel(got, want) <= 1e-3,
            format!("affine {name} = {got:e}, lattice sum {want:e}"),
        );
    }
    let a = &r.moduli.affine;
    let z = &r.moduli.relaxed;
    for (name, x, y) in [
        ("M", a.m, z.m),
        ("K", a.k, z.k),
        ("mu_pure_shear", a.mu_pure_shear, z.mu_pure_shear),
        ("mu_biaxial", a.mu_biaxial, z.mu_biaxial),
    ] {
        let (x, y) = (x.unwrap(), y.unwrap());
        check(
            rel(y, x) <= 1e-9,
            format!("relaxed {name} = {y:e} != affine {x:e}"),
        );
    }
    // The tangential springs were loaded: far from the normal-springs-only value.
    check(
        rel(a.m.unwrap(), lat.normal_only_m) > 0.1,
        format!(
            "affine M = {:e} is the normal-springs-only value {:e}",
            a.m.unwrap(),
            lat.normal_only_m
        ),
    );
    check(
        r.extra["converged"] == true,
        "a relaxation did not converge".into(),
    );
    bad
}

#[test]
fn fcc_matches_the_lattice_sums() {
    require_yade();
    let p = Packing::read(&fcc_path()).unwrap();
    let s = spec(&p);
    let dir = tempfile::tempdir().unwrap();
    let r = run(&p, &fcc_path(), &s, dir.path());
    let lat = lattice(&p, &s);
    let bad = fcc_failures(&r, &lat);
    assert!(bad.is_empty(), "YADE on FCC: {bad:#?}");
    let c = crossdem(&p, &fcc_path(), &s);
    let bad = crossdem_failures(&r, &c, 1e-6, false);
    assert!(bad.is_empty(), "YADE against crossdem on FCC: {bad:#?}");
    assert_eq!(r.code_version, "2023.02a");
    // Our Love-Weber sum is YADE's own -utils.getStress(), and the affine map was exact.
    assert!(r.extra["getstress_mismatch"].as_f64().unwrap() < 1e-12);
    assert!(r.extra["affine_map_error"].as_f64().unwrap() < 1e-14);
    let t = r.tests.uniaxial.as_ref().unwrap();
    assert_eq!(t.relax_steps, 0, "FCC needs no relaxation");
    assert!(t.residual < s.tol);
}

#[test]
fn a_wrong_poisson_ratio_in_the_input_is_caught() {
    require_yade();
    let p = Packing::read(&fcc_path()).unwrap();
    let s = spec(&p);
    let r = run_planted(&p, &fcc_path(), &s, s.max_steps);
    let bad = fcc_failures(&r, &lattice(&p, &s));
    assert!(
        bad.iter().any(|b| b.starts_with("stress[0][0]")),
        "nu = 0.25 went unnoticed: {bad:#?}"
    );
    assert!(bad.iter().any(|b| b.starts_with("affine M")), "{bad:#?}");
}

#[test]
fn yade_default_ratcheting_scales_the_tangential_increment() {
    require_yade();
    let p = Packing::read(&fcc_path()).unwrap();
    let s = spec(&p);
    let mut sr = s;
    sr.yade_ratcheting = true;
    let (d1, d2) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let textbook = run(&p, &fcc_path(), &s, d1.path());
    let ratchet = run(&p, &fcc_path(), &sr, d2.path());
    assert_eq!(ratchet.extra["yade_avoid_granular_ratcheting"], true);
    // avoidGranularRatcheting=True multiplies each tangential increment by (R1+R2)/(R1+R2-delta):
    // only the tangential part of M changes, by delta/(2r - delta).
    let lat = lattice(&p, &s);
    let r = p.radius[0];
    let l = p.cell.matrix()[(0, 0)] / 3.0 / 2f64.sqrt();
    let want = lat.tangential_m * (2.0 * r / l - 1.0);
    let got = ratchet.moduli.affine.m.unwrap() - textbook.moduli.affine.m.unwrap();
    assert!(
        rel(got, want) < 0.02,
        "ratcheting changed M by {got:e}, expected {want:e}"
    );
    assert_eq!(ratchet.stress, textbook.stress);
}

/// Every way a YADE result disagrees with crossdem's (empty: none): contacts, pressure to 1e-9,
/// every affine stress change to `affine_tol` of the largest component of crossdem's, and with
/// `relaxed` the relaxed K and both mu to 1 %.
fn crossdem_failures(
    y: &ModuliResult,
    c: &ModuliResult,
    affine_tol: f64,
    relaxed: bool,
) -> Vec<String> {
    let mut bad = Vec::new();
    if y.contacts != c.contacts {
        bad.push(format!(
            "contacts {} != crossdem {}",
            y.contacts, c.contacts
        ));
    }
    if rel(y.pressure, c.pressure) > 1e-9 {
        bad.push(format!(
            "pressure {} != crossdem {} ({:.1e})",
            y.pressure,
            c.pressure,
            rel(y.pressure, c.pressure)
        ));
    }
    let pick = |r: &ModuliResult| {
        [
            ("uniaxial", r.tests.uniaxial.clone().unwrap()),
            ("pure_shear", r.tests.pure_shear.clone().unwrap()),
            ("biaxial", r.tests.biaxial.clone().unwrap()),
        ]
    };
    for ((name, ty), (_, tc)) in pick(y).into_iter().zip(pick(c)) {
        let scale = tc
            .affine_dstress
            .iter()
            .flatten()
            .fold(0.0f64, |m, x| m.max(x.abs()));
        let diff = ty
            .affine_dstress
            .iter()
            .flatten()
            .zip(tc.affine_dstress.iter().flatten())
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        if diff > affine_tol * scale {
            bad.push(format!(
                "{name}: affine dstress differs by {:.2e} of crossdem's",
                diff / scale
            ));
        }
    }
    if relaxed {
        let (a, b) = (&y.moduli.relaxed, &c.moduli.relaxed);
        for (name, x, z) in [
            ("K", a.k, b.k),
            ("mu_pure_shear", a.mu_pure_shear, b.mu_pure_shear),
            ("mu_biaxial", a.mu_biaxial, b.mu_biaxial),
        ] {
            let (x, z) = (x.unwrap(), z.unwrap());
            if rel(x, z) > 0.01 {
                bad.push(format!("relaxed {name} = {x:e}, crossdem {z:e}"));
            }
        }
    }
    bad
}
/// The touching pairs of a packing by crossdem's engine, as (i, j) with i < j, sorted.
fn crossdem_pairs(p: &Packing, spec: &TestSpec) -> Vec<(usize, usize)> {
    let mut sys = System::from_packing(p, &spec.material, spec.skin);
    let mut c = Contacts::new(Hertz::from_material(&spec.material));
    sys.compute_forces(&mut c, 0.0, false);
    let mut pairs: Vec<(usize, usize)> = contact_pairs(&sys, &c)
        .into_iter()
        .map(|(i, j)| (i.min(j), i.max(j)))
        .collect();
    pairs.sort_unstable();
    pairs
}

fn random500() -> (PathBuf, Packing, TestSpec) {
    let path = packing_path("random500");
    let p = Packing::read(&path).expect("reference_inputs/packings/random500.csv");
    let s = spec(&p);
    (path, p, s)
}

#[test]
fn random_packing_matches_crossdem() {
    require_yade();
    let (path, p, s) = random500();
    let dir = tempfile::tempdir().unwrap();
    let y = run(&p, &path, &s, dir.path());
    let c = crossdem(&p, &path, &s);
    let bad = crossdem_failures(&y, &c, 2e-3, true);
    assert!(
        bad.is_empty(),
        "YADE against crossdem on random500: {bad:#?}"
    );
    // The same pairs, not only as many.
    let text = std::fs::read_to_string(dir.path().join("contacts.txt")).unwrap();
    let yade_pairs: Vec<(usize, usize)> = text
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| {
            let mut it = l.split_whitespace().map(|x| x.parse::<usize>().unwrap());
            (it.next().unwrap(), it.next().unwrap())
        })
        .collect();
    assert_eq!(yade_pairs, crossdem_pairs(&p, &s));
    assert_eq!(
        y.extra["converged"], true,
        "a YADE relaxation did not converge"
    );
}

#[test]
fn a_wrong_poisson_ratio_on_the_random_packing_is_caught() {
    require_yade();
    let (path, p, s) = random500();
    // The pressure and the affine stresses show it; one relaxation step is enough to run.
    let y = run_planted(&p, &path, &s, 1);
    let c = crossdem(&p, &path, &s);
    let bad = crossdem_failures(&y, &c, 2e-3, false);
    assert!(
        bad.iter().any(|b| b.starts_with("pressure")),
        "nu = 0.25 went unnoticed: {bad:#?}"
    );
    assert!(bad.iter().any(|b| b.contains("affine dstress")), "{bad:#?}");
}
