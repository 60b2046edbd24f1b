//! FIRE (Bitzek, Koskinen, Gähler, Moseler, Gumbsch, PRL 97, 170201, 2006): damped dynamics that
//! steers the velocity along the force while the power F.v (plus T.w) is positive, grows the step
//! and stops dead when it turns negative. Velocity Verlet underneath.

use super::verlet::{half_kick, kick_drift, Damping};
use crate::physics::ContactLaw;
use crate::system::{Contacts, System};
use rayon::prelude::*;

/// FIRE's largest step as a multiple of the base step (half the stable limit): twice the stable
/// limit of the stiffest contact, which that limit's margin (it assumes 12 such contacts on a
/// grain) still integrates stably; 10x, the textbook value, blows up a frictionless packing.
pub const FIRE_DT_MAX: f64 = 4.0;

/// FIRE's largest step with friction, as a multiple of the stable limit `dt_crit` (not of the base
/// step). The tangential springs acting on the spins (I = 2/5 m r^2) make the fastest mode of a
/// frictional packing faster than the frictionless one: the true limit of velocity Verlet,
/// 2 / omega_max of the assembled stiffness, measured 1.61-1.69 dt_crit at alpha = 1 on packings
/// prepared at 0.1, 1 and 10 MPa (3.0-3.1 dt_crit frictionless). At FIRE_DT_MAX (2 dt_crit) a spin
/// mode grows until FIRE's power test catches it, by when contacts have slid and opened, and
/// friction keeps that: the relaxation ends in another state (`docs/fire_friction.md`).
pub const FIRE_DT_MAX_FRICTIONAL: f64 = 1.0;

/// FIRE state and parameters (the paper's defaults); serialisable so a checkpoint can hold it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Fire {
    /// Current step, s.
    pub dt: f64,
    /// Largest step, s.
    pub dt_max: f64,
    /// Current mixing parameter.
    pub alpha: f64,
    /// Mixing parameter at a restart.
    pub alpha_start: f64,
    /// Steps with positive power before the step may grow.
    pub n_min: u32,
    /// Step growth factor.
    pub f_inc: f64,
    /// Step shrink factor at a restart.
    pub f_dec: f64,
    /// Mixing decay factor.
    pub f_alpha: f64,
    n_positive: u32,
    /// Restarts so far (power turned negative).
    pub restarts: u64,
}

impl Fire {
    /// FIRE starting at `dt`, growing up to `dt_max`.
    pub fn new(dt: f64, dt_max: f64) -> Self {
        Fire {
            dt,
            dt_max,
            alpha: 0.1,
            alpha_start: 0.1,
            n_min: 5,
            f_inc: 1.1,
            f_dec: 0.5,
            f_alpha: 0.99,
            n_positive: 0,
            restarts: 0,
        }
    }

    /// One FIRE step; forces must be current on entry and are on exit.
    pub fn step<L: ContactLaw>(&mut self, sys: &mut System, c: &mut Contacts<L>) {
        let mut power: f64 = sys.force.iter().zip(&sys.vel).map(|(f, v)| f.dot(v)).sum();
        if L::FRICTIONAL {
            power += sys
                .torque
                .iter()
                .zip(&sys.omega)
                .map(|(t, w)| t.dot(w))
                .sum::<f64>();
        }
        if power > 0.0 {
            let a = self.alpha;
            mix(&mut sys.vel, &sys.force, a);
            if L::FRICTIONAL {
                mix(&mut sys.omega, &sys.torque, a);
            }
            self.n_positive += 1;
            if self.n_positive > self.n_min {
                self.dt = (self.dt * self.f_inc).min(self.dt_max);
                self.alpha *= self.f_alpha;
            }
        } else {
            sys.vel.par_iter_mut().for_each(|v| v.fill(0.0));
            if L::FRICTIONAL {
                sys.omega.par_iter_mut().for_each(|w| w.fill(0.0));
            }
            self.dt *= self.f_dec;
            self.alpha = self.alpha_start;
            self.n_positive = 0;
            self.restarts += 1;
        }
        let dt = self.dt;
        kick_drift::<L>(sys, dt, Damping::None);
        sys.compute_forces(c, dt, true);
        super::plane::freeze(sys);
        half_kick::<L>(sys, dt, Damping::None);
    }
}

/// v <- (1 - a) v + a |v| F/|F|, with the norms over the whole system.
fn mix(v: &mut [nalgebra::Vector3<f64>], f: &[nalgebra::Vector3<f64>], a: f64) {
    let vn: f64 = v.iter().map(|x| x.norm_squared()).sum::<f64>().sqrt();
    let fn_: f64 = f.iter().map(|x| x.norm_squared()).sum::<f64>().sqrt();
    if fn_ == 0.0 {
        return;
    }
    let scale = a * vn / fn_;
    v.par_iter_mut()
        .zip(f.par_iter())
        .for_each(|(x, g)| *x = *x * (1.0 - a) + g * scale);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::Material;
    use crate::packing::Packing;
    use crate::physics::Hertz;
    use crate::space::Cell;
    use nalgebra::Vector3;

    #[test]
    fn fire_reaches_the_known_minimum_of_a_ring_of_hertz_contacts() {
        // n grains on a periodic line of length n (2r - delta0): the Hertz energy, a convex sum
        // of delta_i^(5/2) with sum delta_i fixed, is least at equal spacing, every overlap
        // delta0; the forces sum to zero, so the centre of mass stays where it started
        let (n, r) = (6, 1e-4);
        let delta0 = 1e-3 * r;
        let l = n as f64 * (2.0 * r - delta0);
        let start: Vec<Vector3<f64>> = (0..n)
            .map(|i| {
                let x = (i as f64 + 0.5) * l / n as f64 + 0.2 * delta0 * (1.7 * i as f64).sin();
                Vector3::new(x, 5e-4, 5e-4)
            })
            .collect();
        let mean = start.iter().map(|x| x.x).sum::<f64>() / n as f64;
        let p = Packing {
            ids: (1..=n as u64).collect(),
            pos: start,
            radius: vec![r; n],
            cell: Cell::orthorhombic([l, 1e-3, 1e-3]).unwrap(),
            meta: Default::default(),
        };
        let mut sys = System::from_packing(&p, &Material::default(), 0.1 * r);
        let e_star = Material::default().e_star();
        let mut c = Contacts::new(Hertz { e_star });
        sys.compute_forces(&mut c, 0.0, false);
        // the stiffness at the minimum, 2 E* sqrt(R* delta0), sets the step
        let k = 2.0 * e_star * (0.5 * r * delta0).sqrt();
        let dt = 0.1 * (sys.mass[0] / k).sqrt();
        let mut fire = Fire::new(dt, 10.0 * dt);
        let f_scale = k * delta0;
        let mut steps = 0;
        while sys.force.iter().map(|f| f.norm()).fold(0.0, f64::max) > 1e-9 * f_scale {
            fire.step(&mut sys, &mut c);
            steps += 1;
            assert!(steps < 20_000, "FIRE did not converge");
        }
        for i in 0..n {
            let want = Vector3::new(
                mean + (i as f64 - 0.5 * (n as f64 - 1.0)) * l / n as f64,
                5e-4,
                5e-4,
            );
            let off = sys.cell.min_image(&(sys.pos[i] - want));
            assert!(off.norm() < 1e-6 * delta0, "grain {i} off by {off}");
        }
    }
}
