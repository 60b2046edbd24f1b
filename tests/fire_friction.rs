//! FIRE with friction (issue 22) on a packing made by `crossdem prepare` at 1 MPa (N = 500): every
//! converged FIRE and damped relaxation at tol <= 1e-6 gives the exact moduli to 1e-3, and a
//! planted drift (FIRE at its old largest step, twice the stable limit, which ends in another
//! state) is reported as not converged. See `docs/fire_friction.md`.

mod common;

use common::cli::{crossdem, succeeded};
use common::moduli::{measure, worst};
use crossdem::codes::TestSpec;
use crossdem::compare::ModuliResult;
use crossdem::dynamics::fire::FIRE_DT_MAX;
use crossdem::dynamics::watch::Watch;
use crossdem::dynamics::{relax, Control, Damping, RelaxMethod, RelaxSettings};
use crossdem::io::Packing;
use crossdem::material::Material;
use crossdem::measure::{self, symmetric};
use crossdem::physics::HertzMindlin;
use crossdem::protocol::moduli::{fire_dt_max, RelaxChoice, TestKind};
use crossdem::protocol::prepare::{prepare, Method, PrepareJob};
use crossdem::system::{Contacts, System};
use std::sync::OnceLock;

/// `crossdem prepare --n 500 --pressure 1e6 --method fire` (the defaults: seed 1, imbalance 1e-6).
fn packing() -> &'static Packing {
    static P: OnceLock<Packing> = OnceLock::new();
    P.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let job = PrepareJob::paper(500, 1e6, 1, Method::Fire, dir.path().join("p"));
        prepare(&job).expect("prepares").expect("finished").packing
    })
}

fn run(relax: RelaxChoice, tol: f64) -> ModuliResult {
    let p = packing();
    let mut spec = TestSpec::for_packing(p, Material::default(), 1.0, 0.3, None);
    spec.tol = tol;
    measure(p, spec, relax)
}

#[test]
fn converged_fire_and_damped_give_the_exact_moduli_at_1_mpa() {
    let exact = run(RelaxChoice::Exact, 1e-10);
    for tol in [1e-6, 1e-8] {
        for (name, relax) in [
            ("fire", RelaxChoice::Fire),
            (
                "damped",
                RelaxChoice::Damped(Damping::Local { coefficient: 0.7 }),
            ),
        ] {
            let r = run(relax, tol);
            let d = worst(&r.moduli.relaxed, &exact.moduli.relaxed);
            eprintln!(
                "{name} tol {tol:e}: {d:e} from exact, {:?}",
                r.extra["failures"]
            );
            // the route must converge here (a refusal would make the test vacuous)
            assert_eq!(r.extra["converged"], true, "{name} tol {tol:e}");
            assert!(d < 1e-3, "{name} tol {tol:e}: {d:e} from exact");
        }
    }
}

/// The uniaxial run at +e relaxed by FIRE with largest step `dt_max` (a multiple of the base
/// step): whether the watch saw the relaxation drift, and the relaxed signal over the affine one.
fn uniaxial_fire(dt_max: impl Fn(&TestSpec) -> f64) -> (Option<String>, f64) {
    let p = packing();
    let spec = TestSpec::for_packing(p, Material::default(), 1.0, 0.3, None);
    let m = spec.material;
    let law = HertzMindlin::from_material(&m, 1.0, 0.3);
    let mut sys = System::from_packing(p, &m, spec.skin);
    let mut c = Contacts::new(law);
    sys.compute_forces(&mut c, spec.dt, false);
    let s0 = symmetric(&measure::stress_tensor(&sys, &c));
    let mut watch = Watch::new(&measure::contact_pairs(&sys, &c));
    let eps = TestKind::Uniaxial.strain(spec.strain);
    sys.affine_strain(&mut c, &eps).unwrap();
    sys.compute_forces(&mut c, spec.dt, false);
    let affine = symmetric(&measure::stress_tensor(&sys, &c));
    let settings = RelaxSettings {
        method: RelaxMethod::Fire,
        tol: 1e-6,
        max_steps: 200_000,
        dt: spec.dt,
        fire_dt_max: dt_max(&spec),
        check_every: 10,
    };
    relax(&mut sys, &mut c, &settings, |at| {
        watch.observe(at.sys, at.contacts);
        Control::Go
    })
    .expect("no blow-up");
    let relaxed = symmetric(&measure::stress_tensor(&sys, &c));
    let work = 0.5 * (affine - s0).component_mul(&eps).sum() * sys.cell.volume();
    let ratio = (relaxed - s0).trace() / (affine - s0).trace();
    (watch.drift(work), ratio)
}

#[test]
fn a_planted_drift_is_not_converged_and_the_capped_step_does_not_drift() {
    // planted: FIRE_DT_MAX x the base step = 2 x the stable limit, above the spin modes' limit
    let (drift, ratio) = uniaxial_fire(|_| FIRE_DT_MAX);
    eprintln!("old step: relaxed / affine {ratio:.4}: {drift:?}");
    assert!(drift.is_some(), "relaxed / affine {ratio}: no drift seen");
    let (drift, ratio) = uniaxial_fire(|s| fire_dt_max(true, s));
    eprintln!("capped step: relaxed / affine {ratio:.4}");
    assert!(drift.is_none(), "{drift:?}");
    assert!(ratio > 0.5 && ratio < 1.0, "relaxed / affine {ratio}");
}

#[test]
fn speed_vs_error_rows_at_tight_tolerances_are_converged_and_exact_to_1e_3() {
    // the command, on a packing made by the `prepare` command itself
    let dir = tempfile::tempdir().unwrap();
    let bin = env!("CARGO_BIN_EXE_crossdem");
    let prepared = dir.path().join("p");
    let args = [
        "prepare",
        "--n",
        "500",
        "--pressure",
        "1e6",
        "--method",
        "fire",
    ];
    succeeded(&crossdem(
        &[&args[..], &["--out", prepared.to_str().unwrap()]].concat(),
    ));
    let out = dir.path().join("speed");
    let o = std::process::Command::new(bin)
        .args(["speed-vs-error", "--codes", "none", "--tols", "1e-6,1e-8"])
        .args(["--dt-factors", "0.5", "--packing"])
        .arg(prepared.join("packing.csv"))
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(out.join("speed_vs_error.csv")).unwrap();
    let md = std::fs::read_to_string(out.join("speed_vs_error.md")).unwrap();
    assert!(!md.contains("Failed routes"), "{md}");
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    // code,method,tol,dt_factor,wall_s,K,mu,err_K,err_mu,converged
    for m in ["fire", "damped"] {
        assert_eq!(rows.iter().filter(|r| r[1] == m).count(), 2, "{csv}");
    }
    for r in &rows {
        let (ek, em): (f64, f64) = (r[7].parse().unwrap(), r[8].parse().unwrap());
        assert_eq!(r[9], "true", "{csv}");
        assert!(ek < 1e-3 && em < 1e-3, "{csv}");
    }
}
