//! Protocols composed from the engine: preparing a packing (the paper's compression), the moduli
//! tests and their exact linear limit, jamming helpers, effective-medium theory, the strain search.
//! Nothing here knows the reference codes or the command line.

pub mod elastic_gas;
pub mod emt;
pub mod exact;
pub mod jam;
pub mod moduli;
pub mod prepare;
pub mod strain_search;
