//! Throughput of the engine's stages on a dense packing: particle-steps per second of damped
//! dynamics at fixed cell with the frictional law (history, rotations) and the frictionless one.

use crate::dynamics::{verlet_step, Damping};
use crate::io::Packing;
use crate::material::Material;
use crate::physics::{ContactLaw, Hertz, HertzMindlin};
use crate::protocol::survey::survey;
use crate::system::{Contacts, System};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use std::time::Instant;

/// One measured stage.
#[derive(Debug, Clone, serde::Serialize)]
pub struct BenchRow {
    /// `crossdem` or a reference code.
    pub code: String,
    /// `frictional`, `frictionless` or `affine_relax`.
    pub stage: String,
    /// Grains.
    pub n: usize,
    /// Worker threads.
    pub threads: usize,
    /// Processes.
    pub procs: usize,
    /// Steps timed.
    pub steps: u64,
    /// Wall time of the timed steps, s.
    pub wall_s: f64,
    /// n * steps / wall_s.
    pub particle_steps_per_s: f64,
    /// Peak resident memory of the process so far, bytes (0 when unknown).
    pub peak_rss_bytes: u64,
}

/// Peak resident set size of this process (VmHWM), bytes; 0 when /proc is not readable.
pub fn peak_rss_bytes() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines().find(|l| l.starts_with("VmHWM:")).and_then(|l| {
                l.split_whitespace()
                    .nth(1)
                    .and_then(|k| k.parse::<u64>().ok())
            })
        })
        .map(|kb| kb * 1024)
        .unwrap_or(0)
}

fn time_stage<L: ContactLaw>(
    p: &Packing,
    m: &Material,
    law: L,
    dt: f64,
    steps: u64,
    stage: &str,
) -> BenchRow {
    let mut sys = System::from_packing(p, m, 0.1 * p.max_radius());
    // small random velocities so contacts slide and history turns over, as during a relaxation
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let vmax = 1e-3 * p.max_radius() / (1000.0 * dt);
    for v in sys.vel.iter_mut() {
        *v = Vector3::new(
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
        ) * vmax;
    }
    let mut c = Contacts::new(law);
    sys.compute_forces(&mut c, dt, false);
    let damping = Damping::Viscous { gamma: 0.0 };
    for _ in 0..20 {
        verlet_step(&mut sys, &mut c, dt, damping);
    }
    let t = Instant::now();
    for _ in 0..steps {
        verlet_step(&mut sys, &mut c, dt, damping);
    }
    let wall = t.elapsed().as_secs_f64();
    BenchRow {
        code: "crossdem".into(),
        stage: stage.into(),
        n: p.len(),
        threads: rayon::current_num_threads(),
        procs: 1,
        steps,
        wall_s: wall,
        particle_steps_per_s: (p.len() as u64 * steps) as f64 / wall,
        peak_rss_bytes: peak_rss_bytes(),
    }
}

/// Time the frictional and frictionless stages on `p` for `steps` steps each.
pub fn bench_engine(p: &Packing, steps: u64) -> Vec<BenchRow> {
    let m = Material::default();
    let dt = 0.5 * survey(p, &m, 1.0).dt_crit;
    let fr = HertzMindlin {
        e_star: m.e_star(),
        kt_coef: 8.0 * m.g_star(),
        friction: 0.3,
    };
    vec![
        time_stage(p, &m, fr, dt, steps, "frictional"),
        time_stage(
            p,
            &m,
            Hertz { e_star: m.e_star() },
            dt,
            steps,
            "frictionless",
        ),
    ]
}
