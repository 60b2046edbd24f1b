//! The exact linear-response moduli against the dynamical tests: FCC (exact = affine), jammed random
//! packings at about 1 MPa and 0.1 MPa (damped and FIRE relaxation converge to the exact values as
//! tol -> 0), packings made by `crossdem prepare` at 0.1, 1 and 10 MPa (the same, with and without
//! friction), the two solvers against each other, the affine part on its own, and the residual of
//! the solve.

mod common;

use common::moduli::{measure, worst};
use common::pooled;
use crossdem::compare::ModuliResult;
use crossdem::dynamics::Damping;
use crossdem::io::Packing;
use crossdem::lattice::fcc;
use crossdem::linear::{self, assemble, Stiffness};
use crossdem::material::Material;
use crossdem::material::PAPER_RADII;
use crossdem::measure::survey::{auto_strain, survey};
use crossdem::physics::{Hertz, HertzMindlin};
use crossdem::protocol::jam::{random_packing, relax_frictionless};
use crossdem::protocol::moduli::RelaxChoice;
use crossdem::space::Cell;
use crossdem::spec::TestSpec;
use crossdem::system::{Contacts, System};
use nalgebra::Matrix3;
use std::sync::OnceLock;

/// A jammed packing of 256 grains relaxed frictionless to imbalance 1e-12: about 1 MPa, or that
/// one decompressed (cell and positions scaled up by 0.9 of the mean overlap ratio) and relaxed
/// again, about 0.1 MPa. Made once per test binary.
fn jammed(low: bool) -> &'static Packing {
    static HIGH: OnceLock<Packing> = OnceLock::new();
    static LOW: OnceLock<Packing> = OnceLock::new();
    let m = Material::default();
    let high = HIGH.get_or_init(|| {
        let p = random_packing(256, 0.637, 7, PAPER_RADII);
        relax_frictionless(&p, &m, 1e-12, 2_000_000)
            .expect("relaxes")
            .0
    });
    if !low {
        return high;
    }
    LOW.get_or_init(|| {
        let s = 1.0 + 0.9 * survey(high, &m, 1.0).mean_overlap_ratio;
        let mut p = high.clone();
        p.pos.iter_mut().for_each(|x| *x *= s);
        p.cell = Cell::from_matrix(p.cell.matrix() * s).expect("scaled cell");
        relax_frictionless(&p, &m, 1e-12, 2_000_000)
            .expect("relaxes")
            .0
    })
}

/// The strain of the dynamical runs: a tenth of the automatic amplitude, small enough that no
/// contact opens or closes in frictionless relaxation.
fn small_strain(p: &Packing) -> Option<f64> {
    Some(0.1 * auto_strain(&survey(p, &Material::default(), 1.0)))
}

fn run(p: &Packing, alpha: f64, relax: RelaxChoice, tol: f64, strain: Option<f64>) -> ModuliResult {
    let mut spec = TestSpec::for_packing(p, Material::default(), alpha, 0.3, strain);
    spec.tol = tol;
    spec.max_steps = 3_000_000;
    measure(p, spec, relax)
}

fn stiffness(p: &Packing, alpha: f64) -> Stiffness {
    let m = Material::default();
    let mut sys = System::from_packing(p, &m, 0.1 * p.max_radius());
    if alpha == 0.0 {
        let mut c = Contacts::new(Hertz::from_material(&m));
        sys.compute_forces(&mut c, 0.0, false);
        linear::stiffness(&sys, &c).expect("solves")
    } else {
        let mut c = Contacts::new(HertzMindlin::from_material(&m, alpha, 0.3));
        sys.compute_forces(&mut c, 0.0, false);
        linear::stiffness(&sys, &c).expect("solves")
    }
}

fn max_abs(c: &[[f64; 6]; 6]) -> f64 {
    c.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()))
}

#[test]
fn fcc_exact_equals_affine_and_the_solve_is_tight() {
    pooled(|| {
        let p = fcc(3, 1e-4, 1e-4);
        for alpha in [0.0, 1.0] {
            let st = stiffness(&p, alpha);
            let scale = max_abs(&st.affine);
            let diff = (0..6)
                .flat_map(|a| (0..6).map(move |b| (a, b)))
                .map(|(a, b)| (st.relaxed[a][b] - st.affine[a][b]).abs())
                .fold(0.0, f64::max);
            assert!(diff < 1e-10 * scale, "alpha {alpha}: {diff:e} of {scale:e}");
            assert!(st.residual < 1e-12, "residual {:e}", st.residual);
            assert_eq!(st.rattlers, 0);
            // cubic symmetry: C11 = C22 = C33, C44 = C55 = C66
            let c = &st.relaxed;
            assert!((c[0][0] - c[2][2]).abs() < 1e-10 * scale);
            assert!((c[3][3] - c[5][5]).abs() < 1e-10 * scale);
        }
    })
}

