//! The LAMMPS run directories emitted for the canonical packings stay byte for byte the
//! committed ones in `reference_inputs/<packing>/lammps/` (`CROSSDEM_BLESS=1` rewrites them after an
//! intended change; see `tests/common/golden.rs`).

mod common;

use common::golden::check_run_directory;

#[test]
fn fcc_run_directory_is_unchanged() {
    check_run_directory("lammps", "fcc");
}

#[test]
fn random500_run_directory_is_unchanged() {
    check_run_directory("lammps", "random500");
}
