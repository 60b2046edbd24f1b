//! What several test files share: the FCC lattice-sum oracle and the golden check of emitted run
//! directories. (Each test file compiles its own copy and uses part of it.)
#![allow(dead_code)]

pub mod fcc;
pub mod golden;
