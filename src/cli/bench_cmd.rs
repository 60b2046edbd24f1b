//! `crossdem bench`: the identical scene in crossdem (1..T threads) and in each installed
//! reference code (LAMMPS and LIGGGHTS serial and under `mpirun -np T`, YADE with 1..T threads):
//! particle-steps per second, crossdem's speed-up and peak memory, as a table and `bench.csv`.

use super::codes_args::CodesArgs;
use super::common::{check_range, named};
use crate::codes::bench::{all, Stage};
use crate::harness::bench::{
    bench_side_by_side, scene_for, BenchReport, BenchSettings, Measured, Reload,
};
use crate::harness::bench_prepare::METHOD;
use crate::io::unchanged::Unchanged;
use crate::io::{read_any, InputError};
use crate::io::{write_atomic, Packing, PackingFile};
use crate::material::Material;
use crate::physics::Law;
use crate::protocol::prepare::{prepare, PrepareJob};
use clap::Args;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Pressure of the default packing, Pa.
pub const DEFAULT_PRESSURE: f64 = 1e6;

/// `crossdem bench` flags.
#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Grains of the default packing (made by `crossdem prepare` at 1 MPa and cached in the
    /// output directory; ignored with --packing).
    #[arg(long, default_value_t = 10_000)]
    pub n: usize,
    /// Use this packing instead of the default one.
    #[arg(long)]
    pub packing: Option<PathBuf>,
    /// The packing's format, the codes, the material and law (the benchmark scene is
    /// Hertz-Mindlin in every code).
    #[command(flatten)]
    pub codes: CodesArgs,
    /// Largest thread (and MPI process) count.
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// Steps timed per stepping stage.
    #[arg(long, default_value_t = 200)]
    pub steps: u64,
    /// Untimed warm-up steps before them.
    #[arg(long, default_value_t = 20)]
    pub warmup: u64,
    /// Stages to run, comma-separated: frictional, frictionless, affine_relax, and prepare when
    /// asked for (from the default packing's gas to a static packing at its pressure, crossdem
    /// against LAMMPS; LAMMPS's damped route takes hours at N = 10^4; not run with --packing).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "frictional,frictionless,affine_relax",
        value_parser = parse_stage
    )]
    pub stages: Vec<Stage>,
    /// Wall-clock limit of one reference-code run, s.
    #[arg(long, default_value_t = 3600.0)]
    pub timeout: f64,
    /// Output directory: bench.csv, bench_state.csv, the cached packing, the codes' run dirs.
    #[arg(long, default_value = "out/bench")]
    pub out: PathBuf,
    /// Command that starts the MPI rows of LAMMPS and LIGGGHTS (--threads processes), e.g.
    /// `srun -n 64` (default: `mpirun --allow-run-as-root --oversubscribe --bind-to none -np T`).
    #[arg(long, value_name = "CMD")]
    pub launcher: Option<String>,
}

/// A stage by its bench.csv name.
fn parse_stage(name: &str) -> Result<Stage, String> {
    Stage::from_name(name).ok_or_else(|| {
        let names: Vec<_> = Stage::ALL.iter().map(|s| s.name()).collect();
        format!("unknown stage {name:?} (one of {})", names.join(", "))
    })
}

/// The default packing, `DIR/prepared_nN_p1e6/packing.csv`, made by `job` (the bench's method,
/// `METHOD`) when missing or made by another method (its earlier stages are resumed where their
/// settings match).
fn default_packing(job: &PrepareJob) -> anyhow::Result<Packing> {
    let path = job.dir.join("packing.csv");
    let made_by = if path.is_file() {
        let p = Packing::read(&path)?;
        let method = p
            .meta
            .get("method")
            .and_then(|m| m.as_str())
            .map(String::from);
        if method.as_deref() == Some(METHOD.name()) {
            return Ok(p);
        }
        Some(method.unwrap_or_else(|| "an unknown method".into()))
    } else {
        None
    };
    if let Some(m) = made_by {
        eprintln!(
            "bench: {} was made by {m}, not {}: preparing it again",
            path.display(),
            METHOD.name()
        );
    }
    eprintln!(
        "bench: preparing a packing of {} grains at {:e} Pa with {} in {} (cached)...",
        job.n,
        job.pressure,
        METHOD.name(),
        job.dir.display()
    );
    let done = prepare(job)?.ok_or_else(|| anyhow::anyhow!("the preparation stopped early"))?;
    Ok(done.packing)
}

/// The bench's own preparation: N grains of `material` (the paper's radii) at 1 MPa, seed 1.
fn default_job(n: usize, material: Material, out: &Path) -> PrepareJob {
    let dir = out.join(format!("prepared_n{n}_p1e6"));
    let mut job = PrepareJob::paper(n, DEFAULT_PRESSURE, 1, METHOD, dir);
    job.material = material;
    job
}

/// crossdem's speed-up over a row: particle-steps per second for the stepping stages, time to
/// solution for `affine_relax`, against crossdem with the most threads.
fn speedup(m: &Measured, all: &[Measured]) -> Option<f64> {
    let best = all
        .iter()
        .filter(|x| x.row.code == "crossdem" && x.row.stage == m.row.stage)
        .max_by_key(|x| x.row.threads)?;
    let to_solution = Stage::from_name(&m.row.stage).is_some_and(|s| s.to_solution());
    Some(if to_solution {
        m.row.wall_s / best.row.wall_s
    } else {
        best.row.particle_steps_per_s / m.row.particle_steps_per_s
    })
}

