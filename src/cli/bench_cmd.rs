//! `crossdem bench`: particle-steps per second of the engine's stages, with 1..T threads.

use crate::io::{write_atomic, Packing};
use crate::material::Material;
use crate::protocol::bench::{bench_engine, BenchRow};
use crate::protocol::jam::{random_packing, relax_frictionless, PAPER_RADII};
use clap::Args;
use std::path::PathBuf;

/// `crossdem bench` flags.
#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Grains of the generated dense packing (ignored with --packing).
    #[arg(long, default_value_t = 10_000)]
    pub n: usize,
    /// Use this packing instead of generating one.
    #[arg(long)]
    pub packing: Option<PathBuf>,
    /// Largest thread count; every count from 1 to it is measured.
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// Steps timed per stage.
    #[arg(long, default_value_t = 200)]
    pub steps: u64,
    /// Output directory for bench.csv (and the generated packing).
    #[arg(long, default_value = "out/bench")]
    pub out: PathBuf,
}

/// Run the benchmark and print the table.
pub fn bench(a: BenchArgs) -> anyhow::Result<()> {
    if a.threads == 0 || a.steps == 0 || a.n < 10 {
        return Err(crate::io::InputError::flag(
            "--threads/--steps/--n",
            "must be positive (n >= 10)",
        )
        .into());
    }
    std::fs::create_dir_all(&a.out)?;
    let packing = match &a.packing {
        Some(p) => Packing::read(p)?,
        None => {
            let path = a.out.join(format!("dense{}.csv", a.n));
            if let Ok(p) = Packing::read(&path) {
                p
            } else {
                eprintln!(
                    "making a dense packing of {} grains (phi 0.66, FIRE)...",
                    a.n
                );
                let (p, _) = relax_frictionless(
                    &random_packing(a.n, 0.66, 1, PAPER_RADII),
                    &Material::default(),
                    1e-6,
                    200_000,
                )
                .map_err(anyhow::Error::msg)?;
                p.write(&path)?;
                p
            }
        }
    };
    let mut rows: Vec<BenchRow> = Vec::new();
    for t in 1..=a.threads {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(t).build()?;
        rows.extend(pool.install(|| bench_engine(&packing, a.steps)));
    }
    println!(
        "{:<10} {:<13} {:>7} {:>7} {:>8} {:>9} {:>14} {:>12}",
        "code", "stage", "n", "threads", "steps", "wall_s", "p-steps/s", "B/particle"
    );
    for r in &rows {
        println!(
            "{:<10} {:<13} {:>7} {:>7} {:>8} {:>9.3} {:>14.3e} {:>12.0}",
            r.code,
            r.stage,
            r.n,
            r.threads,
            r.steps,
            r.wall_s,
            r.particle_steps_per_s,
            r.peak_rss_bytes as f64 / r.n as f64
        );
    }
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in &rows {
        w.serialize(r)?;
    }
    write_atomic(&a.out.join("bench.csv"), &w.into_inner()?)?;
    Ok(())
}
