//! The bench's `prepare` stage for LAMMPS: a static frictionless packing at the target pressure
//! made from the scene's gas by damped dynamics, as a LAMMPS user would make it. LAMMPS 29 Sep
//! 2021 refuses `fix box/relax` with `min_style fire` (a damped-dynamics minimizer), and
//! `min_style cg` stops at once with `pair_style granular` (no energy), so the deck compresses
//! with `fix deform` and then servos the pressure with `fix press/berendsen`, under `fix viscous`
//! throughout, and stops by `fix halt` on crossdem's own stopping rule (imbalance and pressure).

use super::input::{data_file, num, pair_lines};
use crate::codes::bench::{PrepareScene, BENCH_RESULT};
use crate::codes::TestSpec;
use crate::material::Material;
use std::f64::consts::PI;

/// Steps between two evaluations of a `fix halt` rule (crossdem's preparation checks as often).
const HALT_EVERY: u64 = 10;

/// `gas.data`: the gas in an orthogonal box (`fix press/berendsen` refuses a triclinic one).
pub fn gas_data(ps: &PrepareScene, density: f64) -> String {
    data_file(&ps.gas, "bench gas", density)
        .lines()
        .filter(|l| !l.ends_with(" xy xz yz"))
        .map(|l| format!("{l}\n"))
        .collect()
}

/// The servo's bulk modulus (`fix press/berendsen modulus`), Pa: the affine modulus of Hertz
/// contacts at the target, K = p d / (2 delta), with delta the overlap of a mean contact force
/// (4/3) pi r^2 p / (6 x 0.64) between grains of the mean radius r (d = 2r). LAMMPS needs the
/// modulus to turn a pressure error into a strain; with it set so, `Pdamp` is the time over which
/// the error closes.
pub fn servo_modulus(ps: &PrepareScene, material: &Material) -> f64 {
    let g = &ps.gas;
    let r = g.radius.iter().sum::<f64>() / g.len() as f64;
    let f = 4.0 / 3.0 * PI * r * r * ps.pressure / (6.0 * 0.64);
    let e_star = material.e_star();
    let delta = (f / (4.0 / 3.0 * e_star * (0.5 * r).sqrt())).powf(2.0 / 3.0);
    ps.pressure * r / delta
}

/// `fix viscous` gamma, kg/s: crossdem's rate gamma times the mean grain mass (LAMMPS' drag is
/// the same for every grain of a type; the gas has one type).
fn drag(ps: &PrepareScene, density: f64) -> f64 {
    let g = &ps.gas;
    let v: f64 = g.radius.iter().map(|r| 4.0 / 3.0 * PI * r.powi(3)).sum();
    ps.gamma * density * v / g.len() as f64
}

/// `in.bench` of the `prepare` stage (reads `gas.data`), with the frictionless law of `spec`.
pub fn prepare_input(ps: &PrepareScene, spec: &TestSpec) -> String {
    let m = &spec.material;
    let g = &ps.gas;
    let grains: f64 = g.radius.iter().map(|r| 4.0 / 3.0 * PI * r.powi(3)).sum();
    let rmax = g.max_radius();
    format!(
        "\
# crossdem bench, stage prepare: {n} grains from the gas of gas.data (phi {phi0:.4}) to a static
# frictionless packing at p = {p} Pa, done when |p - P| / P < {tolp} and the force-imbalance
# ratio < {tol} (crossdem's rule: mean |net contact force| / mean contact force), both
# checked every {every} steps by fix halt. Damped dynamics (fix nve/sphere, fix viscous gamma =
# {gamma_rate} 1/s x mean grain mass) throughout, time step {dt} s:
# 1. fix deform: isotropic compression at the true strain rate {rate} 1/s to phi {phi_stop}
#    (below random close packing), the rate and stop of crossdem's preparation;
# 2. fix press/berendsen iso at P on the virial pressure (compute pressure NULL virial: the
#    Love-Weber pressure of crossdem, the kinetic part left out), Pdamp = {servo} steps, modulus
#    {modulus} Pa (the affine Hertz modulus at P), until the rule holds.
# The `crossdem run prepare` loop times are the time to solution.
units           si
atom_style      sphere
boundary        p p p
newton          off
comm_modify     vel yes
read_data       gas.data
{pair}
neighbor        {skin} bin
neigh_modify    delay 0 every 1 check yes
timestep        {dt}

fix             contact all store/force
compute         virial all pressure NULL virial
compute         pair all pair/local force cutoff radius
variable        fnet atom sqrt(f_contact[1]^2+f_contact[2]^2+f_contact[3]^2)
compute         grain all reduce ave v_fnet
compute         fcontact all reduce ave c_pair
# (no contact: imbalance 1)
variable        imbalance equal c_grain/(c_fcontact+(c_fcontact==0))+(c_fcontact==0)
variable        pv equal c_virial
variable        phi equal {grains}/vol
variable        done equal (v_imbalance<{tol})*(abs(v_pv/{p}-1)<{tolp})
thermo_style    custom step v_phi c_virial v_imbalance
thermo_modify   format float %.10g
thermo          10000

fix             integrate all nve/sphere
fix             drag all viscous {gamma}
print           \"crossdem run prepare\"
fix             squeeze all deform 1 x trate {neg_rate} y trate {neg_rate} z trate {neg_rate} remap x
fix             stop all halt {every} v_phi >= {phi_stop} error continue message no
run             {max}
unfix           stop
unfix           squeeze
fix             servo all press/berendsen iso {p} {p} {pdamp} modulus {modulus}
fix_modify      servo press virial
fix             stop all halt {every} v_done > 0.5 error continue message no
run             {max}
print           \"pressure $(c_virial:%.17g)\" file {BENCH_RESULT} screen no
print           \"imbalance $(v_imbalance:%.17g)\" append {BENCH_RESULT} screen no
print           \"steps $(step)\" append {BENCH_RESULT} screen no
",
        n = g.len(),
        phi0 = grains / g.cell.volume(),
        p = num(ps.pressure),
        tolp = num(ps.tol_pressure),
        tol = num(ps.tol_imbalance),
        every = HALT_EVERY,
        gamma_rate = num(ps.gamma),
        gamma = num(drag(ps, m.density)),
        dt = num(ps.dt),
        rate = num(ps.gas_rate),
        neg_rate = num(-ps.gas_rate),
        phi_stop = num(ps.phi_stop),
        servo = ps.servo_steps,
        pdamp = num(ps.servo_steps * ps.dt),
        modulus = num(servo_modulus(ps, m)),
        pair = pair_lines(spec),
        skin = num(0.1 * rmax),
        grains = num(grains),
        max = ps.max_steps,
    )
}