#[test]
fn exact_affine_matches_the_dynamical_affine_step() {
    pooled(|| {
        let p = jammed(false);
        for alpha in [0.0, 1.0] {
            let dynamic = run(p, alpha, RelaxChoice::Fire, 1e-3, None);
            let exact = run(p, alpha, RelaxChoice::Exact, 1e-3, None);
            let d = worst(&dynamic.moduli.affine, &exact.moduli.affine);
            assert!(d < 1e-5, "alpha {alpha}: affine differs by {d:e}");
        }
    })
}

#[test]
fn jammed_solve_has_small_residual_and_a_nearly_symmetric_relaxed_stiffness() {
    pooled(|| {
        for low in [false, true] {
            for alpha in [0.0, 1.0] {
                let st = stiffness(jammed(low), alpha);
                assert!(
                    st.residual < 1e-10,
                    "low {low} alpha {alpha}: {:e}",
                    st.residual
                );
                // relaxing can only lower the stiffness: the diagonal falls
                for k in 0..6 {
                    assert!(st.relaxed[k][k] < st.affine[k][k]);
                }
                // with engineering shear strain (columns 4-6 halved) the energy part is symmetric; the
                // pre-stress terms of the Cauchy stress break that by order p
                let eng = |a: usize, b: usize| st.relaxed[a][b] * if b >= 3 { 0.5 } else { 1.0 };
                let asym = (0..6)
                    .flat_map(|a| (0..6).map(move |b| (a, b)))
                    .map(|(a, b)| (eng(a, b) - eng(b, a)).abs())
                    .fold(0.0, f64::max);
                let p = jammed(low).meta["pressure"].as_f64().expect("pressure");
                eprintln!(
                    "low {low} alpha {alpha}: relaxed diagonal {:?} Pa, K {:e} G {:e}, asymmetry {:.2} p",
                    (0..6).map(|k| st.relaxed[k][k]).collect::<Vec<_>>(),
                    linear::bulk(&st.relaxed),
                    linear::shear(&st.relaxed),
                    asym / p
                );
                assert!(asym < 3.0 * p, "asymmetry {asym:e}, p = {p:e}");
            }
        }
    })
}

#[test]
fn frictional_dynamics_converge_to_exact() {
    pooled(|| {
        for low in [false, true] {
            let p = jammed(low);
            let e = small_strain(p);
            let exact = run(p, 1.0, RelaxChoice::Exact, 1e-10, e);
            let fire = run(p, 1.0, RelaxChoice::Fire, 1e-10, e);
            let damped = run(
                p,
                1.0,
                RelaxChoice::Damped(Damping::Local { coefficient: 0.7 }),
                1e-10,
                e,
            );
            let loose = run(p, 1.0, RelaxChoice::Fire, 1e-4, e);
            let (df, dd, dl) = (
                worst(&fire.moduli.relaxed, &exact.moduli.relaxed),
                worst(&damped.moduli.relaxed, &exact.moduli.relaxed),
                worst(&loose.moduli.relaxed, &exact.moduli.relaxed),
            );
            eprintln!("low {low} alpha 1: fire {df:e} damped {dd:e} fire@1e-4 {dl:e}");
            assert!(df < 1e-3 && dd < 1e-3, "fire {df:e} damped {dd:e}");
            // and the agreement improves with the tolerance (the test can tell)
            assert!(df < dl, "tol 1e-10 {df:e} is not better than 1e-4 {dl:e}");
        }
    })
}

