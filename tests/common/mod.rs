//! What several test files share: the FCC lattice-sum oracle, the golden check of emitted run
//! directories, the reference packings, running the binary and the codes, comparing moduli. (Each
//! test file compiles its own copy and uses part of it.)
#![allow(dead_code)]

pub mod cli;
pub mod fcc;
pub mod golden;
pub mod moduli;

use crossdem::codes::{is_installed, ReferenceCode};
use std::path::{Path, PathBuf};

/// Fail (these tests need the program) unless `code` is installed.
pub fn require(code: &dyn ReferenceCode) {
    assert!(
        is_installed(code),
        "{} is not on PATH: install it with `apt-get install -y {}` (these tests need it)",
        code.program(),
        code.apt_package()
    );
}

/// A packing of `reference_inputs/packings/`: `fcc`, `random500`.
pub fn packing_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("reference_inputs/packings/{name}.csv"))
}

/// Run a test body on a pool of its own with one worker, the body on the worker itself: the tests
/// already run in parallel, and at 256 grains handing each pair loop to another thread costs more
/// than the loop.
pub fn pooled<T: Send>(f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool")
        .install(f)
}
