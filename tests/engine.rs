//! Verification of the engine core against answers not computed by the code under test:
//! Hertz collision time, Mindlin loading and sliding, FCC lattice sums, periodic images in a
//! sheared cell, the Love-Weber stress as a virial, determinism and objectivity.

mod common;

use common::cli::{crossdem, succeeded};
use common::fcc::LatticeSum;
use crossdem::dynamics::{verlet_step, Damping};
use crossdem::io::{Packing, PackingFile};
use crossdem::material::Material;
use crossdem::measure::{self, stress_tensor, symmetric};
use crossdem::physics::{Hertz, HertzMindlin};
use crossdem::space::Cell;
use crossdem::system::{Contacts, System};
use nalgebra::{Matrix3, Rotation3, Vector3};

fn two_spheres(cell: Cell, a: Vector3<f64>, b: Vector3<f64>, r: [f64; 2]) -> Packing {
    Packing {
        ids: vec![1, 2],
        pos: vec![a, b],
        radius: r.to_vec(),
        cell,
        meta: Default::default(),
    }
}

fn hertz() -> Hertz {
    Hertz::from_material(&Material::default())
}

fn mindlin(alpha: f64, friction: f64) -> HertzMindlin {
    let m = Material::default();
    HertzMindlin::from_material(&m, alpha, friction)
}

/// 2 * integral_0^1 dx / sqrt(1 - x^(5/2)) by the substitution x = 1 - u^2 (removes the endpoint
/// singularity) and Simpson's rule: the dimensionless Hertz contact time.
fn hertz_time_integral() -> f64 {
    let n = 20_000;
    let f = |u: f64| {
        let x: f64 = 1.0 - u * u;
        let g = 1.0 - x.powf(2.5);
        if u == 0.0 {
            2.0 / 2.5f64.sqrt()
        } else {
            2.0 * u / g.sqrt()
        }
    };
    let h = 1.0 / n as f64;
    let mut s = f(0.0) + f(1.0);
    for k in 1..n {
        s += f(k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 };
    }
    2.0 * s * h / 3.0
}

/// One head-on collision of two equal spheres at 0.1 m/s: (contact time, restitution, relative
/// energy change over the collision), with step t_c / `steps_per_contact`.
fn collide(steps_per_contact: f64) -> (f64, f64, f64, f64) {
    let r = 1e-4;
    let cell = Cell::orthorhombic([2e-3; 3]).unwrap();
    let p = two_spheres(
        cell,
        Vector3::new(0.5e-3, 1e-3, 1e-3),
        Vector3::new(0.5e-3 + 2.0 * r + 1e-7, 1e-3, 1e-3),
        [r, r],
    );
    let m = Material::default();
    let mut sys = System::from_packing(&p, &m, 0.2 * r);
    let v = 0.1; // approach speed, m/s
    sys.vel[0] = Vector3::new(v / 2.0, 0.0, 0.0);
    sys.vel[1] = Vector3::new(-v / 2.0, 0.0, 0.0);
    let m_star = sys.mass[0] / 2.0;
    let r_star = r / 2.0;
    let e_star = m.e_star();
    // analytic: delta_max from energy conservation, t_c = 2 delta_max / v * integral
    let k = 4.0 / 3.0 * e_star * r_star.sqrt();
    let delta_max = (5.0 * m_star * v * v / (4.0 * k)).powf(0.4);
    let t_c = hertz_time_integral() * delta_max / v;
    let t_c_issue = 2.868 * (m_star * m_star / (r_star * e_star * e_star * v)).powf(0.2);
    assert!(
        (t_c / t_c_issue - 1.0).abs() < 1e-3,
        "quadrature {t_c} vs the issue's formula {t_c_issue}"
    );
    let dt = t_c / steps_per_contact;
    let mut c = Contacts::new(hertz());
    sys.compute_forces(&mut c, dt, false);
    let gap = |s: &System| (s.pos[1] - s.pos[0]).norm() - 2.0 * r;
    let energy = |s: &System, c: &Contacts<Hertz>| {
        measure::kinetic_energy(s, false) + measure::normal_elastic_energy(s, c).0
    };
    let e0 = energy(&sys, &c);
    let (mut t, mut t_in, mut t_out) = (0.0, None, None);
    let mut prev = gap(&sys);
    while t_out.is_none() && t < 100.0 * t_c {
        verlet_step(&mut sys, &mut c, dt, Damping::None);
        t += dt;
        let g = gap(&sys);
        if prev > 0.0 && g <= 0.0 {
            t_in = Some(t - dt * g / (g - prev));
        }
        if prev < 0.0 && g >= 0.0 {
            t_out = Some(t - dt * g / (g - prev));
        }
        prev = g;
    }
    let duration = t_out.unwrap() - t_in.unwrap();
    let v_after = (sys.vel[0] - sys.vel[1]).norm();
    (
        duration,
        t_c,
        v_after / v,
        (energy(&sys, &c) / e0 - 1.0).abs(),
    )
}

