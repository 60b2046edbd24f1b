//! Physics: contact laws between two spheres, each a small unit with its parameters and its
//! per-contact history, plugged into the generic pair loop of [`crate::system`]; [`Law`] chooses
//! one for a run.

pub mod contact;
pub mod frictional;
pub mod hertz;
pub mod hooke;
pub mod law;
pub mod mindlin;
pub mod planted;
pub mod timestep;

pub use contact::{ContactLaw, Geometry};
pub use frictional::{Frictional, TangentialStiffness};
pub use hertz::Hertz;
pub use hooke::{Hooke, HookeHistory, LinearTangential};
pub use law::{Law, WithLaw};
pub use mindlin::{HertzMindlin, Mindlin};
pub use planted::FullRadiusArm;
