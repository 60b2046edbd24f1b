//! FIRE (Bitzek et al. 2006, as the engine's [`super::fire`]: velocity Verlet, its parameters)
//! on the grains' positions and one more degree of freedom, the isotropic cell strain, under a
//! target pressure, with FIRE 2.0's floor on the step (Guénolé et al., Comput. Mater. Sci. 175,
//! 109584, 2020): it minimises the enthalpy E + P V of a frictionless packing, as LAMMPS
//! `fix box/relax iso` with `min_style fire` does. (FIRE 2.0's semi-implicit Euler with its
//! half-step back at a restart, alpha 0.25 and 20 steps' delay, stalled at imbalance 2e-2 on a
//! 1000-grain packing at 0.1 MPa, restarting every 20 steps; this form converges there.)
//!
//! The cell coordinate is `ell ln(L / L0)` (expansion positive), with `ell` = mean diameter x
//! sqrt(N / 2) so that the cell mode, given the mean grain mass, oscillates at about the frequency
//! of a grain on Z = 6 contacts whatever the pressure (the affine bulk stiffness 9 V K ~ 3 N k d^2
//! over `ell`^2 is 6 k). Its generalized force is -d(E + P V)/d(coordinate) = 3 V (p - P) / ell,
//! with p the contacts' pressure (compression positive).
//!
//! As jax-md's minimisers, this module gives the state ([`BoxFire::new`]) and the step
//! ([`BoxFire::step`]) and leaves the loop and the stopping rule to the caller, which may change
//! `dt` and `dt_max` between steps. Sums run in fixed chunks, so the bits do not depend on the
//! thread count.

use super::verlet::{half_kick, Damping};
use crate::physics::ContactLaw;
use crate::system::{Contacts, PairGeometry, System};
use crate::EngineError;
use nalgebra::Matrix3;
use rayon::prelude::*;

/// Elements per chunk of the deterministic parallel sums.
const CHUNK: usize = 4096;

/// K sums over `0..n` of `f` in one pass, each in fixed chunks summed in order (the same bits on
/// any thread count, and each the bits of `Iterator::sum` over a chunk, then over the chunks).
fn sums<const K: usize>(n: usize, f: impl Fn(usize) -> [f64; K] + Sync) -> [f64; K] {
    // -0.0: where `Iterator::sum` of f64 starts
    let add = |mut s: [f64; K], v: [f64; K]| {
        for (s, v) in s.iter_mut().zip(v) {
            *s += v;
        }
        s
    };
    let parts: Vec<[f64; K]> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            (c * CHUNK..((c + 1) * CHUNK).min(n))
                .map(&f)
                .fold([-0.0; K], add)
        })
        .collect();
    parts.into_iter().fold([-0.0; K], add)
}

/// The contacts' pressure (one third of the trace of the Love-Weber stress), Pa, compression
/// positive; forces must be current. The pair loop's virial where it summed one
/// ([`Contacts::virial`]: a frictionless law with `sum_virial`), otherwise a sum over the pairs.
pub fn pressure<L: ContactLaw>(sys: &System, c: &Contacts<L>) -> f64 {
    let virial = c.virial.unwrap_or_else(|| {
        let at = PairGeometry::new(sys);
        let [w] = sums(c.pair_count(), |k| {
            let f = c.pair_force(k);
            if f.norm_squared() > 0.0 {
                [-f.dot(&at.separation_of(k))]
            } else {
                [0.0]
            }
        });
        w
    });
    virial / (3.0 * sys.cell.volume())
}

/// FIRE 2.0 state with the cell coordinate; serialisable so a checkpoint can hold it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BoxFire {
    /// Target pressure, Pa (compression positive).
    pub target: f64,
    /// Current step, s.
    pub dt: f64,
    /// Largest step, s.
    pub dt_max: f64,
    /// Smallest step, s.
    pub dt_min: f64,
    /// Current mixing parameter.
    pub alpha: f64,
    /// Mixing parameter at a restart.
    pub alpha_start: f64,
    /// Steps with positive power before the step may grow.
    pub n_delay: u32,
    /// Step growth factor.
    pub f_inc: f64,
    /// Step shrink factor at a restart.
    pub f_dec: f64,
    /// Mixing decay factor.
    pub f_alpha: f64,
    /// Length scale of the cell coordinate, m.
    pub cell_length: f64,
    /// Mass of the cell coordinate, kg.
    pub cell_mass: f64,
    /// Velocity of the cell coordinate, m/s.
    pub cell_vel: f64,
    /// The contacts' pressure at the last force evaluation, Pa.
    pub pressure: f64,
    /// Steps taken.
    pub steps: u64,
    /// Restarts so far (power turned negative).
    pub restarts: u64,
    n_positive: u32,
}

