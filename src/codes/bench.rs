//! The side-by-side benchmark scene as the reference codes run it: the same packing, initial
//! velocities, law, time step, neighbour skin and (zero) damping, stepped at fixed cell; and the
//! runner that times a code by its own loop timer and samples its peak memory.

use super::runner::{run_logged, tail};
use super::{is_installed, ReferenceCode, TestSpec};
use crate::io::Packing;
use anyhow::{anyhow, bail, Context};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use std::path::Path;
use std::process::Command;
use std::time::Duration;

/// What a benchmark row measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// Undamped dynamics with Hertz-Mindlin (alpha = 1, Coulomb friction): history, rotations.
    Frictional,
    /// Undamped dynamics with the normal Hertz law only.
    Frictionless,
    /// One affine uniaxial strain step (+e) and relaxation to the spec's tolerance, each code by
    /// its own relaxation: time to solution.
    AffineRelax,
    /// A frictionless packing at the target pressure made from the scene's gas, each code as its
    /// users would make it (`PrepareScene`): time to solution.
    Prepare,
}

impl Stage {
    /// Every stage, in table order.
    pub const ALL: [Stage; 4] = [
        Stage::Frictional,
        Stage::Frictionless,
        Stage::AffineRelax,
        Stage::Prepare,
    ];

    /// The name in bench.csv.
    pub fn name(&self) -> &'static str {
        match self {
            Stage::Frictional => "frictional",
            Stage::Frictionless => "frictionless",
            Stage::AffineRelax => "affine_relax",
            Stage::Prepare => "prepare",
        }
    }

    /// The stage of a bench.csv name.
    pub fn from_name(name: &str) -> Option<Stage> {
        Stage::ALL.into_iter().find(|s| s.name() == name)
    }

    /// True when the stage's law has tangential forces.
    pub fn frictional(&self) -> bool {
        !matches!(self, Stage::Frictionless | Stage::Prepare)
    }

    /// True when the row is a time to solution (its `steps` are what the code needed), false for
    /// the stepping stages (a fixed number of steps).
    pub fn to_solution(&self) -> bool {
        matches!(self, Stage::AffineRelax | Stage::Prepare)
    }
}

/// The `prepare` stage: the gas every code starts from and the state it must reach, a static
/// frictionless packing (the scene's normal Hertz law) at `pressure`, with the settings of
/// crossdem's preparation that a reference code's input reuses (rates, damping, time step).
#[derive(Debug, Clone)]
pub struct PrepareScene {
    /// The gas: positions, radii and cubic cell every code starts from.
    pub gas: Packing,
    /// Target pressure, Pa (Love-Weber, compression positive).
    pub pressure: f64,
    /// Done when |p - P| / P is below this ...
    pub tol_pressure: f64,
    /// ... and the force-imbalance ratio below this.
    pub tol_imbalance: f64,
    /// Time step, s.
    pub dt: f64,
    /// Viscous damping rate gamma (F -= gamma m v), 1/s.
    pub gamma: f64,
    /// Linear strain rate of the gas compression, 1/s.
    pub gas_rate: f64,
    /// The gas compression stops at this packing fraction (below random close packing).
    pub phi_stop: f64,
    /// Steps over which a pressure servo closes the pressure error.
    pub servo_steps: f64,
    /// Step budget of each part of a run.
    pub max_steps: u64,
}

/// The identical scene every code runs.
#[derive(Debug, Clone)]
pub struct BenchScene {
    /// The packing (positions, radii, cell).
    pub packing: Packing,
    /// Law, time step, skin, strain and tolerance (alpha = 1, friction from the spec).
    pub spec: TestSpec,
    /// Untimed steps before the timed ones.
    pub warmup: u64,
    /// Timed steps of the stepping stages.
    pub steps: u64,
    /// The `prepare` stage's job, when the scene has a gas (the bench's own packing).
    pub prepare: Option<PrepareScene>,
}

impl BenchScene {
    /// Initial velocities of the stepping stages, m/s (spins start at zero): generated on each
    /// call (the same seeded bits), so that no copy stays beside a code's own.
    pub fn velocities(&self) -> Vec<Vector3<f64>> {
        initial_velocities(&self.packing, self.spec.dt)
    }

    /// The spec of a stage: the scene's, with alpha = 0 (no tangential force) when frictionless.
    pub fn spec_for(&self, stage: Stage) -> TestSpec {
        let mut s = self.spec;
        if !stage.frictional() {
            s.alpha = 0.0;
        }
        s
    }
}

