//! `crossdem fcc`: write an FCC crystal packing.

use super::common::check_range;
use crate::io::PackingFile;
use clap::Args;
use std::path::PathBuf;

/// `crossdem fcc` flags.
#[derive(Args, Debug)]
pub struct FccArgs {
    /// Cubic unit cells per edge (4 grains each); at least 3 so the cell is wider than two diameters.
    #[arg(long, default_value_t = 3)]
    pub cells: usize,
    /// Sphere radius, m.
    #[arg(long, default_value_t = 1e-4)]
    pub radius: f64,
    /// Overlap of each contact as a fraction of the diameter.
    #[arg(long, default_value_t = 1e-4)]
    pub overlap: f64,
    /// Output packing CSV (its JSON sidecar is written beside it).
    #[arg(long, default_value = "out/fcc.csv")]
    pub out: PathBuf,
}

/// Write the crystal.
pub fn fcc(a: FccArgs) -> anyhow::Result<()> {
    if a.cells < 3 {
        return Err(crate::io::InputError::flag("--cells", "must be >= 3").into());
    }
    check_range("--radius", a.radius, 1e-300, 1e300, "radius must be > 0")?;
    check_range(
        "--overlap",
        a.overlap,
        1e-12,
        0.1,
        "overlap must be in [1e-12, 0.1]",
    )?;
    let p = crate::lattice::fcc(a.cells, a.radius, a.overlap);
    p.write(&a.out)?;
    eprintln!("wrote {} grains to {}", p.len(), a.out.display());
    Ok(())
}