impl BoxFire {
    /// The state at rest for target pressure `target` (Pa), starting at step `dt` and growing up
    /// to `dt_max`; turns on the pair loop's virial (`c.sum_virial`: each step needs the
    /// pressure) and evaluates the forces (they are current on return).
    pub fn new<L: ContactLaw>(
        sys: &mut System,
        c: &mut Contacts<L>,
        target: f64,
        dt: f64,
        dt_max: f64,
    ) -> Self {
        let n = sys.len().max(1) as f64;
        let diameter = 2.0 * sys.radius.iter().sum::<f64>() / n;
        sys.vel.par_iter_mut().for_each(|v| v.fill(0.0));
        c.sum_virial = true;
        sys.compute_forces(c, 0.0, false);
        BoxFire {
            target,
            dt,
            dt_max,
            dt_min: 0.02 * dt,
            alpha: 0.1,
            alpha_start: 0.1,
            n_delay: 5,
            f_inc: 1.1,
            f_dec: 0.5,
            f_alpha: 0.99,
            cell_length: diameter * (0.5 * n).sqrt(),
            cell_mass: sys.mass.iter().sum::<f64>() / n,
            cell_vel: 0.0,
            pressure: pressure(sys, c),
            steps: 0,
            restarts: 0,
            n_positive: 0,
        }
    }

    /// The generalized force on the cell coordinate, N.
    pub fn cell_force(&self, sys: &System) -> f64 {
        3.0 * sys.cell.volume() * (self.pressure - self.target) / self.cell_length
    }

    /// One step; forces must be current on entry and are on exit. An error when the cell
    /// degenerates.
    pub fn step<L: ContactLaw>(
        &mut self,
        sys: &mut System,
        c: &mut Contacts<L>,
    ) -> Result<(), EngineError> {
        let fc = self.cell_force(sys);
        let (force, vel) = (&sys.force, &sys.vel);
        let [power, v2, f2] = sums(sys.len(), |i| {
            let (f, v) = (&force[i], &vel[i]);
            [f.dot(v), v.norm_squared(), f.norm_squared()]
        });
        let power = power + fc * self.cell_vel;
        if power > 0.0 {
            self.mix(sys, fc, (v2, f2));
            self.n_positive += 1;
            if self.n_positive > self.n_delay {
                self.dt = (self.dt * self.f_inc).min(self.dt_max);
                self.alpha *= self.f_alpha;
            }
        } else {
            sys.vel.par_iter_mut().for_each(|v| v.fill(0.0));
            self.cell_vel = 0.0;
            self.dt = (self.dt * self.f_dec).max(self.dt_min);
            self.alpha = self.alpha_start;
            self.n_positive = 0;
            self.restarts += 1;
        }
        let dt = self.dt;
        half_kick::<L>(sys, dt, Damping::None);
        self.cell_vel += 0.5 * dt * fc / self.cell_mass;
        self.drift(sys, dt)?;
        sys.compute_forces(c, dt, true);
        self.pressure = pressure(sys, c);
        half_kick::<L>(sys, dt, Damping::None);
        self.cell_vel += 0.5 * dt * self.cell_force(sys) / self.cell_mass;
        self.steps += 1;
        Ok(())
    }

    /// v <- (1 - alpha) v + alpha |v| F / |F|, the norms over grains and cell together (`v2`,
    /// `f2`: the grains' sums of |v|^2 and |F|^2).
    fn mix(&mut self, sys: &mut System, fc: f64, (v2, f2): (f64, f64)) {
        let v2 = v2 + self.cell_vel * self.cell_vel;
        let f2 = f2 + fc * fc;
        if f2 == 0.0 {
            return;
        }
        let a = self.alpha;
        let scale = a * (v2 / f2).sqrt();
        let force = &sys.force;
        sys.vel
            .par_iter_mut()
            .enumerate()
            .for_each(|(i, v)| *v = *v * (1.0 - a) + force[i] * scale);
        self.cell_vel = self.cell_vel * (1.0 - a) + fc * scale;
    }

