//! Physics: contact laws between two spheres, each a small unit with its parameters and its
//! per-contact history, plugged into the generic pair loop of [`crate::system`].

pub mod contact;
pub mod hertz;
pub mod mindlin;
pub mod timestep;

pub use contact::{ContactLaw, Geometry};
pub use hertz::Hertz;
pub use mindlin::HertzMindlin;
