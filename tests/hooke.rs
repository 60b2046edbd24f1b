//! The law hooke and a non-default material end to end: the exact linear response against the
//! dynamical relaxation for hooke at alpha 1 and 0; `validate --law hooke` and `validate` with
//! steel against LAMMPS, LIGGGHTS and YADE (the real programs, CI installs them); the law and
//! material from the packing's sidecar; bad `[law]` / `[material]` keys and values refused with
//! exit 2 naming the field.

mod common;

use common::cli::{codes_run, crossdem, read_json, succeeded};
use common::moduli::{measure, values, worst};
use common::pooled;
use crossdem::compare::ModuliResult;
use crossdem::dynamics::Damping;
use crossdem::io::{Packing, PackingFile};
use crossdem::material::{Material, PAPER_RADII};
use crossdem::measure::survey::{auto_strain, survey};
use crossdem::physics::Law;
use crossdem::protocol::jam::{random_packing, relax_frictionless, relax_frictionless_law};
use crossdem::protocol::moduli::RelaxChoice;
use crossdem::space::Cell;
use crossdem::spec::TestSpec;
use serde_json::Value;
use std::path::Path;
use std::process::Command;
use std::sync::OnceLock;

/// hooke's normal stiffness of these tests, N/m (about the Hertz tangent stiffness of glass
/// grains at 1 MPa: contacts as stiff as the paper's).
const KN: f64 = 5e4;

fn hooke() -> Law {
    Law::Hooke {
        kn: KN,
        kt: 2.0 / 7.0 * KN,
    }
}

/// A jammed packing of `n` grains relaxed frictionless to imbalance 1e-12 under hooke (or, with
/// `law = None`, under Hertz with glass), then decompressed (cell and positions scaled up by 0.9
/// of the mean overlap ratio) and relaxed again: overlaps of about 1e-4 of the diameters, as in
/// the paper's packings at 0.1 MPa (LAMMPS's contact-point velocity with the full radii leaves an
/// error of the order of the overlap ratio, see docs/codes/lammps.md).
fn jammed(n: usize, law: Option<Law>, seed: u64) -> Packing {
    let m = Material::default();
    let relax = |p: &Packing| {
        let out = match law {
            Some(l) => relax_frictionless_law(p, &m, &l, 1e-12, 2_000_000),
            None => relax_frictionless(p, &m, 1e-12, 2_000_000),
        };
        out.expect("relaxes").0
    };
    let high = relax(&random_packing(n, 0.64, seed, PAPER_RADII));
    let s = 1.0 + 0.9 * survey(&high, &m, 1.0).mean_overlap_ratio;
    let mut p = high.clone();
    p.pos.iter_mut().for_each(|x| *x *= s);
    p.cell = Cell::from_matrix(p.cell.matrix() * s).expect("scaled cell");
    relax(&p)
}

/// The first of [`jammed`]'s packings (seeds 1, 2, ...) with no pair at the edge of touching:
/// FIRE leaves some marginal pairs at |gap| ~ 1e-16 of the diameters, which the codes' rounding
/// counts as touching or not (a contact-count failure of the packing, not of the law).
fn clean(n: usize, law: Option<Law>) -> Packing {
    clean_from(n, law, 1)
}

/// [`clean`] over the seeds from `first` on.
fn clean_from(n: usize, law: Option<Law>, first: u64) -> Packing {
    (first..first + 20)
        .map(|seed| jammed(n, law, seed))
        .find(|p| {
            let l = p.cell.matrix()[(0, 0)];
            (0..p.len()).all(|i| {
                (i + 1..p.len()).all(|j| {
                    let d = (p.pos[j] - p.pos[i]).map(|x| x - l * (x / l).round());
                    let sum = p.radius[i] + p.radius[j];
                    (d.norm() - sum).abs() > 1e-9 * sum
                })
            })
        })
        .expect("a packing without marginal pairs")
}

