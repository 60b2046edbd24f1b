//! Files at the edges: the packing format, atomic writes, results reused by fingerprint and input
//! errors that name their place.

pub mod atomic;
pub mod dump;
pub mod error;
pub mod packing;
pub mod physics;
pub mod reuse;

pub use atomic::write_atomic;
pub use error::InputError;
pub use packing::{Packing, PackingFile};
