//! The LAMMPS run directory: the packing as a data file, the shared set-up, one file per strained
//! run with its deformation, the measurement block and the driver `in.moduli` that loops over them.

use super::deform::{Case, LammpsDeformation};
pub use super::law::pair_lines;
use super::law::{normal_doc, setup_doc, stiffest_doc, tangential_doc};
use crate::io::Packing;
use crate::spec::{Fault, TestSpec};
use std::fmt::Write as _;

/// Steps between two checks of the stopping rule.
pub const CHECK_EVERY: u64 = 100;

/// Drag rate of the damped dynamics (frictional relaxation), in units of 1 / dt_crit: each grain
/// feels -gamma v with gamma = this x mean grain mass / dt_crit.
pub const DRAG_PER_DT_CRIT: f64 = 0.7;

/// A number as LAMMPS reads it back to the same double (shortest round trip, no negative zero).
pub fn num(x: f64) -> String {
    if x == 0.0 {
        "0".into()
    } else {
        format!("{x:e}")
    }
}

/// True when the law has no tangential force: alpha = 0 or friction = 0. Then the relaxation is
/// FIRE (valid: no torques); otherwise damped dynamics with rotations.
pub fn frictionless(spec: &TestSpec) -> bool {
    spec.alpha == 0.0 || spec.friction == 0.0
}

/// The mean grain mass, kg.
fn mean_mass(p: &Packing, density: f64) -> f64 {
    let v: f64 = p
        .radius
        .iter()
        .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3))
        .sum();
    density * v / p.len() as f64
}

/// The drag coefficient gamma of `fix viscous`, kg/s.
pub fn drag(p: &Packing, spec: &TestSpec) -> f64 {
    DRAG_PER_DT_CRIT * mean_mass(p, spec.material.density) / spec.dt_crit
}

/// `packing.data`: atom_style sphere (id type diameter density x y z), a triclinic cell (always,
/// so the shear test can tilt it) with its corner at the origin.
pub fn data_file(p: &Packing, source: &str, density: f64) -> String {
    let h = p.cell.matrix();
    let mut s = String::with_capacity(96 * p.len() + 512);
    let _ = writeln!(
        s,
        "LAMMPS data file: packing {source}, {} grains (written by crossdem emit --code lammps)\n",
        p.len()
    );
    let _ = writeln!(s, "{} atoms\n1 atom types\n", p.len());
    let _ = writeln!(s, "0 {} xlo xhi", num(h[(0, 0)]));
    let _ = writeln!(s, "0 {} ylo yhi", num(h[(1, 1)]));
    if p.dim() == 2 {
        // LAMMPS' 2D box straddles z = 0, where the grains are
        let _ = writeln!(
            s,
            "{} {} zlo zhi",
            num(-0.5 * h[(2, 2)]),
            num(0.5 * h[(2, 2)])
        );
    } else {
        let _ = writeln!(s, "0 {} zlo zhi", num(h[(2, 2)]));
    }
    let _ = writeln!(
        s,
        "{} {} {} xy xz yz\n",
        num(h[(0, 1)]),
        num(h[(0, 2)]),
        num(h[(1, 2)])
    );
    let _ = writeln!(s, "Atoms # sphere\n");
    crate::codes::atom_lines(&mut s, p, density, num, |x| [x.x, x.y, x.z]);
    s
}

/// The end of a 2D `setup.lmp`: z and the spins about x and y held at zero.
const ENFORCE_2D: &str = "
# 2D: disks in the x-y plane (spheres' masses 4/3 pi r^3 rho and inertias 2/5 m r^2, as crossdem's):
# fix enforce2d zeroes f_z, v_z and the torques and spins about x and y every step.
fix             plane all enforce2d
";