fn hooke_256() -> &'static Packing {
    static P: OnceLock<Packing> = OnceLock::new();
    P.get_or_init(|| jammed(256, Some(hooke()), 3))
}

fn run(p: &Packing, alpha: f64, relax: RelaxChoice, tol: f64, strain: Option<f64>) -> ModuliResult {
    let mut spec = TestSpec::with_law(p, Material::default(), hooke(), (alpha, 0.3), strain);
    spec.tol = tol;
    spec.max_steps = 3_000_000;
    measure(p, spec, relax)
}

#[test]
fn hooke_dynamics_converge_to_the_exact_linear_response_at_alpha_1_and_0() {
    pooled(|| {
        let p = hooke_256();
        // a tenth of the automatic amplitude: no contact opens or closes
        let e = Some(0.1 * auto_strain(&survey(p, &Material::default(), 1.0)));
        for alpha in [1.0, 0.0] {
            let exact = run(p, alpha, RelaxChoice::Exact, 1e-10, e);
            assert_eq!(
                exact.extra["law"],
                if alpha > 0.0 {
                    "hooke"
                } else {
                    "hooke (alpha = 0: frictionless)"
                }
            );
            let dynamic = if alpha > 0.0 {
                RelaxChoice::Damped(Damping::Local { coefficient: 0.7 })
            } else {
                RelaxChoice::Fire
            };
            let tight = run(p, alpha, dynamic, 1e-10, e);
            let loose = run(p, alpha, dynamic, 1e-4, e);
            let (dt, dl) = (
                worst(&tight.moduli.relaxed, &exact.moduli.relaxed),
                worst(&loose.moduli.relaxed, &exact.moduli.relaxed),
            );
            let da = worst(&tight.moduli.affine, &exact.moduli.affine);
            eprintln!("hooke alpha {alpha}: dynamic {dt:e} (tol 1e-4: {dl:e}), affine {da:e}");
            assert!(dt < 1e-3, "alpha {alpha}: relaxed differs by {dt:e}");
            // a linear spring is stiff from the first touch: the few pairs at the edge of
            // touching that the +e affine step closes (and -e does not) add a one-sided force,
            // which the exact affine stiffness (contacts of the reference state) leaves out;
            // relaxation removes it again (measured: 3 pairs of 256 grains, 2.8e-3 at alpha 1)
            assert!(da < 1e-2, "alpha {alpha}: affine differs by {da:e}");
            assert!(dt < dl, "tol 1e-10 {dt:e} is not better than 1e-4 {dl:e}");
            // the relaxation matters: the relaxed moduli are well below the affine ones
            assert!(exact.moduli.relaxed.k.unwrap() < 0.99 * exact.moduli.affine.k.unwrap());
        }
    })
}

#[test]
fn the_linear_law_has_a_constant_stiffness_and_its_own_time_step() {
    // hooke's moduli scale with kn exactly (F linear in kn at fixed geometry), and the time step
    // with 1/sqrt(kn): no Hertz formula is left in the law's spec
    let p = hooke_256();
    let spec = |kn: f64| {
        let law = Law::Hooke {
            kn,
            kt: 2.0 / 7.0 * kn,
        };
        TestSpec::with_law(p, Material::default(), law, (1.0, 0.3), None)
    };
    let (a, b) = (spec(KN), spec(4.0 * KN));
    assert!((a.dt_crit / b.dt_crit / 2.0 - 1.0).abs() < 1e-12);
    assert_eq!(a.strain, b.strain);
    let glass = TestSpec::for_packing(p, Material::default(), 1.0, 0.3, None);
    assert!((glass.dt_crit / a.dt_crit - 1.0).abs() > 1e-3);
    let e = Some(1e-7);
    let (x, y) = pooled(|| {
        (
            run(p, 1.0, RelaxChoice::Exact, 1e-10, e),
            run_kn(p, 4.0 * KN, e),
        )
    });
    let d = values(&x.moduli.relaxed)
        .iter()
        .zip(values(&y.moduli.relaxed))
        .map(|(u, v)| (4.0 * u / v - 1.0).abs())
        .fold(0.0, f64::max);
    assert!(d < 1e-9, "moduli do not scale with kn: {d:e}");
}

