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
    let packing = a.format.read(&a.input)?;
    write_any(&packing, &a.out, to)?;
    eprintln!(
        "wrote {} ({}, {} grains)",
        a.out.display(),
        to.name(),
        packing.len()
    );
    Ok(())
}
