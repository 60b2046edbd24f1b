//! What several test files share: the FCC lattice-sum oracle, the golden check of emitted run
//! directories and the reference packings. (Each test file compiles its own copy and uses part of it.)
#![allow(dead_code)]

pub mod fcc;
pub mod golden;

use std::path::{Path, PathBuf};

/// A packing of `reference_inputs/packings/`: `fcc`, `random500`.
pub fn packing_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("reference_inputs/packings/{name}.csv"))
}
