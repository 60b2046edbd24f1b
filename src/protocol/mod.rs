//! Protocols composed from the engine: surveying a packing's contacts, the moduli tests.

pub mod lattice;
pub mod survey;