#[test]
fn hertz_collision_time_restitution_and_energy() {
    let (duration, t_c, e, _) = collide(100.0);
    assert!(
        (duration / t_c - 1.0).abs() < 5e-3,
        "contact time {duration} vs {t_c}"
    );
    assert!((e - 1.0).abs() < 1e-4, "restitution {e}");
    // Velocity Verlet's energy error over one collision scales as dt^2.5 (the force's second
    // derivative is singular at contact onset): 0.5-1.3e-5 at t_c/100 depending on where the
    // onset falls in a step, below 4e-7 at t_c/400. The 1e-6 bound is checked at t_c/400.
    let (_, _, _, drift) = collide(400.0);
    assert!(
        drift < 1e-6,
        "energy drift over the collision {drift:e} at t_c/400"
    );
}

#[test]
fn mindlin_loading_then_sliding_at_fixed_overlap() {
    let (r1, r2) = (1.05e-4, 0.95e-4);
    let delta = 2e-8;
    let cell = Cell::orthorhombic([2e-3; 3]).unwrap();
    let a = Vector3::new(1e-3, 1e-3, 1e-3);
    let p = two_spheres(
        cell,
        a,
        a + Vector3::new(r1 + r2 - delta, 0.0, 0.0),
        [r1, r2],
    );
    let m = Material::default();
    let mut sys = System::from_packing(&p, &m, 0.1 * r2);
    let law = mindlin(1.0, 0.3);
    let mut c = Contacts::new(law);
    let rs = r1 * r2 / (r1 + r2);
    let f_n = 4.0 / 3.0 * m.e_star() * rs.sqrt() * delta.powf(1.5);
    let k_t = 8.0 * m.g_star() * (rs * delta).sqrt();
    let xi_slip = 0.3 * f_n / k_t;
    let dt = 1e-9;
    let v = xi_slip / (200.0 * dt); // slip is reached after 200 steps
    sys.vel[1] = Vector3::new(0.0, v, 0.0);
    let mut xi = 0.0;
    for step in 0..400 {
        // drive grain 2 kinematically along y at fixed overlap (x stays, so delta is fixed to first order)
        sys.pos[1].y += v * dt;
        xi += v * dt;
        sys.compute_forces(&mut c, dt, true);
        // split the force on grain 1 into its normal and tangential parts
        let n = (sys.pos[1] - sys.pos[0]).normalize();
        let f = sys.force[0];
        let normal_now = -f.dot(&n);
        let ft = (f + n * normal_now).norm();
        let expected = (k_t * xi).min(0.3 * f_n);
        // the overlap shrinks at second order in xi/d: compare within that
        let tol = 1e-6 * f_n;
        assert!(
            (ft - expected.min(0.3 * normal_now)).abs() < tol,
            "step {step}: F_t {ft:e} vs {expected:e}"
        );
        if step > 210 {
            assert!(c.slid == 1, "sliding at step {step}");
        }
    }
}

#[test]
fn fcc_affine_equals_lattice_sum_and_relaxed_equals_affine() {
    use crossdem::protocol::moduli::{run_moduli, ModuliSettings, RelaxChoice, TestKind};
    use crossdem::spec::TestSpec;
    let p = crossdem::lattice::fcc(3, 1e-4, 1e-4);
    let m = Material::default();
    let mut spec = TestSpec::for_packing(&p, m, 1.0, 0.3, Some(1e-7));
    spec.tol = 1e-12;
    let s = ModuliSettings::new(spec, RelaxChoice::Fire);
    let run = run_moduli(&p, std::path::Path::new("fcc"), &s).unwrap();
    assert_eq!(run.result.contacts, 6 * p.len());
    let law = mindlin(1.0, 0.3);
    let lattice = LatticeSum::new(&p, law.normal.e_star, law.tangential.kt_coef);
    for t in TestKind::ALL {
        let tr = match t {
            TestKind::Uniaxial => run.result.tests.uniaxial.as_ref(),
            TestKind::PureShear => run.result.tests.pure_shear.as_ref(),
            TestKind::Biaxial => run.result.tests.biaxial.as_ref(),
        }
        .unwrap();
        let lat = lattice.affine_dstress(&t.strain(1e-7));
        let scale = lat.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        for i in 0..3 {
            for j in 0..3 {
                let (a, r) = (tr.affine_dstress[i][j], tr.relaxed_dstress[i][j]);
                assert!(
                    (a - lat[(i, j)]).abs() < 1e-6 * scale,
                    "{t:?} [{i}{j}] engine {a:e} lattice {:e}",
                    lat[(i, j)]
                );
                assert!(
                    (r - a).abs() < 1e-9 * scale,
                    "{t:?} [{i}{j}] relaxed {r:e} affine {a:e}"
                );
            }
        }
    }
}

