//! An input error that names the file, the line and the field it is about.

use std::fmt;
use std::path::{Path, PathBuf};

/// A user's mistake in an input file or option: printed as `file:line: field: message`.
#[derive(Debug, Clone, PartialEq)]
pub struct InputError {
    /// The file (or `<command line>` for flags).
    pub file: PathBuf,
    /// 1-based line, when the error has one.
    pub line: Option<usize>,
    /// The column, key or flag at fault.
    pub field: Option<String>,
    /// What is wrong.
    pub message: String,
}

impl InputError {
    /// An error about a whole file.
    pub fn file(file: &Path, message: impl Into<String>) -> Self {
        InputError {
            file: file.to_path_buf(),
            line: None,
            field: None,
            message: message.into(),
        }
    }
    /// An error at a line and field of a file.
    pub fn at(file: &Path, line: usize, field: &str, message: impl Into<String>) -> Self {
        InputError {
            file: file.to_path_buf(),
            line: Some(line),
            field: Some(field.to_string()),
            message: message.into(),
        }
    }
    /// An error about a field without a line (a JSON key, a command-line flag).
    pub fn field(file: &Path, field: &str, message: impl Into<String>) -> Self {
        InputError {
            file: file.to_path_buf(),
            line: None,
            field: Some(field.to_string()),
            message: message.into(),
        }
    }
    /// An error about a command-line flag.
    pub fn flag(flag: &str, message: impl Into<String>) -> Self {
        Self::field(Path::new("<command line>"), flag, message)
    }
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
        }
        if let Some(field) = &self.field {
            write!(f, ": field `{field}`")?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for InputError {}
