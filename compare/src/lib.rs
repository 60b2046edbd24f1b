//! `crossdem-compare`: the `crossdem.moduli.v1` result schema that every code's results are read
//! into, and (in later issues) the cross-code comparison built on it.
//!
//! Units: SI (Pa, m, s). Sign convention: compression positive for stress and strain.

pub mod schema;

pub use schema::{Moduli, ModuliResult, ModuliSet, TestResult, Tests, SCHEMA};
