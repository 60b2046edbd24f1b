//! Comparing moduli and running a reference code from a test.

use crossdem::codes::{run_code, Launcher, ReferenceCode, TestSpec};
use crossdem::compare::{ModuliResult, ModuliSet};
use crossdem::io::Packing;
use crossdem::protocol::moduli::{run_moduli, ModuliSettings, RelaxChoice};
use std::path::Path;
use std::time::Duration;

/// The four moduli of a set: M, K, mu pure shear, mu biaxial (each must be there).
pub fn values(m: &ModuliSet) -> [f64; 4] {
    [m.m, m.k, m.mu_pure_shear, m.mu_biaxial].map(|x| x.unwrap())
}

/// The largest relative difference of `a` from `b` over the four moduli.
pub fn worst(a: &ModuliSet, b: &ModuliSet) -> f64 {
    values(a)
        .iter()
        .zip(values(b))
        .map(|(x, y)| ((x - y) / y).abs())
        .fold(0.0, f64::max)
}

/// crossdem's three tests of `spec` on `p`, relaxed by `relax` ([`ModuliSettings::new`]).
pub fn measure(p: &Packing, spec: TestSpec, relax: RelaxChoice) -> ModuliResult {
    let s = ModuliSettings::new(spec, relax);
    run_moduli(p, Path::new("test.csv"), &s)
        .expect("runs")
        .result
}

/// `code` run on the packing `p` (read from `path`) with `spec` in `dir`, under `mpirun -np np`
/// when `np` > 1, for at most 600 s; panics with the error chain when the run fails.
pub fn run(
    code: &dyn ReferenceCode,
    (p, path): (&Packing, &Path),
    spec: &TestSpec,
    dir: &Path,
    np: usize,
) -> ModuliResult {
    let timeout = Duration::from_secs(600);
    run_code(code, p, path, spec, dir, timeout, &Launcher::mpirun(np))
        .unwrap_or_else(|e| panic!("{} run failed: {e:#}", code.name()))
}