/// `setup.lmp`: read again after every `clear`.
pub fn setup_file(p: &Packing, spec: &TestSpec) -> String {
    let rmean = p.radius.iter().sum::<f64>() / p.len() as f64;
    format!(
        "\
# Shared set-up, included by in.moduli at the start of every run (after `clear`):
# the packing, the contact law, the time step and the measurements.

units           si
{dimension}atom_style      sphere
boundary        p p p
newton          off
comm_modify     vel yes
timer           loop
read_data       packing.data

{law}
{pair}
neighbor        {skin} bin
neigh_modify    delay 0 every 1 check yes
timestep        {dt}

# Measurements. `fix store/force` keeps the net contact force on each grain before a later fix
# adds any drag; pair/local gives each contact's normal force, tangential force (on the first
# grain) and branch vector x_1 - x_2, property/local the ids of its two grains.
fix             contact all store/force
compute         virial all pressure NULL virial
compute         pair all pair/local force p1 p2 p3 p10 p11 p12 cutoff radius
compute         ids all property/local patom1 patom2 cutoff radius
compute         torque all property/atom tqx tqy tqz
variable        fnet atom sqrt(f_contact[1]^2+f_contact[2]^2+f_contact[3]^2)
variable        tnet atom sqrt(c_torque[1]^2+c_torque[2]^2+c_torque[3]^2)
compute         grain all reduce ave v_fnet v_tnet
compute         fcontact all reduce ave c_pair[1]

# Force-imbalance ratio: mean |net contact force| / mean contact force (its normal part: the
# tangential part is orders of magnitude smaller at these strains); for torques the same over
# the mean radius {rmean} m; the larger of the two.
variable        fratio equal c_grain[1]/c_fcontact
variable        tratio equal c_grain[2]/(c_fcontact*{rmean})
variable        imbalance equal v_fratio*(v_fratio>=v_tratio)+v_tratio*(v_fratio<v_tratio)

thermo_style    custom step v_imbalance &
                c_virial[1] c_virial[2] c_virial[3] c_virial[4] c_virial[5] c_virial[6]
thermo_modify   format float %.17g
thermo          {check}
{enforce}",
        dimension = if p.dim() == 2 {
            "dimension       2\n"
        } else {
            ""
        },
        enforce = if p.dim() == 2 { ENFORCE_2D } else { "" },
        law = setup_doc(spec),
        pair = pair_lines(spec),
        skin = num(spec.skin),
        dt = num(spec.dt),
        check = CHECK_EVERY,
        rmean = num(rmean),
    )
}

/// `measure.lmp`: the state of the run `${run}` at stage `${stage}`.
pub fn measure_file() -> String {
    "\
# Measure the state of run ${run} at stage ${stage}: zero the velocities and spins, evaluate
# the forces once without advancing the tangential history (run 0), write every contact and
# append the step, volume, imbalance and virial stress (compression positive) to results.txt.

velocity        all set 0 0 0 units box
set             group all omega 0 0 0
dump            contacts all local 1 contacts_${run}_${stage}.txt &
                c_ids[1] c_ids[2] c_pair[1] c_pair[2] c_pair[3] c_pair[4] &
                c_pair[5] c_pair[6] c_pair[7]
dump_modify     contacts format float %.17g
run             0
undump          contacts
print           \"${run} ${stage} $(step) $(vol:%.17g) $(v_imbalance:%.17g) &
                $(c_virial[1]:%.17g) $(c_virial[2]:%.17g) $(c_virial[3]:%.17g) &
                $(c_virial[4]:%.17g) $(c_virial[5]:%.17g) $(c_virial[6]:%.17g)\" &
                append results.txt screen no
"
    .to_string()
}

/// A linear form `c0*x+c1*y+c2*z` without its zero terms (`0` when all are zero).
fn linear(c: [f64; 3]) -> String {
    let mut s = String::new();
    for (k, var) in ["x", "y", "z"].iter().enumerate() {
        if c[k] == 0.0 {
            continue;
        }
        if !s.is_empty() && c[k] > 0.0 {
            s.push('+');
        }
        let _ = write!(s, "{}*{var}", num(c[k]));
    }
    if s.is_empty() {
        s.push('0');
    }
    s
}

