//! `crossdem convert`: a packing from one format to another (`docs/formats.md`), and the
//! `--from`, `--frame`, `--cell` flags of every command that reads `--packing`.

use crate::io::formats::parse_cell;
use crate::io::{read_any, write_any, Format, InputError, Packing, ReadOptions};
use clap::Args;
use std::path::{Path, PathBuf};

/// How `--packing` is read: any format of `docs/formats.md`.
#[derive(Args, Debug, Clone, Default)]
pub struct PackingFormat {
    /// Format of --packing: csv, lammps-data, lammps-dump, yade-text, extxyz (default: from the
    /// content).
    #[arg(long, value_name = "FORMAT")]
    pub from: Option<String>,
    /// Frame of a dump or extended XYZ file, from 0 (default: the last).
    #[arg(long, value_name = "K")]
    pub frame: Option<usize>,
    /// Cell of a YADE text file, or one that replaces a dump's or extended XYZ's: Lx,Ly,Lz or the
    /// cell vectors ax,ay,az,bx,by,bz,cx,cy,cz (m).
    #[arg(long, value_name = "CELL")]
    pub cell: Option<String>,
}

impl PackingFormat {
    /// The read options these flags give.
    pub fn options(&self) -> Result<ReadOptions, InputError> {
        Ok(ReadOptions {
            from: self
                .from
                .as_deref()
                .map(|f| Format::parse(f, "--from"))
                .transpose()?,
            frame: self.frame,
            cell: self
                .cell
                .as_deref()
                .map(|c| parse_cell(c).map_err(|e| InputError::flag("--cell", e)))
                .transpose()?,
        })
    }

    /// Read the packing at `path` with these flags.
    pub fn read(&self, path: &Path) -> Result<Packing, InputError> {
        read_any(path, &self.options()?)
    }
}

/// `crossdem convert` flags.
#[derive(Args, Debug)]
pub struct ConvertArgs {
    /// The packing to convert.
    pub input: PathBuf,
    /// How it is read.
    #[command(flatten)]
    pub format: PackingFormat,
    /// Format written (default: from the extension of --out: .csv, .data, .dump, .txt, .xyz).
    #[arg(long, value_name = "FORMAT")]
    pub to: Option<String>,
    /// The file written (a CSV gets its JSON sidecar beside it).
    #[arg(long)]
    pub out: PathBuf,
    /// Write the cell repeated NX,NY,NZ times along its vectors (a static packing tiles into a
    /// static one of the same stress: a large scene from a small prepared one).
    #[arg(long, value_name = "NX,NY,NZ")]
    pub tile: Option<String>,
}

/// The `--tile` flag's three counts.
fn parse_tile(s: &str) -> Result<[usize; 3], InputError> {
    let bad = || {
        InputError::flag(
            "--tile",
            format!("expected three positive integers NX,NY,NZ, got {s:?}"),
        )
    };
    let n: Vec<usize> = s
        .split(',')
        .map(|x| x.trim().parse::<usize>().map_err(|_| bad()))
        .collect::<Result<_, _>>()?;
    match n[..] {
        [a, b, c] if a > 0 && b > 0 && c > 0 => Ok([a, b, c]),
        _ => Err(bad()),
    }
}

/// Read the input in any format and write it in another.
pub fn convert(a: ConvertArgs) -> anyhow::Result<()> {
    let to = match &a.to {
        Some(t) => Format::parse(t, "--to")?,
        None => Format::from_extension(&a.out).ok_or_else(|| {
            InputError::flag(
                "--to",
                format!(
                    "cannot tell the format from {}: give --to FORMAT",
                    a.out.display()
                ),
            )
        })?,
    };
    let tiles = a.tile.as_deref().map(parse_tile).transpose()?;
    let mut packing = a.format.read(&a.input)?;
    if let Some(n) = tiles {
        packing = packing.tiled(n)?;
    }
    write_any(&packing, &a.out, to)?;
    eprintln!(
        "wrote {} ({}, {} grains)",
        a.out.display(),
        to.name(),
        packing.len()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::parse_tile;

    #[test]
    fn tile_counts_are_three_positive_integers() {
        assert_eq!(parse_tile("2,3, 1").unwrap(), [2, 3, 1]);
        for bad in ["2,2", "2,2,2,2", "0,1,1", "a,1,1", "-1,1,1", ""] {
            let e = parse_tile(bad).unwrap_err().to_string();
            assert!(e.contains("--tile"), "{bad}: {e}");
        }
    }
}
