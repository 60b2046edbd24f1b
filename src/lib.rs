//! crossdem: a Hertz-Mindlin Discrete Element engine for spheres in a deformable periodic cell,
//! and a harness that cross-validates it against LAMMPS, LIGGGHTS and YADE on the protocol of
//! Makse, Gland, Johnson & Schwartz, PRL 83, 5070 (1999).
//!
//! Units are SI throughout; stress and strain are compression positive.

pub mod cli;
pub mod codes;
pub mod harness;
pub mod io;
pub mod memory;
pub mod protocol;
pub mod spec;

pub use crossdem_compare as compare;
pub use crossdem_engine::{
    dynamics, lattice, linear, material, measure, parallel, physics, plane, progress, space,
    system, EngineError,
};
