//! Files at the edges: the packing formats (crossdem's and the codes'), atomic writes, the
//! output-folder lock, results reused by fingerprint, files held unchanged between reads and
//! input errors that name their place.

pub mod atomic;
pub mod dump;
pub mod error;
pub mod formats;
pub mod lock;
pub mod packing;
pub mod physics;
pub mod plane;
pub mod reuse;
pub mod unchanged;

pub use atomic::write_atomic;
pub use error::InputError;
pub use formats::{read_any, write_any, Format, ReadOptions};
pub use packing::{Packing, PackingFile};