fn run_kn(p: &Packing, kn: f64, strain: Option<f64>) -> ModuliResult {
    let law = Law::Hooke {
        kn,
        kt: 2.0 / 7.0 * kn,
    };
    let mut spec = TestSpec::with_law(p, Material::default(), law, (1.0, 0.3), strain);
    spec.tol = 1e-10;
    measure(p, spec, RelaxChoice::Exact)
}

/// `validate` with every code on `packing` and extra flags: exit 0, all four codes ran and every
/// check passed; crossdem's result records the material and law.
fn validate_all(packing: &Path, out: &Path, extra: &[&str]) -> Value {
    let mut args = vec![
        "validate",
        "--packing",
        packing.to_str().unwrap(),
        "--codes",
        "all",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let (stdout, _) = succeeded(&crossdem(&args));
    let report = read_json(&out.join("report.json"));
    assert_eq!(report["verdict"], "pass", "{stdout}");
    let codes = codes_run(&report);
    for code in ["crossdem", "lammps", "liggghts", "yade"] {
        assert!(codes.contains(&code), "{code} did not run: {codes:?}");
    }
    eprintln!("{stdout}");
    read_json(&out.join("crossdem.json"))
}

// Under the linear anchor with the law's own `--strain auto` (survey::auto_strain_law): LAMMPS's
// full-radii contact point is a declared law term of the order of the overlap ratio
// (docs/codes/lammps.md), and the codes that report no initial imbalance (LIGGGHTS, YADE) have
// their relaxation share judged against crossdem's, the imbalance of the same affine state.
#[test]
fn validate_with_the_law_hooke_passes_with_all_three_codes() {
    let r = validate_hooke(&clean(250, Some(hooke())));
    assert_eq!(r["contact_law"]["kn"], KN);
    assert_eq!(r["contact_law"]["kt"], 2.0 / 7.0 * KN);
}

/// [`validate_all`] of `p` under `--law hooke --kn KN`: crossdem's result, which records hooke.
fn validate_hooke(p: &Packing) -> Value {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("hooke.csv");
    p.write(&path).unwrap();
    let kn = format!("{KN}");
    let r = validate_all(
        &path,
        &dir.path().join("out"),
        &["--law", "hooke", "--kn", &kn],
    );
    assert_eq!(r["contact_law"]["name"], "hooke");
    r
}

/// The second packing of the hooke tolerances (docs/codes/lammps.md): 250 grains from seeds 101
/// on, so that every tolerance is checked on a packing other than the first test's. Not in CI
/// (four codes once more, two minutes loaded); run with `--ignored`.
#[test]
#[ignore = "the second hooke packing: run by hand"]
fn validate_with_the_law_hooke_passes_on_a_second_packing() {
    validate_hooke(&clean_from(250, Some(hooke()), 101));
}

#[test]
fn validate_with_steel_passes_with_all_three_codes() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("glass.csv");
    // a packing at rest under Hertz stays at rest with any E*: every force scales alike
    clean(250, None).write(&path).unwrap();
    let r = validate_all(
        &path,
        &dir.path().join("out"),
        &[
            "--shear-modulus",
            "79e9",
            "--poisson",
            "0.3",
            "--density",
            "7800",
        ],
    );
    assert_eq!(r["contact_law"]["name"], "hertz-mindlin");
    assert_eq!(r["material"]["shear_modulus"], 79e9);
    assert_eq!(r["material"]["poisson"], 0.3);
    assert_eq!(r["material"]["density"], 7800.0);
}

