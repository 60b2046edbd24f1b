//! Where a time step goes, part by part (`cargo run --release --example step_split -- P.csv`).
//!
//! Times, on a packing and the current rayon pool, each part of a velocity-Verlet step separately:
//! the integration passes (kick + drift, half kick), the rebuild check, the pair loop with the
//! tangential update and the force gather, a neighbor-list rebuild, and a rebuild with the
//! tangential history carried across. Lives in the library so the generic engine code is compiled
//! here as for the `crossdem` binary.

use crate::dynamics::verlet::{half_kick, kick_drift};
use crate::dynamics::{verlet_step, Damping};
use crate::harness::bench::initial_velocities;
use crate::io::Packing;
use crate::material::Material;
use crate::physics::ContactLaw;
use crate::system::{Contacts, System};
use std::fmt::Write as _;
use std::time::Instant;

fn per_call(reps: u64, mut f: impl FnMut()) -> f64 {
    f();
    let t = Instant::now();
    for _ in 0..reps {
        f();
    }
    t.elapsed().as_secs_f64() / reps as f64
}

/// Time the parts of a step of `law` on `p`, as lines of text (see the module docs).
pub fn split<L: ContactLaw>(name: &str, p: &Packing, law: L, dt: f64, steps: u64) -> String {
    let m = Material::default();
    let mut sys = System::from_packing(p, &m, 0.1 * p.max_radius());
    sys.vel = initial_velocities(p, dt);
    let mut c = Contacts::new(law);
    sys.compute_forces(&mut c, dt, false);
    let damping = Damping::None;
    let n = p.len() as f64;
    let builds0 = sys.nl.builds;
    let step = per_call(steps, || verlet_step(&mut sys, &mut c, dt, damping));
    let builds = sys.nl.builds - builds0;
    let integrate = per_call(steps, || {
        kick_drift::<L>(&mut sys, 0.0, damping);
        half_kick::<L>(&mut sys, 0.0, damping);
    });
    let check = per_call(steps, || {
        std::hint::black_box(sys.nl.needs_rebuild(&sys.pos, &sys.cell));
    });
    // a force evaluation as in a step: the tangential springs advance by v_rel dt
    let forces = per_call(steps, || sys.compute_forces(&mut c, dt, true));
    let (pos, radius, cell) = (sys.pos.clone(), sys.radius.clone(), sys.cell);
    let reps = (steps / 20).max(3);
    let rebuild = per_call(reps, || sys.nl.rebuild(&pos, &radius, &cell));
    // a rebuild through the system: wraps positions and carries the history of touching pairs
    let mut sign = 1.0;
    let carried = per_call(reps, || {
        // one grain moved by a whole skin (and back on the next call) forces the rebuild
        sys.pos[0].x += sign * sys.nl.skin;
        sign = -sign;
        sys.refresh_neighbors(&mut c);
    });
    let us = |t: f64| format!("{:8.1} us {:6.1} ns/grain", t * 1e6, t * 1e9 / n);
    let mut out = format!(
        "{name:<12} threads {} pairs {} ({:.2}/grain), {builds} rebuilds in {steps} steps\n",
        rayon::current_num_threads(),
        sys.nl.pairs.len(),
        sys.nl.pairs.len() as f64 / n
    );
    for (part, t) in [
        ("whole step", step),
        ("integration (2 passes)", integrate),
        ("rebuild check", check),
        ("pair loop + gather", forces - check),
        ("list rebuild", rebuild),
        ("rebuild + history carry", carried),
    ] {
        let _ = writeln!(out, "  {part:<23} {}", us(t));
    }
    out
}