    /// Move grains by `dt` times their velocity and the cell (with the grains affinely) by `dt`
    /// times its velocity.
    fn drift(&mut self, sys: &mut System, dt: f64) -> Result<(), EngineError> {
        let s = (dt * self.cell_vel / self.cell_length).exp();
        let vel = &sys.vel;
        sys.pos
            .par_iter_mut()
            .enumerate()
            .for_each(|(i, x)| *x = (*x + vel[i] * dt) * s);
        if s != 1.0 {
            sys.cell.deform(&(Matrix3::identity() * s))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lattice::fcc;
    use crate::material::Material;
    use crate::measure::{frictionless_dt_crit, stress_tensor};
    use crate::physics::Hertz;

    #[test]
    fn the_pair_loops_virial_is_the_love_weber_pressure() {
        // a shaken crystal (forces of many sizes and directions): the pressure from the pair
        // loop's virial, asked for by box FIRE, against the trace of the stress tensor summed
        // over the pairs; without the request the loop sums none
        let mut p = fcc(3, 1e-4, 2e-3);
        for (i, x) in p.pos.iter_mut().enumerate() {
            x.x += 3e-7 * (1.7 * i as f64).sin();
            x.z += 2e-7 * (0.9 * i as f64).cos();
        }
        let m = Material::default();
        let mut sys = System::from_packing(&p, &m, 1e-5);
        let mut c = Contacts::new(Hertz::from_material(&m));
        sys.compute_forces(&mut c, 0.0, false);
        assert_eq!(c.virial, None);
        let love_weber = stress_tensor(&sys, &c).trace() / 3.0;
        assert_eq!(pressure(&sys, &c), {
            let at = PairGeometry::new(&sys);
            let w: f64 = (0..c.pair_count())
                .map(|k| -c.pair_force(k).dot(&at.separation_of(k)))
                .sum();
            w / (3.0 * sys.cell.volume())
        });
        let dt = frictionless_dt_crit(&sys, &c);
        let fire = BoxFire::new(&mut sys, &mut c, 2.0 * love_weber, dt, dt);
        assert!(c.sum_virial && c.virial.is_some());
        assert!(
            (fire.pressure / love_weber - 1.0).abs() < 1e-13,
            "{} against {love_weber}",
            fire.pressure
        );
    }

    #[test]
    fn the_cell_follows_the_target_pressure_of_a_crystal() {
        // an FCC crystal stays balanced by symmetry, so only the cell moves: it must compress
        // until the contacts' pressure is the target, twice the starting one
        let p0 = fcc(2, 1e-4, 1e-4);
        let m = Material::default();
        let mut sys = System::from_packing(&p0, &m, 1e-5);
        let mut c = Contacts::new(Hertz::from_material(&m));
        sys.compute_forces(&mut c, 0.0, false);
        let start = stress_tensor(&sys, &c).trace() / 3.0;
        let volume0 = sys.cell.volume();
        let dt = 0.5 * frictionless_dt_crit(&sys, &c);
        let mut fire = BoxFire::new(&mut sys, &mut c, 2.0 * start, dt, 4.0 * dt);
        let mut steps = 0;
        while (fire.pressure / fire.target - 1.0).abs() > 1e-9 {
            fire.step(&mut sys, &mut c).unwrap();
            steps += 1;
            assert!(steps < 5000, "p {} after {steps} steps", fire.pressure);
        }
        assert!(sys.cell.volume() < volume0);
        assert_eq!(fire.pressure, pressure(&sys, &c));
        // Hertz: p ~ delta^(3/2), so the overlap grew by 2^(2/3) (to first order in it)
        let got = crate::measure::mean_overlap_ratio(&sys, &c) / 1e-4;
        assert!((got - 2f64.powf(2.0 / 3.0)).abs() < 1e-3, "overlap x {got}");
    }
}
