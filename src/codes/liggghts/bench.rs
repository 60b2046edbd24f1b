//! The benchmark scene for LIGGGHTS: `in.bench` steps the packing with its initial velocities
//! (a `Velocities` section in the data file) under `fix nve/sphere`, with the moduli run's law
//! (`hertz/stiffness`, kn = 4/3 Y*, kt = 8 G*) but zero contact damping (gamman = gammat = 0);
//! frictionless is `tangential no_history` with friction 0. `affine_relax` is the moduli input
//! with its single uniaxial +e pass. Timing is LIGGGHTS' own `Loop time` of the marked runs.

use super::emit::{data_file, num, write_cases, PREAMBLE};
use super::parse::{loop_times, read_pass};
use super::{Liggghts, CASES, INPUT, LOG};
use crate::codes::bench::{
    mpi_command, mpi_configurations, BenchCode, BenchScene, CodeTiming, Stage, BENCH_RESULT,
};
use anyhow::{anyhow, Context};
use std::fmt::Write as _;
use std::path::Path;
use std::process::Command;

/// The input of a benchmark run directory.
pub const BENCH_INPUT: &str = "in.bench";

/// The stepping stages' input.
fn stepping_input(scene: &BenchScene, stage: Stage) -> String {
    let spec = scene.spec_for(stage);
    let m = &spec.material;
    let (tangential, mu) = if stage.frictional() {
        ("history", spec.friction)
    } else {
        ("no_history", 0.0)
    };
    format!(
        "\
# crossdem bench, stage {stage}: {n} grains stepped at fixed cell, no damping (contact dampers
# at zero), from the initial velocities in bench.data; {w} warm-up steps, then {s} timed steps.
# kn = 4/3 Y* = {kn}, kt = alpha 8 G* = {kt} (model hertz/stiffness multiplies by sqrt(R* delta)).
{preamble}read_data       bench.data
neighbor        {skin} bin
neigh_modify    delay 0
fix             kn all property/global kn peratomtypepair 1 {kn}
fix             kt all property/global kt peratomtypepair 1 {kt}
fix             gamman all property/global gamman peratomtypepair 1 0
fix             gammat all property/global gammat peratomtypepair 1 0
fix             cof all property/global coefficientFriction peratomtypepair 1 {mu}
pair_style      gran model hertz/stiffness tangential {tangential}
pair_coeff      * *
timestep        {dt}
fix             integrate all nve/sphere
compute         ke all ke
compute         p all pressure thermo_temp virial
variable        pfin equal c_p
variable        kfin equal c_ke
thermo_style    custom step c_p c_ke
thermo          {s}
print           \"crossdem case warmup begin\"
run             {w}
print           \"crossdem case warmup end\"
print           \"crossdem case timed begin\"
run             {s}
print           \"crossdem case timed end\"
print           \"pressure ${{pfin}}\" file {BENCH_RESULT}
print           \"kinetic ${{kfin}}\" append {BENCH_RESULT}
print           \"steps {s}\" append {BENCH_RESULT}
",
        stage = stage.name(),
        preamble = PREAMBLE,
        n = scene.packing.len(),
        w = scene.warmup,
        s = scene.steps,
        kn = num(4.0 / 3.0 * m.e_star()),
        kt = num(spec.alpha * 8.0 * m.g_star()),
        mu = num(mu),
        skin = num(spec.skin),
        dt = num(spec.dt),
    )
}

impl BenchCode for Liggghts {
    fn configurations(&self, threads: usize) -> Vec<(usize, usize)> {
        mpi_configurations(threads)
    }

    fn emit_bench(&self, scene: &BenchScene, stage: Stage, dir: &Path) -> anyhow::Result<()> {
        let _ = std::fs::remove_file(dir.join(BENCH_RESULT));
        let spec = scene.spec_for(stage);
        if stage == Stage::AffineRelax {
            write_cases(
                &scene.packing,
                Path::new("bench.csv"),
                &spec,
                dir,
                &CASES[1..2],
            )?;
            let (from, to) = (dir.join(INPUT), dir.join(BENCH_INPUT));
            return std::fs::rename(&from, &to)
                .with_context(|| format!("cannot rename {} to {}", from.display(), to.display()));
        }
        let mut data = data_file(&scene.packing, "bench", spec.material.density);
        let _ = writeln!(data, "\nVelocities\n");
        for (id, v) in scene.packing.ids.iter().zip(&scene.velocities()) {
            let _ = writeln!(data, "{id} {} {} {} 0 0 0", num(v.x), num(v.y), num(v.z));
        }
        for (name, text) in [
            ("bench.data", data),
            (BENCH_INPUT, stepping_input(scene, stage)),
        ] {
            crate::io::write_atomic(&dir.join(name), text.as_bytes())
                .with_context(|| format!("cannot write {}", dir.join(name).display()))?;
        }
        Ok(())
    }

    fn bench_command(&self, procs: usize, _threads: usize) -> Command {
        let mut c = mpi_command(&crate::codes::runner::executable(self), procs);
        c.args(["-in", BENCH_INPUT, "-log", LOG]);
        c
    }

    fn read_bench(
        &self,
        dir: &Path,
        scene: &BenchScene,
        stage: Stage,
    ) -> anyhow::Result<CodeTiming> {
        let log_path = dir.join(LOG);
        let log = std::fs::read_to_string(&log_path)
            .with_context(|| format!("cannot read {}", log_path.display()))?;
        let times = loop_times(&log);
        if stage == Stage::AffineRelax {
            let case = &CASES[1];
            let p = &scene.packing;
            let mean_radius = p.radius.iter().sum::<f64>() / p.len() as f64;
            let pass = read_pass(dir, case, &times, mean_radius, true)?;
            return Ok(CodeTiming {
                loop_s: pass.wall,
                steps: scene.spec.affine_steps + pass.status.steps,
                pressure: pass.relaxed.trace() / 3.0,
                kinetic: f64::NAN,
                imbalance: pass.residual,
            });
        }
        let loop_s = *times
            .get("timed")
            .ok_or_else(|| anyhow!("{} has no loop time of the timed run", log_path.display()))?;
        CodeTiming::read(&dir.join(BENCH_RESULT), stage, Some(loop_s))
    }
}