/// `case_NAME.lmp`: the affine motion of one strained run.
///
/// `overlap` is the mean delta / (r_i + r_j) of the reference contacts: LAMMPS forms the contact
/// velocity with the full radii, (r_i + r_j) omega x n, while a rigidly turning pair moves by
/// omega x d with |d| = r_i + r_j - delta, so the grains spin at the rotation rate times
/// (1 - overlap), which cancels the rotation exactly for equal overlaps and on average otherwise.
pub fn case_file(case: &Case, p: &Packing, spec: &TestSpec, overlap: f64) -> String {
    let f = case.gradient(spec.strain);
    let d = LammpsDeformation::new(p.cell.matrix(), &f);
    let duration = spec.affine_steps as f64 * spec.dt;
    let g = d.gradient / duration;
    let rate = d.spin(duration);
    let w = rate * (1.0 - overlap);
    let c = &d.cell;
    let sign = if case.sign > 0 { "+1" } else { "-1" };
    let eps = case.test.strain(spec.strain);
    let row = |k: usize| {
        format!(
            "[{}, {}, {}]",
            num(eps[(k, 0)]),
            num(eps[(k, 1)]),
            num(eps[(k, 2)])
        )
    };
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# {} with sign s = {sign}: strain s eps, compression positive, with
#   eps = [{}, {}, {}]:
# cell and grains follow F = I - s eps over {} steps of {} s,
# that is T = {} s.",
        case.test.key(),
        row(0),
        row(1),
        row(2),
        spec.affine_steps,
        num(spec.dt),
        num(duration)
    );
    if d.rotation == nalgebra::Matrix3::identity() {
        let _ = writeln!(
            s,
            "# F h is in LAMMPS' restricted triclinic form, so LAMMPS is given F itself (R = I)."
        );
    } else {
        let angle = rate.norm() * duration;
        let _ = writeln!(
            s,
            "# F h turns cell vector a off the x axis, which LAMMPS cannot hold: it is given R F,
# with R the rotation that puts a back on x ({} rad about [{}, {}, {}]).
# The grains spin with R so that it adds no tangential displacement, at R's rate times
#   1 - <delta / (r_i + r_j)> = 1 - {}
# since LAMMPS forms the contact-point velocity with the full radii.
# crossdem turns the measured stress back with R^T sigma R.",
            num(angle),
            num(rate.x / rate.norm()),
            num(rate.y / rate.norm()),
            num(rate.z / rate.norm()),
            num(overlap),
        );
    }
    let _ = writeln!(
        s,
        "# Velocities v = D x / T with D = R F - I; the cell vectors end as R F h.\n"
    );
    for (k, axis) in ["x", "y", "z"].iter().enumerate() {
        let _ = writeln!(
            s,
            "variable        v{axis} atom {}",
            linear([g[(k, 0)], g[(k, 1)], g[(k, 2)]])
        );
    }
    // The planted fault (`validate --plant lammps-remap-x`): grains at rest, positions remapped.
    let remap_x = spec.fault == Some(Fault::LammpsRemapX);
    if remap_x {
        let _ = writeln!(s, "velocity        all set 0 0 0 units box");
    } else {
        // 2D: LAMMPS takes no z velocity (v_z is zero)
        let vz = if p.dim() == 2 { "NULL" } else { "v_vz" };
        let _ = writeln!(s, "velocity        all set v_vx v_vy {vz} units box");
    }
    let _ = writeln!(
        s,
        "set             group all omega {} {} {}",
        num(w.x),
        num(w.y),
        num(w.z)
    );
    if p.dim() == 2 {
        let _ = writeln!(
            s,
            "fix             cell all deform 1 &
                x final 0 {} y final 0 {} xy final {} remap {}",
            num(c[(0, 0)]),
            num(c[(1, 1)]),
            num(c[(0, 1)]),
            if remap_x { "x" } else { "v" }
        );
        return s;
    }
    let _ = writeln!(
        s,
        "fix             cell all deform 1 &
                x final 0 {} y final 0 {} z final 0 {} &
                xy final {} xz final {} yz final {} remap {}",
        num(c[(0, 0)]),
        num(c[(1, 1)]),
        num(c[(2, 2)]),
        num(c[(0, 1)]),
        num(c[(0, 2)]),
        num(c[(1, 2)]),
        if remap_x { "x" } else { "v" }
    );
    s
}