/// The initial velocities of the stepping stages: uniform in a cube of half-width
/// 1e-6 r_max / dt per component (a grain moves ~1e-3 r_max in 1000 steps, about the mean
/// overlap at 1 MPa: contacts load, slide and turn over), seeded, so every run gets the same bits.
pub fn initial_velocities(p: &Packing, dt: f64) -> Vec<Vector3<f64>> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let vmax = 1e-3 * p.max_radius() / (1000.0 * dt);
    (0..p.len())
        .map(|_| {
            Vector3::new(
                rng.gen_range(-1.0..1.0),
                rng.gen_range(-1.0..1.0),
                rng.gen_range(-1.0..1.0),
            ) * vmax
        })
        .collect()
}

/// What a code reports of one run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CodeTiming {
    /// The code's own loop time of the timed steps, s.
    pub loop_s: f64,
    /// Steps in that time (for `affine_relax`: affine plus relaxation steps).
    pub steps: u64,
    /// Love-Weber pressure after the run, Pa (compression positive).
    pub pressure: f64,
    /// Translational kinetic energy after the run, J (at the full step).
    pub kinetic: f64,
    /// Force-imbalance ratio after the run (`affine_relax`; NaN for the stepping stages).
    pub imbalance: f64,
}

/// One timed run of a code, with the peak memory of its processes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CodeRun {
    /// What the code measured.
    pub timing: CodeTiming,
    /// Largest sum of VmHWM over the code's processes (MPI ranks included, `mpirun` and `orted`
    /// not) seen while it ran, bytes.
    pub peak_rss_bytes: u64,
}

/// The file of `key value` lines a bench input writes in its run directory ([`CodeTiming::read`]).
pub const BENCH_RESULT: &str = "bench_result.txt";

/// A reference code that can run the benchmark scene.
pub trait BenchCode: ReferenceCode {
    /// Whether the code runs `stage` (every code runs the stepping stages and `affine_relax`;
    /// `prepare` only where its input is written).
    fn supports(&self, stage: Stage) -> bool {
        stage != Stage::Prepare
    }
    /// The (processes, threads) configurations to measure with at most `threads` of either.
    fn configurations(&self, threads: usize) -> Vec<(usize, usize)>;
    /// Write the run directory of `stage` into `dir`.
    fn emit_bench(&self, scene: &BenchScene, stage: Stage, dir: &Path) -> anyhow::Result<()>;
    /// The command that runs it with `procs` MPI processes and `threads` threads.
    fn bench_command(&self, procs: usize, threads: usize) -> Command;
    /// The code's own loop time of the finished run in `dir`, s, where its log has one; `None`:
    /// the `loop_s` line its input wrote.
    fn loop_time(&self, _dir: &Path, _stage: Stage) -> anyhow::Result<Option<f64>> {
        Ok(None)
    }
    /// Read the finished run: [`BENCH_RESULT`] with [`BenchCode::loop_time`].
    fn read_bench(
        &self,
        dir: &Path,
        _scene: &BenchScene,
        stage: Stage,
    ) -> anyhow::Result<CodeTiming> {
        CodeTiming::read(&dir.join(BENCH_RESULT), stage, self.loop_time(dir, stage)?)
    }
}

/// Every reference code, as a benchmark.
pub fn all() -> Vec<&'static dyn BenchCode> {
    vec![
        &super::lammps::Lammps,
        &super::liggghts::Liggghts,
        &super::yade::Yade,
    ]
}

/// The configurations of an MPI code: serial, and `threads` processes of one thread.
pub fn mpi_configurations(threads: usize) -> Vec<(usize, usize)> {
    let mut c = vec![(1, 1)];
    if threads > 1 {
        c.push((threads, 1));
    }
    c
}

/// The environment variable `bench --launcher CMD` sets for its run: the command that starts the
/// MPI rows (e.g. `srun -n 64`), in place of the default `mpirun` line.
pub const LAUNCHER_VAR: &str = "CROSSDEM_BENCH_LAUNCHER";

/// The MPI rows' command: `$CROSSDEM_BENCH_LAUNCHER` (`bench --launcher`, checked there) before
/// the program, else `mpirun` with what a shared machine and a root account need; the serial
/// rows run the program alone.
pub fn mpi_command(program: &Path, procs: usize) -> Command {
    let given = std::env::var(LAUNCHER_VAR)
        .ok()
        .and_then(|s| super::Launcher::parse(&s).ok());
    if let (true, Some(l)) = (procs > 1, given) {
        return l.command(program);
    }
    if procs > 1 {
        let mut c = Command::new("mpirun");
        c.args([
            "--allow-run-as-root",
            "--oversubscribe",
            "--bind-to",
            "none",
        ])
        .args(["-np", &procs.to_string()])
        .arg(program);
        c
    } else {
        Command::new(program)
    }
}

