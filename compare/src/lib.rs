//! `crossdem-compare`: the `crossdem.moduli.v1` result schema that every code's results are read
//! into, and the cross-code comparison built on it: quantity-by-quantity checks against a
//! reference result with derived tolerances ([`tolerance`]), a catalogue of likely causes
//! ([`catalogue`]), reports ([`report`]), plots ([`plot`]) and a teaching page ([`explain`]).
//! It depends only on the schema, so it judges results from any code. [`figure`] draws every
//! figure of crossdem (these plots and the main crate's), with its own embedded font.
//!
//! Units: SI (Pa, m, s). Sign convention: compression positive for stress and strain.

pub mod anchor;
pub mod catalogue;
pub mod chart;
pub mod check;
pub mod explain;
pub mod figure;
pub mod html;
pub mod plot;
pub mod quantity;
pub mod report;
pub mod schema;
#[cfg(test)]
mod synthetic;
pub mod ticks;
pub mod tolerance;
pub mod verdict;

pub use anchor::Anchor;
pub use catalogue::Catalogue;
pub use check::{compare, regression, Check, Comparison, Run, Verdict};
pub use report::{terminal_table, write_reports};
pub use schema::{Moduli, ModuliResult, ModuliSet, TestResult, Tests, SCHEMA};
pub use tolerance::Tolerance;
