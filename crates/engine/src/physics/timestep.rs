//! Time-step scale from the stiffest contact.
//!
//! For a contact of stiffness k between grains of masses m_i, m_j the translational mode has
//! omega^2 = k / m*, m* = m_i m_j / (m_i + m_j); the rolling mode of a sphere (I = 2/5 m r^2) adds
//! k_t r^2 / I = 2.5 k_t / m. The critical step of velocity Verlet for a single oscillator is
//! 2 / omega; in a packing a grain feels several contacts at once, so the stable limit used here
//! is `t_crit = 2 / omega_max / sqrt(Z_max)` with Z_max = 12 neighbours, i.e. the step above which
//! the stiffest local cluster is no longer integrated stably.

use crate::EngineError;

/// Largest oscillator frequency of one contact, rad/s.
pub fn contact_omega(k_n: f64, k_t: f64, m_i: f64, m_j: f64) -> f64 {
    let m_star = m_i * m_j / (m_i + m_j);
    let m_min = m_i.min(m_j);
    let trans = k_n.max(k_t) / m_star;
    let rot = k_t * (2.5 + 1.0) / m_min;
    trans.max(rot).sqrt()
}

/// The stable step limit for a largest contact frequency `omega_max`.
pub fn critical_step(omega_max: f64) -> f64 {
    2.0 / omega_max / 12f64.sqrt()
}

/// Refuse a time step above the stable limit `dt_crit` of the stiffest contact, with the reason.
pub fn check_step(dt: f64, dt_crit: f64) -> Result<(), EngineError> {
    if !(dt > 0.0 && dt.is_finite()) {
        return Err(EngineError::Step(format!(
            "time step {dt:e} s is not a positive number"
        )));
    }
    if dt > dt_crit {
        return Err(EngineError::Step(format!(
            "time step {dt:e} s is {:.2} x the stable limit {dt_crit:e} s of the stiffest contact: \
             refused (velocity Verlet is unstable above it)",
            dt / dt_crit
        )));
    }
    Ok(())
}