#[test]
fn a_pair_across_a_sheared_boundary_feels_the_unwrapped_force() {
    let l = 1e-3;
    let cell =
        Cell::from_vectors([[l, 0.0, 0.0], [0.35 * l, l, 0.0], [0.1 * l, -0.2 * l, l]]).unwrap();
    let r = 1e-4;
    let offset = Vector3::new(0.6, 0.7, 0.8).normalize() * (2.0 * r - 3e-8);
    let m = Material::default();
    let force_of = |a: Vector3<f64>| {
        let p = two_spheres(cell, a, a + offset, [r, r]);
        let mut sys = System::from_packing(&p, &m, 0.1 * r);
        let mut c = Contacts::new(hertz());
        sys.compute_forces(&mut c, 0.0, false);
        sys.force[0]
    };
    let inside = force_of(cell.to_cart(&Vector3::new(0.4, 0.4, 0.4)));
    // the second grain lies beyond the upper corner: its partner is an image across three faces
    let across = force_of(cell.to_cart(&Vector3::new(0.97, 0.96, 0.98)));
    assert!(inside.norm() > 0.0);
    assert!(
        (inside - across).norm() < 1e-9 * inside.norm(),
        "{inside:?} vs {across:?}"
    );
}

#[test]
fn love_weber_stress_is_the_virial_of_unwrapped_pair_forces() {
    let p0 = crossdem::protocol::jam::random_packing(120, 0.70, 5, crossdem::material::PAPER_RADII);
    let mut p = p0.clone();
    p.cell = Cell::from_matrix(
        p0.cell.matrix() * Matrix3::new(1.0, 0.05, 0.0, 0.0, 1.0, 0.02, 0.0, 0.0, 1.0),
    )
    .unwrap();
    let m = Material::default();
    let mut sys = System::from_packing(&p, &m, 1e-5);
    let mut c = Contacts::new(hertz());
    sys.compute_forces(&mut c, 0.0, false);
    let s = stress_tensor(&sys, &c);
    // independent sum over all pairs and all 27 images, with the Hertz force written out here
    let mut w = Matrix3::zeros();
    let pos: Vec<Vector3<f64>> = p.pos.iter().map(|x| p.cell.wrap(x)).collect();
    for i in 0..p.len() {
        for j in i + 1..p.len() {
            for a in -1..=1 {
                for b in -1..=1 {
                    for cc in -1..=1 {
                        let xj = pos[j] + p.cell.image_shift(&[a, b, cc]);
                        let d = xj - pos[i];
                        let delta = p.radius[i] + p.radius[j] - d.norm();
                        if delta > 0.0 {
                            let rs = p.radius[i] * p.radius[j] / (p.radius[i] + p.radius[j]);
                            let f_j = d / d.norm()
                                * (4.0 / 3.0 * m.e_star() * rs.sqrt() * delta.powf(1.5));
                            // virial of the pair's two forces at unwrapped positions
                            w += f_j * xj.transpose() - f_j * pos[i].transpose();
                        }
                    }
                }
            }
        }
    }
    w /= p.cell.volume();
    let scale = w.norm();
    assert!(scale > 0.0);
    assert!((s - w).norm() < 1e-12 * scale, "engine {s} virial {w}");
}