/// FIRE's largest step as a multiple of the time step (`min_modify tmax`): twice the stable limit,
/// as crossdem's FIRE; LAMMPS' default 10 makes FIRE oscillate and reset (20x more iterations).
pub const FIRE_TMAX: u32 = 4;

/// The relaxation block of `in.moduli` (variables `tol`, `max_steps` and `check` must be set).
pub fn relax_block(p: &Packing, spec: &TestSpec) -> String {
    if frictionless(spec) {
        // One minimization stopped by fix halt: a loop of short minimizations would restart FIRE
        // (velocities zeroed, step reset) at every check and take an order of magnitude longer.
        return format!(
            "\
if              \"${{imbalance}} < ${{tol}}\" then \"jump SELF relax_done\"
min_style       fire
min_modify      tmax {FIRE_TMAX}
fix             converged all halt 10 v_imbalance < ${{tol}} error continue message no
minimize        0 0 ${{max_steps}} ${{max_steps}}
unfix           converged
label           relax_done
"
        );
    }
    format!(
        "\
variable        relax_start equal $(step)
fix             integrate all nve/sphere
fix             drag all viscous {}
label           relax_loop
if              \"${{imbalance}} < ${{tol}}\" then \"jump SELF relax_done\"
if              \"$(step-v_relax_start) >= ${{max_steps}}\" then \"jump SELF relax_done\"
run             ${{check}}
jump            SELF relax_loop
label           relax_done
unfix           drag
unfix           integrate
",
        num(drag(p, spec))
    )
}

/// The driver's comment on the relaxation (FIRE without tangential forces, damped dynamics with).
fn relax_doc(p: &Packing, spec: &TestSpec) -> String {
    if frictionless(spec) {
        format!(
            "\
# Relaxation: FIRE (min_style fire, valid here since the law has no tangential force: alpha = 0
# or friction = 0, so grains carry no torque), largest step tmax = {FIRE_TMAX} time steps (twice the
# stable limit), etol = ftol = 0: stopped by fix halt on the imbalance rule, checked every 10
# iterations, or after max_steps iterations."
        )
    } else {
        format!(
            "\
# Relaxation: damped dynamics, fix nve/sphere (translations and rotations) with fix viscous
#   gamma = {} kg/s = {} x mean grain mass / dt_crit.
# The drag acts on velocities only, so it leaves the static state unchanged; fix store/force
# records the contact forces before it is added. The stopping rule is checked every {} steps
# by the loop below (label relax_loop / jump SELF).",
            num(drag(p, spec)),
            num(DRAG_PER_DT_CRIT),
            CHECK_EVERY
        )
    }
}