#[test]
fn frictionless_dynamics_converge_to_exact_at_small_strain() {
    pooled(|| {
        for low in [false, true] {
            let p = jammed(low);
            let e = small_strain(p);
            let exact = run(p, 0.0, RelaxChoice::Exact, 1e-10, e);
            let fire = run(p, 0.0, RelaxChoice::Fire, 1e-10, e);
            let d = worst(&fire.moduli.relaxed, &exact.moduli.relaxed);
            eprintln!("low {low} alpha 0: fire {d:e}");
            assert!(d < 1e-3, "alpha 0 fire differs by {d:e}");
            if !low {
                let damped = run(
                    p,
                    0.0,
                    RelaxChoice::Damped(Damping::Local { coefficient: 0.7 }),
                    1e-10,
                    e,
                );
                let d = worst(&damped.moduli.relaxed, &exact.moduli.relaxed);
                eprintln!("low {low} alpha 0: damped {d:e}");
                assert!(d < 1e-3, "alpha 0 damped differs by {d:e}");
            }
        }
    })
}

#[test]
fn packings_are_at_the_stated_pressures() {
    pooled(|| {
        let (hi, lo) = (
            run(jammed(false), 1.0, RelaxChoice::Exact, 1e-10, None),
            run(jammed(true), 1.0, RelaxChoice::Exact, 1e-10, None),
        );
        eprintln!("pressures {:e} Pa, {:e} Pa", hi.pressure, lo.pressure);
        assert!((5e5..2e6).contains(&hi.pressure), "{:e}", hi.pressure);
        assert!((3e4..3e5).contains(&lo.pressure), "{:e}", lo.pressure);
        assert_eq!(hi.extra["relax_method"], "exact");
        assert!(hi.extra["stiffness"]["relaxed"]["C"].is_array());
    })
}

/// The packing with friction restored (alpha = 1, springs at zero) and its forces evaluated.
fn frictional_state(p: &Packing) -> (System, Contacts<HertzMindlin>) {
    let m = Material::default();
    let mut sys = System::from_packing(p, &m, 0.1 * p.max_radius());
    let mut c = Contacts::new(HertzMindlin::from_material(&m, 1.0, 0.3));
    sys.compute_forces(&mut c, 0.0, false);
    (sys, c)
}

#[test]
fn matrix_free_force_agrees_with_the_assembled_hessian() {
    pooled(|| {
        // H q from the assembled lower triangle equals f(0) - f(q) from the matrix-free force.
        let (sys, c) = frictional_state(jammed(false));
        let cs = assemble::contacts(&sys, &c);
        let dofs = assemble::number_dofs(sys.len(), &cs, true);
        let q: Vec<f64> = (0..dofs.len)
            .map(|k| ((k * 7919) % 13) as f64 - 6.0)
            .collect();
        let zero = Matrix3::zeros();
        let f = assemble::generalized_force(&cs, &dofs, &q, &zero);
        let mut hq = vec![0.0; dofs.len];
        for t in assemble::hessian_lower(&cs, &dofs) {
            hq[t.row] += t.val * q[t.col];
            if t.row != t.col {
                hq[t.col] += t.val * q[t.row];
            }
        }
        let scale = hq.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        for (a, b) in f.iter().zip(&hq) {
            assert!((a + b).abs() < 1e-12 * scale, "{a:e} vs {b:e}");
        }
    })
}

#[test]
fn conjugate_gradients_and_cholesky_give_the_same_field() {
    pooled(|| {
        // Two independent solvers of the same equations: the direct factor and block-Jacobi CG.
        for low in [false, true] {
            let (sys, c) = frictional_state(jammed(low));
            let cs = assemble::contacts(&sys, &c);
            let dofs = assemble::number_dofs(sys.len(), &cs, true);
            assert_eq!(
                linear::solve::Method::auto(&dofs),
                linear::solve::Method::Pcg
            );
            let direct = linear::solve::solve(&cs, &dofs, linear::solve::Method::Cholesky)
                .expect("factorizes");
            let cg =
                linear::solve::solve(&cs, &dofs, linear::solve::Method::Pcg).expect("iterates");
            assert!(cg.residual < 1e-11, "CG residual {:e}", cg.residual);
            eprintln!(
                "low {low}: CG {} iterations, residual {:e}; Cholesky residual {:e}",
                cg.refinements, cg.residual, direct.residual
            );
            for k in 0..6 {
                let size = direct.q[k].iter().fold(0.0f64, |s, x| s.max(x.abs()));
                let diff = direct.q[k]
                    .iter()
                    .zip(&cg.q[k])
                    .fold(0.0f64, |s, (a, b)| s.max((a - b).abs()));
                assert!(diff <= 1e-8 * size, "strain {k}: {diff:e} of {size:e}");
            }
        }
    })
}

