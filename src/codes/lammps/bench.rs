//! The benchmark scene for LAMMPS: `in.bench` steps the packing with its initial velocities
//! (a `Velocities` section in the data file) under `fix nve/sphere` and no damping, with the
//! moduli run's law (`pair_lines`) and neighbour settings; `affine_relax` reuses the moduli run's
//! set-up, its uniaxial +e affine step and its relaxation block. Timing is LAMMPS' own `Loop time`
//! of the marked runs; the final state goes to `bench_result.txt`. `prepare` is the deck of
//! `prepare.rs`.

use super::deform::Case;
use super::input::{
    case_file, data_file, frictionless, num, pair_lines, relax_block, setup_file, CHECK_EVERY,
};
use super::output::read_log;
use super::prepare::{gas_data, prepare_input};
use super::Lammps;
use crate::codes::bench::{
    mpi_command, mpi_configurations, BenchCode, BenchScene, Stage, BENCH_RESULT,
};
use crate::measure::survey::survey;
use crate::spec::TestKind;
use anyhow::{anyhow, Context};
use std::fmt::Write as _;
use std::path::Path;
use std::process::Command;

/// The input of a benchmark run directory.
pub const BENCH_INPUT: &str = "in.bench";

/// The stepping stages: the data file with velocities and the lean input.
fn stepping_input(scene: &BenchScene, stage: Stage) -> String {
    let spec = scene.spec_for(stage);
    format!(
        "\
# crossdem bench, stage {stage}: {n} grains stepped at fixed cell, no damping, from the initial
# velocities in bench.data; {w} warm-up steps, then {s} timed steps (the `crossdem run timed`
# loop time). Law as in crossdem's moduli runs.
units           si
atom_style      sphere
boundary        p p p
newton          off
comm_modify     vel yes
read_data       bench.data
{pair}
neighbor        {skin} bin
neigh_modify    delay 0 every 1 check yes
timestep        {dt}
fix             integrate all nve/sphere
compute         virial all pressure NULL virial
compute         ke all ke
thermo_style    custom step c_virial c_ke
thermo_modify   format float %.17g
thermo          {s}
print           \"crossdem run warmup\"
run             {w}
print           \"crossdem run timed\"
run             {s}
print           \"pressure $(c_virial:%.17g)\" file {BENCH_RESULT} screen no
print           \"kinetic $(c_ke:%.17g)\" append {BENCH_RESULT} screen no
print           \"steps {s}\" append {BENCH_RESULT} screen no
",
        stage = stage.name(),
        n = scene.packing.len(),
        w = scene.warmup,
        s = scene.steps,
        pair = pair_lines(&spec),
        skin = num(spec.skin),
        dt = num(spec.dt),
    )
}

/// `affine_relax`: set-up, the uniaxial +e affine step and the relaxation of the moduli run.
fn affine_relax_input(scene: &BenchScene) -> String {
    let spec = scene.spec_for(Stage::AffineRelax);
    let mut s = String::new();
    let _ = write!(
        s,
        "\
# crossdem bench, stage affine_relax: the moduli run's uniaxial +e affine step ({na} steps with
# affine velocities) and its relaxation to imbalance {tol}; the `crossdem run affine_relax` loop
# time is the time to solution.
variable        tol          equal {tol}
variable        max_steps    equal {max}
variable        check        equal {CHECK_EVERY}
include         setup.lmp
print           \"crossdem run affine_relax\"
include         case_uniaxial_plus.lmp
fix             affine all nve/noforce
run             {na}
unfix           affine
unfix           cell
velocity        all set 0 0 0 units box
set             group all omega 0 0 0
run             0
{relax}print           \"pressure $((c_virial[1]+c_virial[2]+c_virial[3])/3:%.17g)\" file {BENCH_RESULT} screen no
print           \"imbalance $(v_imbalance:%.17g)\" append {BENCH_RESULT} screen no
print           \"steps $(step)\" append {BENCH_RESULT} screen no
",
        na = spec.affine_steps,
        tol = num(spec.tol),
        max = spec.max_steps,
        relax = relax_block(&scene.packing, &spec),
    );
    s
}

/// The data file with a `Velocities` section (id vx vy vz wx wy wz; spins zero).
fn data_with_velocities(scene: &BenchScene, density: f64) -> String {
    let p = &scene.packing;
    let mut s = data_file(p, "bench", density);
    let _ = writeln!(s, "\nVelocities\n");
    for (id, v) in p.ids.iter().zip(&scene.velocities()) {
        let _ = writeln!(s, "{id} {} {} {} 0 0 0", num(v.x), num(v.y), num(v.z));
    }
    s
}

impl BenchCode for Lammps {
    fn supports(&self, _stage: Stage) -> bool {
        true
    }

    fn configurations(&self, threads: usize) -> Vec<(usize, usize)> {
        mpi_configurations(threads)
    }

    fn emit_bench(&self, scene: &BenchScene, stage: Stage, dir: &Path) -> anyhow::Result<()> {
        let write = |name: &str, text: String| -> anyhow::Result<()> {
            crate::io::write_atomic(&dir.join(name), text.as_bytes())
                .with_context(|| format!("cannot write {}", dir.join(name).display()))
        };
        let _ = std::fs::remove_file(dir.join(BENCH_RESULT));
        let spec = scene.spec_for(stage);
        let density = spec.material.density;
        if stage == Stage::Prepare {
            let ps = scene
                .prepare
                .as_ref()
                .ok_or_else(|| anyhow!("the scene has no gas for the prepare stage"))?;
            write("gas.data", gas_data(ps, density))?;
            return write(BENCH_INPUT, prepare_input(ps, &spec));
        }
        if stage == Stage::AffineRelax {
            let p = &scene.packing;
            if frictionless(&spec) {
                return Err(anyhow!("the affine_relax stage is frictional"));
            }
            let overlap = survey(p, &spec.material, spec.alpha).mean_overlap_ratio;
            let case = Case {
                test: TestKind::Uniaxial,
                sign: 1,
            };
            write("packing.data", data_file(p, "bench", density))?;
            write("setup.lmp", setup_file(p, &spec))?;
            write(
                "case_uniaxial_plus.lmp",
                case_file(&case, p, &spec, overlap),
            )?;
            write(BENCH_INPUT, affine_relax_input(scene))
        } else {
            write("bench.data", data_with_velocities(scene, density))?;
            write(BENCH_INPUT, stepping_input(scene, stage))
        }
    }

    fn bench_command(&self, procs: usize, _threads: usize) -> Command {
        let mut c = mpi_command(&crate::codes::runner::executable(self), procs);
        c.args(["-in", BENCH_INPUT]);
        c
    }

    fn loop_time(&self, dir: &Path, stage: Stage) -> anyhow::Result<Option<f64>> {
        let log = read_log(&dir.join("log.lammps"))?;
        let run = match stage {
            Stage::AffineRelax | Stage::Prepare => stage.name(),
            Stage::Frictional | Stage::Frictionless => "timed",
        };
        let loop_s = *log
            .loop_time
            .get(run)
            .ok_or_else(|| anyhow!("log.lammps has no loop time for `crossdem run {run}`"))?;
        Ok(Some(loop_s))
    }
}
