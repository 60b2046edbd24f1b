//! Two dimensions (`crossdem::plane`): the 2D sidecar read and written, bad 2D input refused; a
//! triangular crystal of equal Hertz disks against its analytic affine moduli (exact and
//! dynamical); a packing prepared with `dim = 2` isostatic near jamming (Z without rattlers
//! within 0.1 of 4) with its exact and dynamical moduli agreeing as in 3D, and the real LAMMPS
//! (`dimension 2`, `fix enforce2d`) agreeing with crossdem on it; LIGGGHTS and YADE refuse it.
//! LAMMPS must be installed: the test fails, not skips, without it.

mod common;

use crossdem::codes::lammps::Lammps;
use crossdem::codes::{by_name, run_code, Launcher};
use crossdem::compare::{ModuliResult, ModuliSet};
use crossdem::io::{Packing, PackingFile};
use crossdem::lattice::triangular;
use crossdem::linear::{self, plane::bulk_2d, plane::shear_2d, Stiffness};
use crossdem::material::{Material, DISK_RADII};
use crossdem::measure::survey::{auto_strain, survey};
use crossdem::physics::{ContactLaw, Hertz, HertzMindlin};
use crossdem::plane::plane_cell;
use crossdem::protocol::emt::emt_2d;
use crossdem::protocol::moduli::{run_moduli, ModuliSettings, RelaxChoice};
use crossdem::protocol::prepare::{prepare, Method, PrepareJob};
use crossdem::spec::TestSpec;
use crossdem::system::{Contacts, System};
use std::path::Path;
use std::sync::OnceLock;

fn pooled<T: Send>(f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool")
        .install(f)
}

