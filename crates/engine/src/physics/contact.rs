//! The interface of a contact law, chosen at compile time by the pair loop.

use nalgebra::Vector3;

/// Geometry of one touching pair (overlap > 0), seen from grain i.
#[derive(Debug, Clone, Copy)]
pub struct Geometry {
    /// Unit normal from the centre of i to the centre of j.
    pub n: Vector3<f64>,
    /// Total overlap delta = r_i + r_j - |d| > 0.
    pub delta: f64,
    /// Effective radius R* = r_i r_j / (r_i + r_j).
    pub r_star: f64,
}

/// A sphere-sphere contact law. `FRICTIONAL = false` compiles the pair loop without tangential
/// history, relative velocities or rotations.
pub trait ContactLaw: Sync + Send {
    /// Per-contact history (a zero-sized type for a memoryless law).
    type History: Copy + Default + PartialEq + Send + Sync + std::fmt::Debug;
    /// Whether the law has tangential forces (and so torques, rotations and history).
    const FRICTIONAL: bool;
    /// Magnitude of the repulsive normal force, N.
    fn normal_force(&self, delta: f64, r_star: f64) -> f64;
    /// Normal stiffness dF_n/d(delta), N/m.
    fn normal_stiffness(&self, delta: f64, r_star: f64) -> f64;
    /// Tangential stiffness at this overlap, N/m (by default 0: a frictionless law).
    fn tangential_stiffness(&self, _delta: f64, _r_star: f64) -> f64 {
        0.0
    }
    /// Advance the tangential force on grain i by one increment: `du` is the displacement of j's
    /// contact point relative to i's over the increment, `twist` the mean spin about `n` times the
    /// increment (rad). Returns the tangential force on i, which must be `stored_tangential` of
    /// the updated history (the pair loop keeps only that), and whether the contact slid (by
    /// default none, never).
    #[inline(always)]
    fn tangential(
        &self,
        _hist: &mut Self::History,
        _geo: &Geometry,
        _du: &Vector3<f64>,
        _twist: f64,
        _f_n: f64,
    ) -> (Vector3<f64>, bool) {
        (Vector3::zeros(), false)
    }
    /// The largest tangential force a contact with normal force `f_n` carries (Coulomb), N (by
    /// default no cap).
    fn friction_cap(&self, _f_n: f64) -> f64 {
        f64::INFINITY
    }
    /// The stored tangential force on i (by default zero: a memoryless law).
    fn stored_tangential(&self, _hist: &Self::History) -> Vector3<f64> {
        Vector3::zeros()
    }
    /// What each grain's lever arm (centre to contact point, for the contact-point velocity and
    /// the torque) is short of its radius at overlap `delta`: delta / 2, the paper's; only the
    /// planted fault [`super::FullRadiusArm`] changes it.
    #[inline(always)]
    fn lever_offset(&self, delta: f64) -> f64 {
        0.5 * delta
    }
}