#[test]
fn prepared_packings_at_three_pressures_agree_exact_fire_damped() {
    use crossdem::protocol::prepare::{prepare, Method, PrepareJob};
    pooled(|| {
        let dir = tempfile::tempdir().unwrap();
        for pressure in [1e5, 1e6, 1e7] {
            // the paper's protocol (`crossdem prepare --method fire`), static to 1e-10
            let dir = dir.path().join(format!("p{pressure:e}"));
            let mut job = PrepareJob::paper(128, pressure, 3, Method::Fire, dir);
            job.settings.tol_imbalance = 1e-10;
            let p = prepare(&job).expect("prepares").expect("finished").packing;
            let got = p.meta["pressure"].as_f64().unwrap();
            assert!(
                (got / pressure - 1.0).abs() < 2e-3,
                "{got} Pa for {pressure}"
            );
            let e = small_strain(&p);
            let exact = run(&p, 1.0, RelaxChoice::Exact, 1e-10, e);
            let fire = run(&p, 1.0, RelaxChoice::Fire, 1e-10, e);
            let damped = run(
                &p,
                1.0,
                RelaxChoice::Damped(Damping::Local { coefficient: 0.7 }),
                1e-10,
                e,
            );
            let (df, dd) = (
                worst(&fire.moduli.relaxed, &exact.moduli.relaxed),
                worst(&damped.moduli.relaxed, &exact.moduli.relaxed),
            );
            let exact0 = run(&p, 0.0, RelaxChoice::Exact, 1e-10, e);
            let fire0 = run(&p, 0.0, RelaxChoice::Fire, 1e-10, e);
            let d0 = worst(&fire0.moduli.relaxed, &exact0.moduli.relaxed);
            eprintln!("p {pressure:e}: alpha 1 fire {df:e} damped {dd:e}; alpha 0 fire {d0:e}");
            assert!(df < 1e-3 && dd < 1e-3, "alpha 1: fire {df:e} damped {dd:e}");
            assert!(d0 < 1e-3, "alpha 0: fire {d0:e}");
        }
    })
}

#[test]
fn nested_dissection_and_minimum_degree_factors_give_the_same_field() {
    use linear::solve::{solve_ordered, Method, Ordering};
    pooled(|| {
        // the same equations factored in two orders, frictionless and frictional
        for frictional in [false, true] {
            let p = jammed(true);
            let m = Material::default();
            let mut sys = System::from_packing(p, &m, 0.1 * p.max_radius());
            let (cs, dofs) = if frictional {
                let mut c = Contacts::new(HertzMindlin::from_material(&m, 1.0, 0.3));
                sys.compute_forces(&mut c, 0.0, false);
                let cs = assemble::contacts(&sys, &c);
                let dofs = assemble::number_dofs(sys.len(), &cs, true);
                (cs, dofs)
            } else {
                let mut c = Contacts::new(Hertz::from_material(&m));
                sys.compute_forces(&mut c, 0.0, false);
                let cs = assemble::contacts(&sys, &c);
                let dofs = assemble::number_dofs(sys.len(), &cs, false);
                (cs, dofs)
            };
            let layout = linear::order::layout(&sys.cell, &sys.pos);
            let perm = linear::order::nested_dissection(&layout, &cs, &dofs);
            let mut seen = perm.clone();
            seen.sort();
            assert_eq!(seen, (0..dofs.len).collect::<Vec<_>>(), "a permutation");
            let amd = solve_ordered(&cs, &dofs, Method::Cholesky, Ordering::Amd).expect("amd");
            let nd = solve_ordered(&cs, &dofs, Method::Cholesky, Ordering::Dissection(&layout))
                .expect("nd");
            eprintln!(
                "friction {frictional}: factor entries amd {} nd {}, residuals {:e} {:e}",
                amd.factor_entries, nd.factor_entries, amd.residual, nd.residual
            );
            assert!(nd.residual < 1e-12 && amd.residual < 1e-12);
            for k in 0..6 {
                let size = amd.q[k].iter().fold(0.0f64, |s, x| s.max(x.abs()));
                let diff = amd.q[k]
                    .iter()
                    .zip(&nd.q[k])
                    .fold(0.0f64, |s, (a, b)| s.max((a - b).abs()));
                assert!(diff <= 1e-10 * size, "strain {k}: {diff:e} of {size:e}");
            }
        }
    })
}
