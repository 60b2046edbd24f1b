//! Protocols composed from the engine: surveying a packing's contacts, the moduli tests, speed
//! against error.

pub mod jam;
pub mod lattice;
pub mod moduli;
pub mod speed;
pub mod speed_plot;
pub mod survey;
