//! Make a quick jammed packing: `cargo run --release --example jam -- N PHI SEED OUT.csv`.

use crossdem::io::PackingFile;
use crossdem::material::Material;
use crossdem::material::PAPER_RADII;
use crossdem::protocol::jam::{random_packing, relax_frictionless};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let n: usize = a.get(1).and_then(|s| s.parse().ok()).unwrap_or(500);
    let phi: f64 = a.get(2).and_then(|s| s.parse().ok()).unwrap_or(0.66);
    let seed: u64 = a.get(3).and_then(|s| s.parse().ok()).unwrap_or(1);
    let out = a.get(4).cloned().unwrap_or_else(|| "out/jam.csv".into());
    let p = random_packing(n, phi, seed, PAPER_RADII);
    let t = std::time::Instant::now();
    let (q, o) = relax_frictionless(&p, &Material::default(), 1e-10, 2_000_000).expect("relaxes");
    q.write(std::path::Path::new(&out)).expect("writes");
    println!(
        "{out}: n={n} phi={phi} steps={} residual={:e} pressure={} z={} ({:.1} s)",
        o.steps,
        o.residual,
        q.meta["pressure"],
        q.meta["z"],
        t.elapsed().as_secs_f64()
    );
}