fn print_report(r: &BenchReport, threads: usize) {
    println!(
        "{:<9} {:<13} {:>6} {:>5} {:>7} {:>8} {:>10} {:>11} {:>9} {:>8} {:>7}",
        "code",
        "stage",
        "n",
        "procs",
        "threads",
        "steps",
        "wall_s",
        "p-steps/s",
        "xdem/code",
        "peak_MB",
        "B/part"
    );
    for m in &r.measured {
        let x = &m.row;
        let ratio = speedup(m, &r.measured)
            .map(|s| format!("{s:.2}"))
            .unwrap_or_default();
        println!(
            "{:<9} {:<13} {:>6} {:>5} {:>7} {:>8} {:>10.3} {:>11.3e} {:>9} {:>8.1} {:>7.0}",
            x.code,
            x.stage,
            x.n,
            x.procs,
            x.threads,
            x.steps,
            x.wall_s,
            x.particle_steps_per_s,
            ratio,
            x.peak_rss_bytes as f64 / 1e6,
            x.peak_rss_bytes as f64 / x.n as f64
        );
    }
    println!(
        "xdem/code: crossdem with {threads} thread(s) over the row (particle-steps/s; \
         affine_relax, prepare: time to solution)"
    );
    println!(
        "final states (start: p = {:.9e} Pa, KE = {:.6e} J):",
        r.initial_pressure, r.initial_kinetic
    );
    for m in &r.measured {
        let s = &m.state;
        println!(
            "  {:<9} {:<13} p{} t{}  p - p0 = {:+.6e} Pa  KE = {:.6e} J  imbalance = {:.3e}",
            s.code, s.stage, s.procs, s.threads, s.pressure_change, s.kinetic, s.imbalance
        );
    }
    for (name, apt) in &r.skipped {
        println!("{name}: not installed (apt-get install -y {apt}); skipped");
    }
}

fn csv_of<T: serde::Serialize>(rows: impl Iterator<Item = T>) -> anyhow::Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.serialize(r)?;
    }
    Ok(w.into_inner()?)
}

/// Run the benchmark, print the table, write `bench.csv` and `bench_state.csv`.
pub fn bench(a: BenchArgs) -> anyhow::Result<()> {
    check_range("--threads", a.threads as f64, 1.0, 1024.0, "need 1 to 1024")?;
    check_range(
        "--steps",
        a.steps as f64,
        1.0,
        1e12,
        "need at least one step",
    )?;
    check_range("--timeout", a.timeout, 1.0, 1e7, "need 1 s or more")?;
    if a.packing.is_none() {
        check_range("--n", a.n as f64, 20.0, 1e8, "need at least 20 grains")?;
    }
    a.codes.physics.check()?;
    if let Some(l) = &a.launcher {
        crate::codes::Launcher::parse(l)?;
        std::env::set_var(crate::codes::bench::LAUNCHER_VAR, l);
    }
    let (names, missing) = a.codes.to_run()?;
    let codes = named(all(), &names);
    let given = match &a.packing {
        Some(p) => Some((a.codes.format.read(p)?, p.clone())),
        None => None,
    };
    let physics = a
        .codes
        .physics
        .resolve(given.as_ref().map(|(p, path)| (p, path.as_path())))?;
    if physics.law != Law::HertzMindlin {
        return Err(InputError::flag(
            "--law",
            "bench times the Hertz-Mindlin scene in every code; give --law hertz-mindlin (or leave \
             it out)",
        )
        .into());
    }
    let _lock = crate::io::lock::lock_folder(&a.out)?;
    for line in &missing {
        eprintln!("not run: {line}");
    }
    // crossdem's stages read the packing again rather than hold it beside their System
    let (packing, job, reload): (_, _, Reload) = match given {
        Some((p, path)) => {
            let options = a.codes.format.options()?;
            let file = Unchanged::new(&path)?;
            (
                p,
                None,
                Box::new(move || file.read(|f| Ok(read_any(f, &options)?))),
            )
        }
        None => {
            let job = default_job(a.n, physics.material, &a.out);
            let p = default_packing(&job)?;
            let file = Unchanged::new(&job.dir.join("packing.csv"))?;
            (
                p,
                Some(job),
                Box::new(move || file.read(|f| Ok(Packing::read(f)?))),
            )
        }
    };
    if job.is_none() && a.stages.contains(&Stage::Prepare) {
        eprintln!("bench: prepare not run: it starts from the gas of the bench's own packing");
    }
    let settings = BenchSettings {
        scene: scene_for(
            packing,
            physics.material,
            (a.codes.physics.alpha, a.codes.physics.friction),
            (a.warmup, a.steps),
        ),
        stages: a.stages.clone(),
        prepare: job,
        threads: a.threads,
        codes,
        work_dir: a.out.join("runs"),
        timeout: Duration::from_secs_f64(a.timeout),
        progress: super::progress::Bars::reporter(),
        reload,
    };
    let report = bench_side_by_side(settings)?;
    print_report(&report, a.threads);
    write_atomic(
        &a.out.join("bench.csv"),
        &csv_of(report.measured.iter().map(|m| &m.row))?,
    )?;
    write_atomic(
        &a.out.join("bench_state.csv"),
        &csv_of(report.measured.iter().map(|m| &m.state))?,
    )?;
    Ok(())
}
