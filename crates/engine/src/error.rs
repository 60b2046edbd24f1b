//! The engine's one error type. Each variant carries the message a user reads; the harness adds
//! the file, line or flag it came from.

use thiserror::Error;

/// What can go wrong inside the engine.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum EngineError {
    /// Material constants out of range.
    #[error("{0}")]
    Material(String),
    /// A singular, non-finite or inverted cell, or a deformation that would make one.
    #[error("{0}")]
    Cell(String),
    /// A time step that is not positive or above the stable limit.
    #[error("{0}")]
    Step(String),
    /// The linear-response solve failed (assembly, factorization or iteration).
    #[error("{0}")]
    Solve(String),
}

impl From<EngineError> for String {
    fn from(e: EngineError) -> String {
        e.to_string()
    }
}
