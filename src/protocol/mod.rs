//! Protocols composed from the engine: surveying a packing's contacts, the moduli tests, speed
//! against error.

pub mod bench;
pub mod elastic_gas;
pub mod emt;
pub mod fire_checkpoint;
pub mod jam;
pub mod lattice;
pub mod moduli;
pub mod paper;
pub mod paper_report;
pub mod prepare;
pub mod relax_check;
pub mod scene;
pub mod speed;
pub mod speed_plot;
pub mod step_split;
pub mod strain_search;
pub mod stress_test;
pub mod survey;
