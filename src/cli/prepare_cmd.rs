//! `crossdem prepare`: a static frictionless packing at a target pressure, by the paper's servo or
//! by FIRE scaling steps, written as DIR/packing.csv + packing.json (stages in DIR/stages/).

use super::common::check_range;
use crate::harness::scene::Scene;
use crate::protocol::prepare::checkpoint;
use crate::protocol::prepare::{prepare, Method, PrepareJob, Prepared};
use clap::Args;
use std::path::PathBuf;

/// `crossdem prepare` flags.
#[derive(Args, Debug)]
pub struct PrepareArgs {
    /// Number of grains (half r = 0.105 mm, half 0.095 mm).
    #[arg(long, required_unless_present = "print_config")]
    pub n: Option<usize>,
    /// Target pressure, Pa; with --dim 2 the mean in-plane stress (sigma_xx + sigma_yy)/2, N/m.
    #[arg(long, required_unless_present = "print_config")]
    pub pressure: Option<f64>,
    /// Dimension: 2 prepares disks (r = 0.14/0.10 mm unless --config sets radii) in a 2D cell.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u8).range(2..=3))]
    pub dim: u8,
    /// Seed of the random gas.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// How the last stage reaches the pressure.
    #[arg(long, value_enum, default_value_t = Method::Servo)]
    pub method: Method,
    /// Output folder (resumes a killed run found there).
    #[arg(long, default_value = "prepared")]
    pub out: PathBuf,
    /// Scene TOML whose [material], [grains] radii and [prepare] tables are used (any subset of
    /// their keys; the rest at the defaults `crossdem paper --print-config` shows).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// FIRE steps between checkpoints inside one relaxation of the FIRE stage (a killed run
    /// resumes from the last one; a value other than the default gives other last bits).
    #[arg(long, default_value_t = checkpoint::EVERY)]
    pub checkpoint_every: u64,
    /// Print the scene the run would use (--config merged over the defaults) as TOML and exit.
    #[arg(long)]
    pub print_config: bool,
}

/// Run the preparation and print a one-line summary per stage.
pub fn run(a: PrepareArgs) -> anyhow::Result<()> {
    if a.print_config {
        print!("{}", scene(&a)?.to_toml());
        return Ok(());
    }
    let done = prepared(&a, super::progress::Bars::reporter())?;
    let unit = if a.dim == 2 { "N/m" } else { "Pa" };
    for s in &done.stages {
        println!(
            "{:<18} {:>9} steps {:>8.1} s  phi {:.4}  p {:.4e} {unit}  Z {:.3}{}",
            s.name,
            s.steps,
            s.wall_s,
            s.phi,
            s.pressure,
            s.z,
            if s.resumed { "  (resumed)" } else { "" }
        );
    }
    let m = &done.packing.meta;
    println!(
        "wrote {}: phi {} Z {} Z_nr {} p {} {unit} imbalance {}",
        done.path.display(),
        m["phi"],
        m["z"],
        m["z_no_rattlers"],
        m["pressure"],
        m["imbalance"]
    );
    Ok(())
}

/// The scene of `--config`, or the default one.
fn scene(a: &PrepareArgs) -> anyhow::Result<Scene> {
    Ok(match &a.config {
        Some(p) => Scene::read(p)?,
        None => Scene::default(),
    })
}

/// Check the flags and prepare the packing (`--print-config` is not looked at); `progress`: show
/// progress bars. The Python module calls this, so that its packings are the command's.
pub fn prepared(a: &PrepareArgs, progress: crate::progress::Reporter) -> anyhow::Result<Prepared> {
    let scene = scene(a)?;
    let (n, pressure) = (a.n.unwrap_or(0), a.pressure.unwrap_or(f64::NAN));
    check_range("--n", n as f64, 20.0, 1e8, "need at least 20 grains")?;
    check_range(
        "--checkpoint-every",
        a.checkpoint_every as f64,
        10.0,
        1e12,
        "a checkpoint every 10 FIRE steps at the most",
    )?;
    if !a.checkpoint_every.is_multiple_of(10) {
        return Err(crate::io::InputError::flag(
            "--checkpoint-every",
            format!(
                "must be a multiple of 10 (FIRE checks every 10 steps), got {}",
                a.checkpoint_every
            ),
        )
        .into());
    }
    check_range(
        "--pressure",
        pressure,
        1e-3,
        1e11,
        "pressure must be > 0 Pa (N/m in 2D)",
    )?;
    let dim = a.dim as usize;
    let mut radii = scene.grains.radii;
    if dim == 2 && radii == crate::material::PAPER_RADII {
        radii = crate::material::DISK_RADII;
    }
    let job = PrepareJob {
        n,
        pressure,
        dim,
        seed: a.seed,
        method: a.method,
        material: scene.material,
        radii,
        settings: scene.prepare.for_dim(dim),
        dir: a.out.clone(),
        progress,
        stop_after: None,
        checkpoint_every: a.checkpoint_every,
    };
    let _lock = crate::io::lock::lock_folder(&a.out)?;
    Ok(prepare(&job)?.expect("no stop_after"))
}