impl CodeTiming {
    /// Read the `key value` lines a bench input writes (`bench_result.txt`): `steps`, `pressure`,
    /// and `kinetic` (stepping) or `imbalance` (`affine_relax`, `prepare`); `loop_s` from the file unless
    /// given (a loop time from the code's log).
    pub fn read(path: &Path, stage: Stage, loop_s: Option<f64>) -> anyhow::Result<CodeTiming> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        let mut map = std::collections::HashMap::new();
        for (k, line) in text.lines().enumerate() {
            let mut w = line.split_whitespace();
            if let (Some(key), Some(v)) = (w.next(), w.next()) {
                let x: f64 = v.parse().map_err(|_| {
                    anyhow!("{}:{}: {key}: {v:?} is not a number", path.display(), k + 1)
                })?;
                map.insert(key, x);
            }
        }
        let get = |name: &str| {
            map.get(name)
                .copied()
                .ok_or_else(|| anyhow!("{}: no `{name}` line", path.display()))
        };
        let relax = stage.to_solution();
        Ok(CodeTiming {
            loop_s: match loop_s {
                Some(t) => t,
                None => get("loop_s")?,
            },
            steps: get("steps")? as u64,
            pressure: get("pressure")?,
            kinetic: if relax { f64::NAN } else { get("kinetic")? },
            imbalance: if relax { get("imbalance")? } else { f64::NAN },
        })
    }
}

/// MPI launchers and daemons: not the code's own memory.
const MPI_RUNTIME: [&str; 3] = ["mpirun", "orterun", "orted"];

/// Sum of VmHWM (bytes) over `root` and its live descendants, MPI launchers and daemons left out
/// (the ranks of `mpirun` and a singleton's `orted` are not in the root's process group).
fn tree_hwm(root: u32) -> u64 {
    let Ok(dir) = std::fs::read_dir("/proc") else {
        return 0;
    };
    // (pid, ppid, command) of every process
    let mut procs = Vec::new();
    for e in dir.flatten() {
        let Some(pid) = e.file_name().to_str().and_then(|s| s.parse::<u32>().ok()) else {
            continue;
        };
        let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else {
            continue;
        };
        // `pid (comm) state ppid ...`
        let Some((head, rest)) = stat.rsplit_once(')') else {
            continue;
        };
        let comm = head.split_once('(').map_or("", |(_, c)| c).to_string();
        if let Some(ppid) = rest
            .split_whitespace()
            .nth(1)
            .and_then(|g| g.parse::<u32>().ok())
        {
            procs.push((pid, ppid, comm));
        }
    }
    let mut tree = vec![root];
    let mut k = 0;
    while k < tree.len() {
        let parent = tree[k];
        tree.extend(procs.iter().filter(|p| p.1 == parent).map(|p| p.0));
        k += 1;
    }
    procs
        .iter()
        .filter(|p| tree.contains(&p.0) && !MPI_RUNTIME.contains(&p.2.as_str()))
        .map(|p| {
            std::fs::read_to_string(format!("/proc/{}/status", p.0))
                .ok()
                .and_then(|s| {
                    s.lines()
                        .find(|l| l.starts_with("VmHWM:"))
                        .and_then(|l| l.split_whitespace().nth(1)?.parse::<u64>().ok())
                })
                .unwrap_or(0)
                * 1024
        })
        .sum()
}

/// Emit, run (killed after `timeout`) and read one benchmark run of `code` in `dir`; stdout and
/// stderr go to `dir/log.txt`.
pub fn run_bench(
    code: &dyn BenchCode,
    scene: &BenchScene,
    stage: Stage,
    (procs, threads): (usize, usize),
    dir: &Path,
    timeout: Duration,
) -> anyhow::Result<CodeRun> {
    if !is_installed(code) {
        bail!("{}", super::runner::not_installed(code));
    }
    if !code.supports(stage) {
        bail!(
            "{} has no input for the {} stage",
            code.name(),
            stage.name()
        );
    }
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    code.emit_bench(scene, stage, dir)?;
    let mut peak = 0;
    let what = format!("{} ({})", code.name(), stage.name());
    let status = run_logged(
        code.bench_command(procs, threads),
        dir,
        &what,
        timeout,
        |pid| peak = peak.max(tree_hwm(pid)),
    )?;
    match code.read_bench(dir, scene, stage) {
        Ok(timing) => Ok(CodeRun {
            timing,
            peak_rss_bytes: peak,
        }),
        Err(e) => bail!(
            "{what} exited with {status} and its results cannot be read: {e:#}; the end of its \
             log ({}):\n{}",
            dir.join("log.txt").display(),
            tail(&dir.join("log.txt"), 30)
        ),
    }
}