#[test]
fn the_law_and_material_come_from_the_sidecar_and_flags_win() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("p.csv");
    let mut p = hooke_256().clone();
    p.meta.insert(
        "law".into(),
        serde_json::json!({"name": "hooke", "kn": KN, "kt": 1e4}),
    );
    p.meta.insert(
        "material".into(),
        serde_json::json!({"shear_modulus": 79e9, "poisson": 0.3, "density": 7800.0}),
    );
    p.write(&path).unwrap();
    let moduli = |extra: &[&str]| {
        let mut args = vec![
            "moduli",
            "--packing",
            path.to_str().unwrap(),
            "--relax",
            "exact",
        ];
        args.extend_from_slice(extra);
        let o = crossdem(&args);
        assert_eq!(
            o.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
        serde_json::from_slice::<Value>(&o.stdout).unwrap()
    };
    let r = moduli(&[]);
    assert_eq!(r["contact_law"]["kt"], 1e4);
    assert_eq!(r["material"]["density"], 7800.0);
    let scene = dir.path().join("s.toml");
    std::fs::write(&scene, "[law]\nkt = 2e4\n[material]\ndensity = 7000.0\n").unwrap();
    let r = moduli(&["--scene", scene.to_str().unwrap(), "--density", "6000"]);
    assert_eq!(r["contact_law"]["kt"], 2e4);
    assert_eq!(r["contact_law"]["kn"], KN);
    assert_eq!(r["material"]["density"], 6000.0);
    assert_eq!(r["material"]["shear_modulus"], 79e9);
}

#[test]
fn bad_law_and_material_input_exits_2_naming_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let packing = "reference_inputs/packings/fcc.csv";
    let count = std::cell::Cell::new(0);
    let scene = |text: &str| {
        count.set(count.get() + 1);
        let s = dir.path().join(format!("s{}.toml", count.get()));
        std::fs::write(&s, text).unwrap();
        s.to_str().unwrap().to_string()
    };
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec!["--law".into(), "hooke".into()], "--kn"),
        (
            vec!["--law".into(), "hooke".into(), "--kn=-1".into()],
            "--kn",
        ),
        (
            vec![
                "--law".into(),
                "hooke".into(),
                "--kn".into(),
                "1e5".into(),
                "--kt=-3".into(),
            ],
            "--kt",
        ),
        (vec!["--kn".into(), "1e5".into()], "--kn"),
        (
            vec!["--shear-modulus".into(), "0".into()],
            "--shear-modulus",
        ),
        (vec!["--poisson".into(), "0.5".into()], "--poisson"),
        (vec!["--density=-7800".into()], "--density"),
        (
            vec![
                "--scene".into(),
                scene("[law]\nname = \"hooke\"\nk_n = 1e5\n"),
            ],
            "law.k_n",
        ),
        (
            vec![
                "--scene".into(),
                scene("[law]\nname = \"hooke\"\nkn = 0.0\n"),
            ],
            "law.kn",
        ),
        (
            vec!["--scene".into(), scene("[material]\ndensity = 0.0\n")],
            "material",
        ),
        (
            vec!["--scene".into(), scene("[material]\nyoung = 1e9\n")],
            "material.young",
        ),
        (
            vec!["--scene".into(), scene("[law]\nname = \"linear\"\n")],
            "law.name",
        ),
    ];
    for (flags, field) in cases {
        for cmd in ["moduli", "emit"] {
            let mut args = vec![cmd.to_string(), "--packing".into(), packing.into()];
            if cmd == "emit" {
                args.extend(["--code".into(), "lammps".into()]);
                args.extend([
                    "--out".into(),
                    dir.path().join("emit").display().to_string(),
                ]);
            }
            args.extend(flags.iter().cloned());
            let o = Command::new(env!("CARGO_BIN_EXE_crossdem"))
                .args(&args)
                .output()
                .unwrap();
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
            assert!(err.contains(field), "{args:?}: {err} does not name {field}");
            assert!(
                !dir.path().join("emit").exists(),
                "{args:?} wrote its output"
            );
        }
    }
}
