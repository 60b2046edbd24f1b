//! Where long computations say how far they got. The engine and the protocols report through
//! [`Progress`]; what is shown (bars, lines on stderr, nothing) is the caller's choice: the
//! command line draws bars, a library user or a test passes [`Silent`].

use std::sync::Arc;

/// A receiver of progress reports: one task at a time, reported to from any thread.
pub trait Progress: Send + Sync {
    /// A task begins: `name` heads it, `len` units long (`None`: not known), counted in `unit`.
    fn start(&self, name: &str, len: Option<u64>, unit: &str);
    /// The task's position and a short message on its state.
    fn set(&self, pos: u64, message: &str);
    /// `n` more units of the task are done.
    fn inc(&self, n: u64);
    /// A line worth keeping (where a bar is drawn, it is printed above it).
    fn line(&self, text: &str);
    /// The task is done.
    fn finish(&self);
}

/// Reports nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct Silent;

impl Progress for Silent {
    fn start(&self, _: &str, _: Option<u64>, _: &str) {}
    fn set(&self, _: u64, _: &str) {}
    fn inc(&self, _: u64) {}
    fn line(&self, _: &str) {}
    fn finish(&self) {}
}

/// A shared reporter, as settings carry it.
pub type Reporter = Arc<dyn Progress>;

/// The reporter that reports nothing.
pub fn silent() -> Reporter {
    Arc::new(Silent)
}

impl std::fmt::Debug for dyn Progress {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("dyn Progress")
    }
}
