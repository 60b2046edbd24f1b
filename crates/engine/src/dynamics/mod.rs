//! Dynamics: velocity Verlet with damping, and FIRE relaxation steered by its caller, over translations and (for
//! frictional laws only) rotations; FIRE 2.0 with the cell strain under a target pressure
//! (`box_fire`) and a Newton finish at that pressure (`newton`).

pub mod box_fire;
pub mod fire;
pub mod newton;
pub mod plane;
pub mod relax;
pub mod verlet;
pub mod watch;

pub use fire::Fire;
pub use relax::{
    relax, relax_from, Check, Control, End, RelaxMethod, RelaxOutcome, RelaxSettings, RelaxState,
    Relaxed,
};
pub use verlet::{verlet_step, Damping};