#[test]
fn a_rigidly_rotating_pair_keeps_its_tangential_force() {
    let r = 1e-4;
    let cell = Cell::orthorhombic([2e-3; 3]).unwrap();
    let centre = Vector3::new(1e-3, 1e-3, 1e-3);
    let d0 = Vector3::new(2.0 * r - 4e-8, 0.0, 0.0);
    let p = two_spheres(cell, centre - d0 / 2.0, centre + d0 / 2.0, [r, r]);
    let m = Material::default();
    let mut sys = System::from_packing(&p, &m, 0.2 * r);
    let mut c = Contacts::new(mindlin(1.0, 0.3));
    let dt = 1e-9;
    // load a tangential force by sliding grain 2 along z (well below the Coulomb cap)
    let vz = 1e-3;
    sys.vel[1] = Vector3::new(0.0, 0.0, vz);
    for _ in 0..20 {
        sys.pos[1].z += vz * dt;
        sys.compute_forces(&mut c, dt, true);
    }
    assert_eq!(c.slid, 0);
    let ft0 = c.hist[0];
    assert!(ft0.norm() > 0.0);
    // rotate the pair rigidly by 90 degrees about an axis mixing the normal and a tangent
    let axis = nalgebra::Unit::new_normalize(Vector3::new(1.0, 1.0, 0.5));
    let steps = 2000;
    let dtheta = std::f64::consts::FRAC_PI_2 / steps as f64;
    let w = axis.into_inner() * (dtheta / dt);
    let x0 = sys.pos.clone();
    let c0 = (x0[0] + x0[1]) / 2.0;
    for k in 1..=steps {
        let rot = Rotation3::from_axis_angle(&axis, dtheta * k as f64);
        for (g, x) in x0.iter().enumerate() {
            sys.pos[g] = c0 + rot * (x - c0);
            // the velocity of the rigid motion at the current positions (the force law reads
            // velocities and positions together)
            sys.vel[g] = w.cross(&(rot * (x - c0)));
            sys.omega[g] = w;
        }
        sys.compute_forces(&mut c, dt, true);
    }
    let ft = c.hist[0];
    let full = Rotation3::from_axis_angle(&axis, std::f64::consts::FRAC_PI_2);
    assert!(
        (ft.norm() / ft0.norm() - 1.0).abs() < 1e-9,
        "|F_t| {:e} -> {:e}",
        ft0.norm(),
        ft.norm()
    );
    assert!(
        (ft - full * ft0).norm() < 1e-3 * ft0.norm(),
        "F_t turned with the pair: {ft:?} vs {:?}",
        full * ft0
    );
    let sym = symmetric(&stress_tensor(&sys, &c));
    assert!(sym.iter().all(|x| x.is_finite()));
}

#[test]
fn one_and_two_threads_give_the_same_bits() {
    let dir = tempfile::tempdir().unwrap();
    let p = crossdem::protocol::jam::random_packing(300, 0.66, 11, crossdem::material::PAPER_RADII);
    let (q, _) =
        crossdem::protocol::jam::relax_frictionless(&p, &Material::default(), 1e-9, 200_000)
            .unwrap();
    let path = dir.path().join("p.csv");
    q.write(&path).unwrap();
    let run = |threads: &str| {
        let packing = path.to_str().unwrap();
        let args = ["moduli", "--packing", packing, "--threads", threads];
        let (stdout, _) = succeeded(&crossdem(&[&args[..], &["--no-linearity"]].concat()));
        let mut v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
        let o = v.as_object_mut().unwrap();
        o.remove("wall_s");
        o.remove("threads");
        for t in ["uniaxial", "pure_shear", "biaxial"] {
            o["tests"][t].as_object_mut().unwrap().remove("wall_s");
        }
        v
    };
    let (a, b) = (run("1"), run("2"));
    assert_eq!(a, b);
    // and the packing writer itself is deterministic
    let p2 =
        crossdem::protocol::jam::random_packing(300, 0.66, 11, crossdem::material::PAPER_RADII);
    assert_eq!(p, p2);
}

#[test]
fn a_time_step_far_above_the_stable_limit_stops_with_step_and_grain() {
    use crossdem::dynamics::{relax, Control, RelaxMethod, RelaxSettings};
    let p = crossdem::protocol::jam::random_packing(200, 0.70, 3, crossdem::material::PAPER_RADII);
    let m = Material::default();
    let mut sys = System::from_packing(&p, &m, 1e-5);
    let mut c = Contacts::new(hertz());
    sys.compute_forces(&mut c, 0.0, false);
    let dt_crit = crossdem::measure::frictionless_dt_crit(&sys, &c);
    for (factor, blows) in [(0.5, false), (20.0, true)] {
        let mut s2 = sys.clone();
        let mut c2 = c.clone();
        let settings = RelaxSettings {
            method: RelaxMethod::Damped(Damping::None),
            tol: 0.0,
            max_steps: 2000,
            dt: factor * dt_crit,
            fire_dt_max: 1.0,
            check_every: 10,
        };
        let out = relax(&mut s2, &mut c2, &settings, |_| Control::Go);
        match (blows, out) {
            (true, Err(b)) => assert!(b.to_string().contains("grain id") && b.step <= 2000, "{b}"),
            (false, Ok(o)) => assert_eq!(o.steps, 2000),
            (_, other) => panic!("dt = {factor} x limit: {other:?}"),
        }
    }
}
