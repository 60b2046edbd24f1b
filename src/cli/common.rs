//! Shared pieces of the command line: flag checks and exit codes.

use crate::io::InputError;

/// Exit code for an error: 2 for a user's mistake (input, flags, run set-up), 1 otherwise.
pub fn exit_code(e: &anyhow::Error) -> i32 {
    if e.downcast_ref::<InputError>().is_some() {
        2
    } else if let Some(f) = e.downcast_ref::<Failed>() {
        f.code
    } else {
        2
    }
}

/// A command that ran but whose result is a failure (not converged, a check failed): exit `code`.
#[derive(Debug)]
pub struct Failed {
    /// Exit code.
    pub code: i32,
    /// What failed.
    pub message: String,
}

impl std::fmt::Display for Failed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for Failed {}

/// Check a flag value lies in a range, naming the flag.
pub fn check_range(flag: &str, v: f64, lo: f64, hi: f64, what: &str) -> Result<(), InputError> {
    if !v.is_finite() || v < lo || v > hi {
        return Err(InputError::flag(flag, format!("{what}, got {v}")));
    }
    Ok(())
}

/// Parse `--strain E|auto`.
pub fn parse_strain(s: &str) -> Result<Option<f64>, InputError> {
    if s == "auto" {
        return Ok(None);
    }
    let v: f64 = s.parse().map_err(|_| {
        InputError::flag(
            "--strain",
            format!("expected a number or `auto`, got {s:?}"),
        )
    })?;
    if !(v > 0.0 && v < 0.1) {
        return Err(InputError::flag(
            "--strain",
            format!("must be in (0, 0.1), got {v}"),
        ));
    }
    Ok(Some(v))
}

/// Check the common physics flags: alpha >= 0, friction >= 0.
pub fn check_law(alpha: f64, friction: f64) -> Result<(), InputError> {
    check_range("--alpha", alpha, 0.0, 1e6, "alpha must be >= 0")?;
    check_range("--friction", friction, 0.0, 1e6, "friction must be >= 0")?;
    Ok(())
}

/// A command-line usage error as one line naming the flag: `<command line>: field `--x`: ...`.
pub fn usage_error(e: &clap::Error) -> InputError {
    use clap::error::{ContextKind, ContextValue};
    let text = e.to_string();
    let head: Vec<&str> = text
        .lines()
        .take_while(|l| !l.trim().is_empty())
        .map(str::trim)
        .collect();
    let first = head.join(" ");
    let first = first.trim_start_matches("error: ");
    let name = |s: &str| {
        s.split_whitespace()
            .next()
            .unwrap_or("arguments")
            .to_string()
    };
    let field = match e.get(ContextKind::InvalidArg) {
        Some(ContextValue::String(s)) => name(s),
        Some(ContextValue::Strings(v)) if !v.is_empty() => name(&v[0]),
        _ => "arguments".to_string(),
    };
    InputError::flag(&field, format!("{first} (see --help)"))
}
