//! Dynamics: velocity Verlet with damping, and FIRE relaxation, over translations and (for
//! frictional laws only) rotations.

pub mod fire;
pub mod relax;
pub mod verlet;
pub mod watch;

pub use fire::Fire;
pub use relax::{relax, RelaxMethod, RelaxOutcome, RelaxSettings};
pub use verlet::{verlet_step, Damping};
