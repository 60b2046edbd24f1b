//! Where a time step goes: `cargo run --release --example step_split -- P.csv [STEPS]`.
//!
//! On the packing with the paper's law (alpha = 1, friction 0.3, dt = half the stable limit) and
//! on a rayon pool of RAYON_NUM_THREADS threads, prints microseconds per call and nanoseconds per
//! grain for each part of a step (see `crossdem::harness::step_split`), frictional and
//! frictionless.

use crossdem::harness::step_split::split;
use crossdem::io::{Packing, PackingFile};
use crossdem::material::Material;
use crossdem::measure::survey::survey;
use crossdem::physics::{Hertz, HertzMindlin};

fn main() {
    crossdem::parallel::in_pool(run);
}

fn run() {
    let a: Vec<String> = std::env::args().collect();
    let path = a.get(1).expect("usage: step_split P.csv [STEPS]");
    let steps: u64 = a.get(2).and_then(|s| s.parse().ok()).unwrap_or(400);
    let p = Packing::read(std::path::Path::new(path)).expect("reads the packing");
    let m = Material::default();
    let dt = 0.5 * survey(&p, &m, 1.0).dt_crit;
    let frictional = HertzMindlin::from_material(&m, 1.0, 0.3);
    print!("{}", split("frictional", &p, frictional, dt, steps));
    let frictionless = Hertz::from_material(&m);
    print!("{}", split("frictionless", &p, frictionless, dt, steps));
}
