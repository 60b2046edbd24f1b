//! Progress of long engine work, reported to whoever drives it. The engine never prints: a
//! driver passes a [`Progress`] (the command line draws bars, a library caller may log or ignore).

/// A sink for progress: `total` units of work, `done` so far, and a short message.
pub trait Progress: Sync {
    /// `done` of `total` units finished; `message` says what is being done.
    fn update(&self, done: u64, total: u64, message: &str);
}

/// Progress that goes nowhere.
#[derive(Debug, Clone, Copy, Default)]
pub struct Silent;

impl Progress for Silent {
    fn update(&self, _done: u64, _total: u64, _message: &str) {}
}
