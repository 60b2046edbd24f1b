//! Velocity Verlet with the paper's global viscous damping, Cundall's local damping (YADE's
//! `NewtonIntegrator(damping=...)`) or none.

use crate::physics::ContactLaw;
use crate::system::{Contacts, System};
use nalgebra::Vector3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// How motion is damped.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum Damping {
    /// No damping (energy-conserving).
    None,
    /// Global viscous damping F -= gamma m v, T -= gamma I w (gamma in 1/s), as in the paper.
    Viscous {
        /// Rate gamma, 1/s.
        gamma: f64,
    },
    /// Cundall local damping: each force component is reduced by c |F| against the velocity.
    Local {
        /// Coefficient c in [0, 1).
        coefficient: f64,
    },
}

/// The damped force on one degree of freedom set (force or torque, with mass or inertia).
#[inline(always)]
fn damped(f: &Vector3<f64>, v: &Vector3<f64>, m: f64, d: Damping) -> Vector3<f64> {
    match d {
        Damping::None => *f,
        Damping::Viscous { gamma } => f - v * (gamma * m),
        Damping::Local { coefficient } => Vector3::from_fn(|k, _| {
            let s = if v[k] > 0.0 {
                1.0
            } else if v[k] < 0.0 {
                -1.0
            } else {
                0.0
            };
            f[k] - coefficient * f[k].abs() * s
        }),
    }
}

/// Half a kick: v += dt/2 F_damped / m (and the same for spins with a frictional law).
pub fn half_kick<L: ContactLaw>(sys: &mut System, dt: f64, damping: Damping) {
    kick::<L, false>(sys, dt, damping);
}

/// Half a kick then a drift, in one pass over the grains: v += dt/2 F_damped / m, x += dt v
/// (and the half kick of the spins with a frictional law).
pub fn kick_drift<L: ContactLaw>(sys: &mut System, dt: f64, damping: Damping) {
    kick::<L, true>(sys, dt, damping);
}

/// The one pass of [`half_kick`] and [`kick_drift`]: spins only with a frictional law, the drift
/// only with `DRIFT`.
fn kick<L: ContactLaw, const DRIFT: bool>(sys: &mut System, dt: f64, damping: Damping) {
    let (force, mass) = (&sys.force, &sys.mass);
    let (torque, inertia) = (&sys.torque, &sys.inertia);
    sys.vel
        .par_iter_mut()
        .zip(sys.pos.par_iter_mut())
        .zip(sys.omega.par_iter_mut())
        .enumerate()
        .for_each(|(i, ((v, x), w))| {
            *v += damped(&force[i], v, mass[i], damping) * (0.5 * dt / mass[i]);
            if DRIFT {
                *x += *v * dt;
            }
            if L::FRICTIONAL {
                *w += damped(&torque[i], w, inertia[i], damping) * (0.5 * dt / inertia[i]);
            }
        });
}

/// One velocity-Verlet step at fixed cell; forces must be current on entry and are on exit.
pub fn verlet_step<L: ContactLaw>(
    sys: &mut System,
    c: &mut Contacts<L>,
    dt: f64,
    damping: Damping,
) {
    kick_drift::<L>(sys, dt, damping);
    sys.compute_forces(c, dt, true);
    super::plane::freeze(sys);
    half_kick::<L>(sys, dt, damping);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::Material;
    use crate::packing::Packing;
    use crate::physics::Hertz;
    use crate::space::Cell;

    /// An undamped head-on Hertz collision of two grains (grain 2 comes in at 0.1 m/s) with the
    /// step `dt_fraction` of the contact time; returns the largest relative error of the total
    /// energy (kinetic plus 8/15 E* sqrt(R*) delta^(5/2)) over the run and the rebound speed over
    /// the approach speed.
    fn collision(dt_fraction: f64) -> (f64, f64) {
        let m = Material::default();
        let (r1, r2, v) = (1.05e-4, 0.95e-4, 0.1);
        let a = Vector3::new(4e-4, 5e-4, 5e-4);
        let b = a + Vector3::new(r1 + r2 + 1e-6, 0.0, 0.0);
        let p = Packing {
            ids: vec![1, 2],
            pos: vec![a, b],
            radius: vec![r1, r2],
            cell: Cell::orthorhombic([1.5e-3; 3]).unwrap(),
            meta: Default::default(),
        };
        let mut sys = System::from_packing(&p, &m, 2e-5);
        sys.vel[1] = Vector3::new(-v, 0.0, 0.0);
        let e_star = m.e_star();
        let mut c = Contacts::new(Hertz { e_star });
        sys.compute_forces(&mut c, 0.0, false);
        let r_star = r1 * r2 / (r1 + r2);
        let m_star = sys.mass[0] * sys.mass[1] / (sys.mass[0] + sys.mass[1]);
        // Hertz contact time 2.87 (m*^2 / (R* E*^2 v))^(1/5)
        let t_c = 2.87 * (m_star * m_star / (r_star * e_star * e_star * v)).powf(0.2);
        let dt = dt_fraction * t_c;
        let energy = |sys: &System| {
            let ke: f64 = (0..2)
                .map(|i| 0.5 * sys.mass[i] * sys.vel[i].norm_squared())
                .sum();
            let delta = (r1 + r2 - (sys.pos[1] - sys.pos[0]).norm()).max(0.0);
            ke + 8.0 / 15.0 * e_star * r_star.sqrt() * delta.powf(2.5)
        };
        let e0 = energy(&sys);
        let mut worst: f64 = 0.0;
        // the grains meet after 1e-6 / v = 1e-5 s and part one contact time later
        let steps = ((2e-5 + 2.0 * t_c) / dt) as usize;
        for _ in 0..steps {
            verlet_step(&mut sys, &mut c, dt, Damping::None);
            worst = worst.max((energy(&sys) / e0 - 1.0).abs());
        }
        assert!(
            c.pair_forces().all(|f| f == Vector3::zeros()),
            "still touching"
        );
        let rebound = (sys.vel[1] - sys.vel[0]).x / v;
        (worst, rebound)
    }

    #[test]
    fn an_undamped_hertz_collision_keeps_its_energy_to_second_order_in_the_step() {
        let (fine, rebound) = collision(1e-3);
        let (coarse, _) = collision(2e-3);
        assert!(fine < 1e-5, "energy error {fine:e} at t_c/1000");
        assert!((rebound - 1.0).abs() < 1e-5, "rebound {rebound}");
        // velocity Verlet: twice the step, four times the error
        let order = (coarse / fine).log2();
        assert!(
            (order - 2.0).abs() < 0.3,
            "order {order}: energy error {fine:e} at t_c/1000, {coarse:e} at t_c/500"
        );
    }
}