#[test]
fn the_2d_sidecar_round_trips_and_bad_2d_input_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let mut p = triangular(4, 4, 1e-4, 1e-3);
    let csv = d.path().join("t.csv");
    p.write(&csv).unwrap();
    let json = std::fs::read_to_string(d.path().join("t.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["dim"], 2);
    assert_eq!(v["L"].as_array().unwrap().len(), 2, "{json}");
    assert_eq!(Packing::read(&csv).unwrap(), p);
    // a sheared 2D cell is written as a 2x2 h
    p.cell = plane_cell([[8e-4, 0.0], [1e-4, 7e-4]], 1e-4).unwrap();
    p.write(&csv).unwrap();
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.path().join("t.json")).unwrap()).unwrap();
    assert_eq!(v["h"].as_array().unwrap().len(), 2);
    assert_eq!(Packing::read(&csv).unwrap(), p);
    let refused = |csv_text: &str, json_text: &str| -> String {
        std::fs::write(d.path().join("b.csv"), csv_text).unwrap();
        std::fs::write(d.path().join("b.json"), json_text).unwrap();
        Packing::read(&d.path().join("b.csv"))
            .unwrap_err()
            .to_string()
    };
    let good = "id,x,y,z,r\n1,0,0,0,1e-4\n2,5e-4,0,0,1e-4\n";
    let e = refused(good, r#"{"dim": 4, "L": [1e-3, 1e-3]}"#);
    assert!(e.contains("b.json") && e.contains("field `dim`"), "{e}");
    let e = refused(good, r#"{"dim": 2, "L": [1e-3, 1e-3, 1e-3]}"#);
    assert!(e.contains("field `L`") && e.contains("two numbers"), "{e}");
    let e = refused(
        good,
        r#"{"dim": 2, "h": [[1e-3, 0, 0], [0, 1e-3, 0], [0, 0, 1e-3]]}"#,
    );
    assert!(e.contains("field `h`"), "{e}");
    let e = refused(good, r#"{"dim": 2, "L": [1e-3, 3e-4]}"#);
    assert!(e.contains("thinner than two largest diameters"), "{e}");
    let off = "id,x,y,z,r\n1,0,0,0,1e-4\n2,5e-4,0,1e-6,1e-4\n";
    let e = refused(off, r#"{"dim": 2, "L": [1e-3, 1e-3]}"#);
    assert!(
        e.contains("b.csv") && e.contains("field `z`") && e.contains("grain 2"),
        "{e}"
    );
    // the command refuses it with exit 2
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_crossdem"))
        .args(["moduli", "--packing"])
        .arg(d.path().join("b.csv"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("field `z`"));
}

/// The analytic affine moduli (N/m) of a triangular crystal of disks with normal stiffness kn,
/// tangential kt and force f at contact distance l (Love-Weber stress with its geometric terms,
/// a lattice sum over the directions 0, 60, 120 degrees): K = sqrt(3)/2 (kn + f/l),
/// mu = sqrt(3)/4 (kn + kt - 3 f/l). Each disk is a centre of inversion, so relaxed = affine.
fn triangular_moduli(kn: f64, kt: f64, f: f64, l: f64) -> (f64, f64) {
    let s3 = 3f64.sqrt();
    (s3 / 2.0 * (kn + f / l), s3 / 4.0 * (kn + kt - 3.0 * f / l))
}

fn lattice_answer<L: ContactLaw>(law: &L, r: f64, ratio: f64) -> (f64, f64) {
    let delta = 2.0 * r * ratio;
    let r_star = 0.5 * r;
    let kn = law.normal_stiffness(delta, r_star);
    let kt = law.tangential_stiffness(delta, r_star);
    let f = law.normal_force(delta, r_star);
    triangular_moduli(kn, kt, f, 2.0 * r - delta)
}

fn exact<L: ContactLaw>(p: &Packing, law: L) -> Stiffness {
    let mut sys = System::from_packing(p, &Material::default(), 0.1 * p.max_radius());
    let mut c = Contacts::new(law);
    sys.compute_forces(&mut c, 0.0, false);
    linear::stiffness(&sys, &c).expect("solves")
}

fn close(a: f64, b: f64, tol: f64, what: &str) {
    assert!(((a - b) / b).abs() < tol, "{what}: {a:e} vs analytic {b:e}");
}

fn run(p: &Packing, alpha: f64, relax: RelaxChoice, strain: Option<f64>) -> ModuliResult {
    let mut spec = TestSpec::for_packing(p, Material::default(), alpha, 0.3, strain);
    spec.tol = 1e-10;
    spec.max_steps = 3_000_000;
    let s = ModuliSettings::new(spec, relax);
    run_moduli(p, Path::new("test.csv"), &s)
        .expect("runs")
        .result
}

#[test]
fn a_triangular_crystal_has_the_analytic_2d_moduli() {
    pooled(|| {
        let (r, ratio) = (1e-4, 1e-4);
        let p = triangular(6, 6, r, ratio);
        let m = Material::default();
        for alpha in [0.0, 1.0] {
            let (st, (k, mu)) = if alpha == 0.0 {
                let law = Hertz::from_material(&m);
                (exact(&p, law), lattice_answer(&law, r, ratio))
            } else {
                let law = HertzMindlin::from_material(&m, alpha, 0.3);
                (exact(&p, law), lattice_answer(&law, r, ratio))
            };
            for c in [&st.affine, &st.relaxed] {
                close(bulk_2d(c), k, 1e-9, "K");
                close(shear_2d(c), mu, 1e-9, "mu");
                close(c[5][5] / 2.0, mu, 1e-9, "mu from simple shear");
                close((c[0][0] - c[0][1]) / 2.0, mu, 1e-9, "mu from pure shear");
            }
            assert_eq!(st.rattlers, 0);
            // the dynamical tests (FIRE), central differences at a small strain
            let dynamic = run(&p, alpha, RelaxChoice::Fire, Some(1e-3 * ratio));
            assert_eq!(dynamic.extra["dim"], 2);
            let set = &dynamic.moduli.relaxed;
            close(set.k.unwrap(), k, 1e-4, "dynamical K");
            close(
                set.mu_pure_shear.unwrap(),
                mu,
                1e-4,
                "dynamical mu (pure shear)",
            );
            close(set.mu_biaxial.unwrap(), mu, 1e-4, "dynamical mu (biaxial)");
            close(set.m.unwrap(), k + mu, 1e-4, "dynamical M = K + mu");
        }
    })
}

/// 2D EMT (`protocol::emt::emt_2d`) on a triangular crystal of equal disks (Z = 6,
/// phi = pi / (2 sqrt 3) at contact), fed the crystal's measured pressure, is the analytic lattice
/// sum without its prestress terms, sqrt(3)/2 k_n and sqrt(3)/4 (k_n + alpha k_t), to within the
/// overlap ratio (1e-4: the contact length 2 r - delta against EMT's 2 r, the f / l terms).
#[test]
fn two_d_emt_is_the_triangular_lattice_sum_without_prestress() {
    let (r, ratio) = (1e-4, 1e-4);
    let p = triangular(6, 6, r, ratio);
    let m = Material::default();
    let mut sys = System::from_packing(&p, &m, 0.1 * r);
    let mut c = Contacts::new(Hertz::from_material(&m));
    sys.compute_forces(&mut c, 0.0, false);
    let pressure = crossdem::plane::mean_normal(&crossdem::measure::stress_tensor(&sys, &c), 2);
    let phi = std::f64::consts::PI / (2.0 * 3f64.sqrt());
    for alpha in [0.0, 1.0] {
        let law = HertzMindlin::from_material(&m, alpha, 0.3);
        let (delta, r_star) = (2.0 * r * ratio, 0.5 * r);
        let kn = law.normal_stiffness(delta, r_star);
        let kt = law.tangential_stiffness(delta, r_star);
        let (k, mu) = triangular_moduli(kn, kt, 0.0, 1.0);
        let (ek, emu) = emt_2d(&m, alpha, phi, 6.0, pressure, r);
        close(ek, k, 5e-4, "2D EMT K");
        close(emu, mu, 5e-4, "2D EMT mu");
    }
}

/// 200 disks prepared by FIRE at 20 N/m (mean overlap ratio about 2e-4), static to 1e-10.
fn prepared() -> &'static Packing {
    static P: OnceLock<Packing> = OnceLock::new();
    P.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let mut job = PrepareJob::paper(200, 20.0, 3, Method::Fire, dir.path().to_path_buf());
        job.dim = 2;
        job.radii = DISK_RADII;
        job.settings = job.settings.clone().for_dim(2);
        job.settings.tol_imbalance = 1e-10;
        pooled(|| prepare(&job).expect("prepares").expect("finished").packing)
    })
}

#[test]
fn a_2d_packing_near_jamming_is_isostatic() {
    let p = prepared();
    assert_eq!(p.dim(), 2);
    let z = p.meta["z_no_rattlers"].as_f64().unwrap();
    let pressure = p.meta["pressure"].as_f64().unwrap();
    assert!((z - 4.0).abs() < 0.1, "Z without rattlers {z}");
    assert!((pressure / 20.0 - 1.0).abs() < 2e-3, "p {pressure} N/m");
    let phi = p.phi();
    assert!((0.82..0.86).contains(&phi), "phi {phi}");
}

fn values(m: &ModuliSet) -> [f64; 4] {
    [
        m.m.unwrap(),
        m.k.unwrap(),
        m.mu_pure_shear.unwrap(),
        m.mu_biaxial.unwrap(),
    ]
}

fn worst(a: &ModuliSet, b: &ModuliSet) -> f64 {
    values(a)
        .iter()
        .zip(values(b))
        .map(|(x, y)| ((x - y) / y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn exact_and_dynamical_2d_moduli_agree_as_in_3d() {
    let p = prepared();
    pooled(|| {
        let e = Some(0.1 * auto_strain(&survey(p, &Material::default(), 1.0)));
        for alpha in [0.0, 1.0] {
            let ex = run(p, alpha, RelaxChoice::Exact, e);
            let fire = run(p, alpha, RelaxChoice::Fire, e);
            let d = worst(&fire.moduli.relaxed, &ex.moduli.relaxed);
            eprintln!(
                "2D alpha {alpha}: K {:e} mu {:e} N/m exact, fire differs by {d:e}",
                ex.moduli.relaxed.k.unwrap(),
                ex.moduli.relaxed.mu_pure_shear.unwrap()
            );
            assert!(d < 1e-3, "alpha {alpha}: fire differs from exact by {d:e}");
            let a = worst(&fire.moduli.affine, &ex.moduli.affine);
            assert!(a < 1e-5, "alpha {alpha}: affine differs by {a:e}");
            // relaxation softens: the relaxed bulk modulus is below the affine one
            assert!(ex.moduli.relaxed.k.unwrap() < ex.moduli.affine.k.unwrap());
            // the exact result's "stiffness" block gives the same 2D moduli (N/m) at unit strain
            let block = &ex.extra["stiffness"]["relaxed"];
            let k = block["moduli"]["K"].as_f64().expect("stiffness K");
            close(k, ex.moduli.relaxed.k.unwrap(), 1e-9, "stiffness block K");
        }
    })
}

#[test]
fn lammps_in_2d_agrees_with_crossdem_and_the_other_codes_refuse_2d() {
    common::require(&Lammps);
    let p = prepared();
    let d = tempfile::tempdir().unwrap();
    let path = d.path().join("disks.csv");
    p.write(&path).unwrap();
    for alpha in [0.0, 1.0] {
        let spec = TestSpec::for_packing(p, Material::default(), alpha, 0.3, None);
        let dir = d.path().join(format!("lammps{alpha}"));
        let l = run_code(
            &Lammps,
            p,
            &path,
            &spec,
            &dir,
            std::time::Duration::from_secs(600),
            &Launcher::default(),
        )
        .expect("LAMMPS runs");
        let settings = ModuliSettings::new(spec, RelaxChoice::Exact);
        let c = run_moduli(p, &path, &settings).unwrap().result;
        assert_eq!(l.extra["dim"], 2);
        assert_eq!((l.contacts, l.rattlers), (c.contacts, c.rattlers));
        let dp = (l.pressure / c.pressure - 1.0).abs();
        assert!(
            dp < 1e-9,
            "pressure {:e} vs {:e} N/m",
            l.pressure,
            c.pressure
        );
        let (ml, mc) = (&l.moduli.relaxed, &c.moduli.relaxed);
        for (name, a, b) in [
            ("K", ml.k, mc.k),
            ("mu_pure_shear", ml.mu_pure_shear, mc.mu_pure_shear),
            ("mu_biaxial", ml.mu_biaxial, mc.mu_biaxial),
        ] {
            let (a, b) = (a.unwrap(), b.unwrap());
            eprintln!("2D alpha {alpha}: LAMMPS {name} {a:e} N/m, crossdem exact {b:e}");
            assert!(
                (a / b - 1.0).abs() < 0.01,
                "alpha {alpha}: {name} {a:e} vs {b:e}"
            );
        }
    }
    // validate: crossdem against LAMMPS passes; LIGGGHTS and YADE are listed as not run
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_crossdem"))
        .args(["validate", "--packing"])
        .arg(&path)
        .arg("--out")
        .arg(d.path().join("validate"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    for code in ["liggghts", "yade"] {
        assert!(
            err.contains(&format!("{code} is not run on 2D packings")),
            "{err}"
        );
    }
    for code in ["liggghts", "yade"] {
        let spec = TestSpec::for_packing(p, Material::default(), 1.0, 0.3, None);
        let e = run_code(
            by_name(code).unwrap(),
            p,
            &path,
            &spec,
            &d.path().join(code),
            std::time::Duration::from_secs(60),
            &Launcher::default(),
        )
        .unwrap_err();
        let msg = format!("{e:#}");
        assert!(
            msg.contains("field `dim`") && msg.contains("2D"),
            "{code}: {msg}"
        );
    }
}
