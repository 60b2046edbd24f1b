//! The benchmark scene for YADE: the moduli input's parameter block and functions (the same
//! scene, law and stopping rule), followed by a benchmark main part. The stepping stages drop the
//! per-step `PyRunner`, set `NewtonIntegrator(damping=0)`, free every DOF and give the grains the
//! initial velocities of `velocities.txt`; `affine_relax` runs the moduli input's uniaxial +e
//! affine step and relaxation. The timed part is `O.run(n, True)` timed inside the script.

use super::input::{functions, py, with_relax};
use super::Yade;
use crate::codes::bench::{BenchCode, BenchScene, Stage, BENCH_RESULT};
use crate::io::write_atomic;
use crate::io::PackingFile;
use anyhow::Context;
use std::fmt::Write as _;
use std::path::Path;
use std::process::Command;

/// The input of a benchmark run directory.
pub const BENCH_INPUT: &str = "bench.py";

/// The stepping stages' main part.
const STEPPING: &str = r#"
# ---- benchmark: undamped stepping from the initial velocities ---------------------------------
VELOCITIES = [tuple(float(x) for x in l.split()) for l in open("velocities.txt")]
build_scene()
O.engines = [e for e in O.engines if not isinstance(e, PyRunner)]
newton = [e for e in O.engines if isinstance(e, NewtonIntegrator)][0]
newton.damping = 0.0
for b, v in zip(O.bodies, VELOCITIES):
    b.state.blockedDOFs = ""
    b.state.vel = Vector3(*v)
O.run(WARMUP, True)
t0 = time.time()
O.run(STEPS, True)
loop_s = time.time() - t0
# YADE's velocities are at half steps and its forces lag the positions by one step: one more
# force evaluation with the integrator off gives the forces at the final positions and the
# full-step velocities v + dt/2 F/m (no damping), as velocity Verlet has them.
newton.dead = True
O.step()
kinetic = 0.0
for b in O.bodies:
    m = b.state.mass
    v = b.state.vel + O.forces.f(b.id) * (0.5 * O.dt / m)
    kinetic += 0.5 * m * v.squaredNorm()
s, _ = stress()
with open("bench_result.txt", "w") as f:
    f.write("loop_s %r\nsteps %d\npressure %r\nkinetic %r\n"
            % (loop_s, STEPS, float(numpy.trace(s)) / 3.0, kinetic))
"#;

/// The `affine_relax` main part: one test of the moduli input's loop (`# <relax.py>` stands for the
/// relaxation it shares with that loop).
const AFFINE_RELAX: &str = r#"
# ---- benchmark: the uniaxial +e affine step and relaxation, timed together ---------------------
build_scene()
O.step()
t0 = time.time()
O.cell.velGrad = affine_velocity_gradient(TESTS["uniaxial"], 1.0)
O.run(AFFINE_STEPS, True)
O.cell.velGrad = Matrix3.Zero
O.step()
# <relax.py>
loop_s = time.time() - t0
steps = O.iter - it0 + AFFINE_STEPS + 1
residual = final_imbalance()
s, _ = stress()
with open("bench_result.txt", "w") as f:
    f.write("loop_s %r\nsteps %d\npressure %r\nimbalance %r\n"
            % (loop_s, steps, float(numpy.trace(s)) / 3.0, residual))
"#;

impl BenchCode for Yade {
    fn configurations(&self, threads: usize) -> Vec<(usize, usize)> {
        (1..=threads).map(|t| (1, t)).collect()
    }

    fn emit_bench(&self, scene: &BenchScene, stage: Stage, dir: &Path) -> anyhow::Result<()> {
        let _ = std::fs::remove_file(dir.join(BENCH_RESULT));
        let spec = scene.spec_for(stage);
        scene
            .packing
            .write(&dir.join("packing.csv"))
            .with_context(|| format!("cannot write the packing into {}", dir.display()))?;
        let mut s = functions(&scene.packing, "bench packing", &spec)?;
        if stage == Stage::AffineRelax {
            s.push_str(&with_relax(AFFINE_RELAX));
        } else {
            let _ = writeln!(s, "WARMUP = {}\nSTEPS = {}", scene.warmup, scene.steps);
            s.push_str(STEPPING);
            let mut v = String::with_capacity(72 * scene.packing.len());
            for x in &scene.velocities() {
                let _ = writeln!(
                    v,
                    "{} {} {}",
                    py("vx", x.x)?,
                    py("vy", x.y)?,
                    py("vz", x.z)?
                );
            }
            write_atomic(&dir.join("velocities.txt"), v.as_bytes())?;
        }
        write_atomic(&dir.join(BENCH_INPUT), s.as_bytes())?;
        Ok(())
    }

    /// `yade -jT`: T OpenMP threads (YADE has no MPI path here).
    fn bench_command(&self, _procs: usize, threads: usize) -> Command {
        let mut c = Command::new(crate::codes::runner::executable(self));
        c.args([&format!("-j{threads}"), "-n", "-x", BENCH_INPUT]);
        c
    }
}
