//! The frozen degrees of freedom of a 2D system (`crate::plane`): the integrators project the
//! force, torque, velocity and spin of every grain onto the plane's motions (x, y and the spin
//! about z) after each force evaluation, as LAMMPS's `fix enforce2d` does. A 3D system is left as
//! it is.

use crate::system::System;
use rayon::prelude::*;

/// Zero f_z, v_z, the torque and spin about x and y of every grain of a 2D system; nothing in 3D.
pub fn freeze(sys: &mut System) {
    if sys.dim != 2 {
        return;
    }
    let System {
        force,
        vel,
        torque,
        omega,
        ..
    } = sys;
    force
        .par_iter_mut()
        .zip(vel.par_iter_mut())
        .for_each(|(f, v)| {
            f.z = 0.0;
            v.z = 0.0;
        });
    torque
        .par_iter_mut()
        .zip(omega.par_iter_mut())
        .for_each(|(t, w)| {
            t.x = 0.0;
            t.y = 0.0;
            w.x = 0.0;
            w.y = 0.0;
        });
}