/// `in.moduli`: the driver.
pub fn driver_file(p: &Packing, source: &str, spec: &TestSpec) -> String {
    let m = &spec.material;
    let names: Vec<String> = Case::all().iter().map(Case::name).collect();
    let relax_doc = relax_doc(p, spec);
    let tangential_doc = tangential_doc(spec);
    format!(
        "\
# crossdem moduli protocol (Makse, Gland, Johnson & Schwartz, PRL 83, 5070 (1999)) for LAMMPS
# pair_style granular. Packing {source}: {n} grains in packing.data. Run with
#   lmp -in in.moduli        or        mpirun -np N lmp -in in.moduli
# (`-in` is needed: the loops below use jump SELF). SI units, compression positive.
#
# Grains: G = {g} Pa, nu = {nu}, density {rho} kg/m^3.
{normal_doc}
{tangential_doc}
# Time step {dt} s: half the stable limit dt_crit = {dtc} s of the
#   stiffest contact (translational and rolling modes, {stiffest}). Neighbour skin {skin} m.
#
# Protocol. The reference state is the packing as given, at rest, tangential springs at zero
# force. For each test and sign: restart from the data file; move every grain with the affine
# velocity field of the strain for {na} steps (fix nve/noforce: forces are not integrated; the
# cell follows with fix deform ... remap v), so that the tangential springs load from v_t dt as
# in any run; zero the velocities and evaluate the forces once without advancing the history
# (run 0): the affine state. Then relax at fixed cell until the force-imbalance ratio is below
# {tol} or {max} steps have passed: the relaxed state.
# Each state's contacts go to contacts_RUN_STAGE.txt and its step, volume, imbalance and virial
# to results.txt; crossdem forms the symmetric Love-Weber stress from the contacts.
{relax_doc}

variable        tol          equal {tol}
variable        max_steps    equal {max}
{check}variable        affine_steps equal {na}

print           \"# run stage step volume imbalance pxx pyy pzz pxy pxz pyz\" &
                file results.txt screen no

# The reference state.
variable        run string reference
print           \"crossdem run reference\"
include         setup.lmp
variable        stage string state
include         measure.lmp

# The six strained runs.
variable        case index &
                {names}
label           next_case
clear
variable        run string ${{case}}
print           \"crossdem run ${{run}}\"
include         setup.lmp
include         case_${{run}}.lmp
fix             affine all nve/noforce
run             ${{affine_steps}}
unfix           affine
unfix           cell
variable        stage string affine
include         measure.lmp

{relax}
variable        stage string relaxed
include         measure.lmp
next            case
jump            SELF next_case
",
        n = p.len(),
        g = num(m.shear_modulus),
        nu = num(m.poisson),
        rho = num(m.density),
        normal_doc = normal_doc(spec),
        stiffest = stiffest_doc(spec),
        dt = num(spec.dt),
        dtc = num(spec.dt_crit),
        skin = num(spec.skin),
        na = spec.affine_steps,
        tol = num(spec.tol),
        max = spec.max_steps,
        check = if frictionless(spec) {
            String::new()
        } else {
            format!("variable        check        equal {CHECK_EVERY}\n")
        },
        names = names.join(" "),
        relax = relax_block(p, spec),
    )
}

/// `README.md` of the run directory.
pub fn readme(source: &str, spec: &TestSpec) -> String {
    let method = if frictionless(spec) {
        "FIRE"
    } else {
        "damped dynamics (fix nve/sphere + fix viscous)"
    };
    format!(
        "\
# LAMMPS run directory: moduli of packing {source}

Written by `crossdem emit --code lammps`. It runs the crossdem moduli protocol with LAMMPS
`pair_style granular`: the reference state, then uniaxial, pure-shear and biaxial strain of
amplitude {e} with both signs, each with an affine step and a relaxation by
{method}.

Run it by hand (the GRANULAR package is needed; `-in` is needed for the loops):

    lmp -in in.moduli
    mpirun --allow-run-as-root -np 2 lmp -in in.moduli

Files:

- `in.moduli`: the driver; its header maps every parameter to the paper's.
- `setup.lmp`: units, packing, contact law, time step and measurements (read for each run).
- `case_*.lmp`: the affine motion of each strained run (velocities, spins, cell deformation).
- `measure.lmp`: records one state.
- `packing.data`: the packing (atom_style sphere, triclinic cell).

Outputs: `results.txt` (one line per state: step, volume, imbalance, virial stress),
`contacts_RUN_STAGE.txt` (every contact: ids, normal force, tangential force, branch vector)
and `log.lammps`. `crossdem run --code lammps` reads them into a crossdem.moduli.v1 result.
",
        e = num(spec.strain)
    )
}
