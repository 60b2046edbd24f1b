//! crossdem's engine: Hertz-Mindlin spheres in a deformable periodic cell. Material, plain packing
//! data, space (cell, neighbours, order), physics (one file per contact law), the system and its
//! one pair loop, measurements, dynamics (Verlet, damping, FIRE, a steerable `relax`), the exact
//! linear response and a progress trait. It reads and writes no files and knows nothing of the
//! reference codes, the result schema or the command line: those live above it, in the
//! `crossdem` crate.
//!
//! Units are SI throughout; stress and strain are compression positive.

pub mod dynamics;
pub mod error;
pub mod lattice;
pub mod linear;
pub mod material;
pub mod measure;
pub mod packing;
pub mod parallel;
pub mod physics;
pub mod plane;
pub mod progress;
pub mod space;
pub mod system;
pub mod tile;

pub use error::EngineError;
