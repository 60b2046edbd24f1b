//! CPU time of the bench's stepping stages, for A/B runs on a loaded machine:
//! `cargo run --release --example step_ab -- P.csv STAGE [STEPS]` with STAGE one of
//! `frictional`, `frictionless`, `affine_relax`.
//!
//! Runs the stage as `crossdem bench` does (the paper's glass, alpha = 1, friction 0.3, half the
//! stable step, skin 0.1 r_max, the bench's initial velocities, 20 warm-up steps; `affine_relax`:
//! the uniaxial affine step and a relaxation by local damping 0.7 to 1e-8) on a rayon pool of
//! RAYON_NUM_THREADS threads and prints the process's CPU seconds (user + system, from
//! /proc/self/stat) spent in the timed loop, and particle-steps per CPU second.

use crossdem::dynamics::{relax, verlet_step, Control, Damping, RelaxMethod, RelaxSettings};
use crossdem::harness::bench::initial_velocities;
use crossdem::io::{Packing, PackingFile};
use crossdem::material::Material;
use crossdem::measure::survey::survey;
use crossdem::physics::{ContactLaw, Hertz, HertzMindlin};
use crossdem::system::{Contacts, System};
use nalgebra::Matrix3;

/// CPU seconds of this process so far (utime + stime, clock ticks of 10 ms).
fn cpu_s() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").expect("reads /proc/self/stat");
    let rest = &stat[stat.rfind(')').expect("a stat line") + 2..];
    let f: Vec<&str> = rest.split(' ').collect();
    let ticks: f64 = f[11].parse::<f64>().unwrap() + f[12].parse::<f64>().unwrap();
    ticks / 100.0
}

fn steps_of<L: ContactLaw>(p: &Packing, law: L, dt: f64, steps: u64) -> (u64, f64) {
    let m = Material::default();
    let mut sys = System::from_packing(p, &m, 0.1 * p.max_radius());
    sys.vel = initial_velocities(p, dt);
    let mut c = Contacts::new(law);
    sys.compute_forces(&mut c, dt, false);
    for _ in 0..20 {
        verlet_step(&mut sys, &mut c, dt, Damping::None);
    }
    let t = cpu_s();
    for _ in 0..steps {
        verlet_step(&mut sys, &mut c, dt, Damping::None);
    }
    (steps, cpu_s() - t)
}

fn affine_relax(p: &Packing, dt: f64) -> (u64, f64) {
    let m = Material::default();
    let mut sys = System::from_packing(p, &m, 0.1 * p.max_radius());
    let mut c = Contacts::new(HertzMindlin::from_material(&m, 1.0, 0.3));
    sys.compute_forces(&mut c, dt, false);
    let t = cpu_s();
    let mut eps = Matrix3::zeros();
    eps[(0, 0)] = 1e-6;
    sys.affine_strain(&mut c, &eps).expect("a valid strain");
    let s = RelaxSettings {
        method: RelaxMethod::Damped(Damping::Local { coefficient: 0.7 }),
        tol: 1e-8,
        max_steps: 2_000_000,
        dt,
        fire_dt_max: 4.0,
        check_every: 10,
    };
    let out = relax(&mut sys, &mut c, &s, |_| Control::Go).expect("no blow-up");
    (out.steps, cpu_s() - t)
}

fn main() {
    crossdem::parallel::in_pool(run);
}

fn run() {
    let a: Vec<String> = std::env::args().collect();
    let usage = "usage: step_ab P.csv frictional|frictionless|affine_relax [STEPS]";
    let p = Packing::read(std::path::Path::new(a.get(1).expect(usage))).expect("reads P.csv");
    let stage = a.get(2).expect(usage).as_str();
    let steps: u64 = a.get(3).and_then(|s| s.parse().ok()).unwrap_or(20_000);
    let m = Material::default();
    let dt = 0.5 * survey(&p, &m, 1.0).dt_crit;
    let (done, cpu) = match stage {
        "frictional" => steps_of(&p, HertzMindlin::from_material(&m, 1.0, 0.3), dt, steps),
        "frictionless" => steps_of(&p, Hertz::from_material(&m), dt, steps),
        "affine_relax" => affine_relax(&p, dt),
        _ => panic!("{usage}"),
    };
    let ps = (p.len() as u64 * done) as f64 / cpu;
    println!(
        "{stage} n {} steps {done} cpu_s {cpu:.3} psteps_per_cpu_s {ps:.4e}",
        p.len()
    );
}
