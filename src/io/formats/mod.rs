//! The packing files other codes write and read, each one file here, all producing and consuming
//! the engine's plain [`Packing`] (cell matrix columns = cell vectors a, b, c, origin at 0; a
//! file's box origin is moved to 0 by shifting every position by the same vector):
//!
//! - `lammps-data`: a LAMMPS data file, `atom_style sphere` ([`lammps_data`]);
//! - `lammps-dump`: a LAMMPS or LIGGGHTS `dump custom` ([`lammps_dump`]);
//! - `yade-text`: YADE's `export.text` / `textExt` ([`yade_text`]);
//! - `extxyz`: extended XYZ as ASE and OVITO write it ([`extxyz`]);
//! - `csv`: crossdem's own `NAME.csv` + `NAME.json` ([`super::packing`]).
//!
//! [`read_any`] reads any of them (the format from `--from` or sniffed from the content) with
//! the checks of the CSV reader: positive unique ids, finite numbers, radii > 0, a cell at least
//! two largest diameters wide; every error names the file, the line and the field.

pub mod extxyz;
pub mod lammps_data;
pub mod lammps_dump;
pub mod yade_text;

use super::packing::check_cell;
use super::{InputError, Packing, PackingFile};
use crate::space::Cell;
use nalgebra::Vector3;
use serde_json::Map;
use std::collections::HashMap;
use std::path::Path;

/// A packing file format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// crossdem's `NAME.csv` + `NAME.json`.
    Csv,
    /// LAMMPS data file, `atom_style sphere`.
    LammpsData,
    /// LAMMPS / LIGGGHTS `dump custom`.
    LammpsDump,
    /// YADE `export.text` / `textExt`.
    YadeText,
    /// Extended XYZ (ASE, OVITO).
    ExtXyz,
}

/// Every format, in the order the help lists them.
pub const FORMATS: [Format; 5] = [
    Format::Csv,
    Format::LammpsData,
    Format::LammpsDump,
    Format::YadeText,
    Format::ExtXyz,
];

impl Format {
    /// The name `--from` and `--to` take.
    pub fn name(self) -> &'static str {
        match self {
            Format::Csv => "csv",
            Format::LammpsData => "lammps-data",
            Format::LammpsDump => "lammps-dump",
            Format::YadeText => "yade-text",
            Format::ExtXyz => "extxyz",
        }
    }

    /// Parse a format name (`liggghts-dump` is `lammps-dump`), naming `flag` on error.
    pub fn parse(s: &str, flag: &str) -> Result<Format, InputError> {
        if s == "liggghts-dump" {
            return Ok(Format::LammpsDump);
        }
        FORMATS.into_iter().find(|f| f.name() == s).ok_or_else(|| {
            let names: Vec<&str> = FORMATS.iter().map(|f| f.name()).collect();
            InputError::flag(
                flag,
                format!("unknown format {s:?}: expected {}", names.join(", ")),
            )
        })
    }

    /// The format of a file name's extension, if it has one of the usual ones.
    pub fn from_extension(path: &Path) -> Option<Format> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        Some(match ext.as_str() {
            "csv" => Format::Csv,
            "data" | "lmp" => Format::LammpsData,
            "dump" | "lammpstrj" | "liggghts" => Format::LammpsDump,
            "txt" | "text" => Format::YadeText,
            "xyz" | "extxyz" => Format::ExtXyz,
            _ => return None,
        })
    }

    /// The format of a file's content (its first non-blank lines).
    pub fn sniff(path: &Path, text: &str) -> Result<Format, InputError> {
        let mut lines = text.lines().map(str::trim).filter(|l| !l.is_empty());
        let first = lines.next().unwrap_or("");
        let second = lines.next().unwrap_or("");
        if first.starts_with("ITEM:") {
            Ok(Format::LammpsDump)
        } else if first.starts_with("id,") || first == "id" {
            Ok(Format::Csv)
        } else if first.parse::<u64>().is_ok()
            && (second.contains("Lattice=") || second.contains("Properties="))
        {
            Ok(Format::ExtXyz)
        } else if text.lines().any(|l| l.trim_start().starts_with("Atoms")) {
            Ok(Format::LammpsData) // its first line is a free comment, perhaps starting with #
        } else if first.starts_with('#') {
            Ok(Format::YadeText)
        } else {
            let names: Vec<&str> = FORMATS.iter().map(|f| f.name()).collect();
            Err(InputError::file(
                path,
                format!(
                    "cannot tell the packing format from the content: give --from ({})",
                    names.join(", ")
                ),
            ))
        }
    }
}

/// How a packing file is read: `--from`, `--frame`, `--cell`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ReadOptions {
    /// The format (None: sniffed from the content).
    pub from: Option<Format>,
    /// The frame of a dump or extended XYZ, from 0 (None: the last).
    pub frame: Option<usize>,
    /// The cell of a YADE text file (or one that replaces a dump's box or an extended XYZ's
    /// `Lattice`).
    pub cell: Option<Cell>,
}

/// Read a packing in any format; `--frame` and `--cell` are refused where a format has no use for
/// them.
pub fn read_any(path: &Path, opts: &ReadOptions) -> Result<Packing, InputError> {
    let sniffed;
    let format = match opts.from {
        Some(f) => f,
        None if Format::from_extension(path) == Some(Format::Csv) => Format::Csv,
        None => {
            let text = read_text(path)?;
            sniffed = Format::sniff(path, &text)?;
            sniffed
        }
    };
    if opts.frame.is_some() && !matches!(format, Format::LammpsDump | Format::ExtXyz) {
        return Err(InputError::flag(
            "--frame",
            format!(
                "{} has no frames (a {} file)",
                path.display(),
                format.name()
            ),
        ));
    }
    if opts.cell.is_some()
        && !matches!(
            format,
            Format::YadeText | Format::ExtXyz | Format::LammpsDump
        )
    {
        return Err(InputError::flag(
            "--cell",
            format!(
                "{} is a {} file, which holds its own cell",
                path.display(),
                format.name()
            ),
        ));
    }
    if format == Format::Csv {
        return Packing::read(path);
    }
    let text = read_text(path)?;
    let grains = match format {
        Format::LammpsData => lammps_data::read(path, &text)?,
        Format::LammpsDump => lammps_dump::read(path, &text, opts.frame, opts.cell)?,
        Format::YadeText => yade_text::read(path, &text, opts.cell)?,
        Format::ExtXyz => extxyz::read(path, &text, opts.frame, opts.cell)?,
        Format::Csv => unreachable!("read above"),
    };
    grains.finish(path)
}

/// Write a packing in `format` (the CSV with its sidecar; every other format as one file),
/// atomically. A cell a format cannot hold (LAMMPS's restricted triclinic form) is an
/// [`InputError`] naming `--to`.
pub fn write_any(p: &Packing, path: &Path, format: Format) -> anyhow::Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    let text = match format {
        Format::Csv => return Ok(p.write(path)?),
        Format::LammpsData => lammps_data::write(p)?,
        Format::LammpsDump => lammps_dump::write(p)?,
        Format::YadeText => yade_text::write(p),
        Format::ExtXyz => extxyz::write(p),
    };
    super::write_atomic(path, text.as_bytes())?;
    Ok(())
}

/// The error of a cell that LAMMPS's restricted triclinic form cannot hold.
fn not_lammps_form(format: Format) -> InputError {
    InputError::flag(
        "--to",
        format!(
            "{}: the cell is not in LAMMPS's restricted triclinic form (a along x, b in the xy \
             plane)",
            format.name()
        ),
    )
}

/// The cell as LAMMPS's `lx ly lz xy xz yz`, when it is in the restricted triclinic form.
fn lammps_box(cell: &Cell) -> Option<[f64; 6]> {
    let h = cell.matrix();
    if h[(1, 0)] != 0.0 || h[(2, 0)] != 0.0 || h[(2, 1)] != 0.0 {
        return None;
    }
    Some([
        h[(0, 0)],
        h[(1, 1)],
        h[(2, 2)],
        h[(0, 1)],
        h[(0, 2)],
        h[(1, 2)],
    ])
}

/// The cell of LAMMPS's `lx ly lz xy xz yz`, naming `line` and `field` if it is not a cell.
fn cell_of_lammps_box(
    path: &Path,
    line: usize,
    field: &str,
    b: [f64; 6],
) -> Result<Cell, InputError> {
    let [lx, ly, lz, xy, xz, yz] = b;
    if lx <= 0.0 || ly <= 0.0 || lz <= 0.0 {
        return Err(InputError::at(
            path,
            line,
            field,
            format!("box lengths must be > 0, got {lx:e} {ly:e} {lz:e}"),
        ));
    }
    Cell::from_vectors([[lx, 0.0, 0.0], [xy, ly, 0.0], [xz, yz, lz]])
        .map_err(|e| InputError::at(path, line, field, e))
}

/// Parse a finite number, naming the line and the field.
fn number(path: &Path, line: usize, field: &str, s: &str) -> Result<f64, InputError> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(InputError::at(
            path,
            line,
            field,
            format!("not finite: {s:?}"),
        )),
        Err(_) => Err(InputError::at(
            path,
            line,
            field,
            format!("not a number: {s:?}"),
        )),
    }
}

/// Parse an integer (an image flag), naming the line and the field.
fn integer(path: &Path, line: usize, field: &str, s: &str) -> Result<i32, InputError> {
    s.parse()
        .map_err(|_| InputError::at(path, line, field, format!("not an integer: {s:?}")))
}

/// The whitespace-separated fields of the record at `line`: exactly `n` of them, or an error
/// naming the layout (`what`).
fn fields<'a>(
    path: &Path,
    line: usize,
    s: &'a str,
    n: usize,
    what: &str,
) -> Result<Vec<&'a str>, InputError> {
    let w: Vec<&str> = s.split_whitespace().collect();
    if w.len() != n {
        return Err(InputError::at(
            path,
            line,
            "record",
            format!("{} values, expected {n} ({what})", w.len()),
        ));
    }
    Ok(w)
}

/// Parse `n` numbers of a whitespace-separated list, naming the line and the field.
fn numbers(
    path: &Path,
    line: usize,
    field: &str,
    s: &str,
    n: usize,
) -> Result<Vec<f64>, InputError> {
    let words: Vec<&str> = s.split_whitespace().collect();
    if words.len() != n {
        return Err(InputError::at(
            path,
            line,
            field,
            format!("expected {n} numbers, got {}", words.len()),
        ));
    }
    words.iter().map(|w| number(path, line, field, w)).collect()
}

/// A cell of three (`Lx Ly Lz`) or nine (`ax ay az bx by bz cx cy cz`, the cell vectors) numbers,
/// separated by commas or spaces: `--cell` and a YADE file's `# cell` comment.
pub fn parse_cell(s: &str) -> Result<Cell, String> {
    let v: Vec<f64> = s
        .split(|c: char| c == ',' || c.is_whitespace())
        .filter(|w| !w.is_empty())
        .map(|w| match w.parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(x),
            _ => Err(format!("not a finite number: {w:?}")),
        })
        .collect::<Result<_, _>>()?;
    let cell = match v.len() {
        3 => Cell::orthorhombic([v[0], v[1], v[2]]),
        9 => Cell::from_vectors([[v[0], v[1], v[2]], [v[3], v[4], v[5]], [v[6], v[7], v[8]]]),
        n => {
            return Err(format!(
                "expected Lx,Ly,Lz or the three cell vectors ax,ay,az,bx,by,bz,cx,cy,cz; got {n} \
                 numbers"
            ))
        }
    };
    cell.map_err(|e| e.to_string())
}

/// The nine numbers of a cell's vectors (rows), as `# cell` and `Lattice=` write them.
fn cell_words(cell: &Cell) -> String {
    let v = cell.vectors();
    v.iter()
        .flatten()
        .map(|x| format!("{x:e}"))
        .collect::<Vec<_>>()
        .join(" ")
}

/// Grains as a reader collects them, with the line each came from, before the checks every
/// format shares.
struct Grains {
    ids: Vec<u64>,
    pos: Vec<Vector3<f64>>,
    radius: Vec<f64>,
    lines: Vec<usize>,
    cell: Cell,
    /// The field that gave the cell, for the thin-cell message.
    cell_field: &'static str,
}

impl Grains {
    fn new(cell: Cell, cell_field: &'static str) -> Self {
        Grains {
            ids: Vec::new(),
            pos: Vec::new(),
            radius: Vec::new(),
            lines: Vec::new(),
            cell,
            cell_field,
        }
    }

    /// Add a grain read at `line`; `id` and `radius` are checked here (positive), `radius_field`
    /// names the radius column.
    fn push(
        &mut self,
        path: &Path,
        line: usize,
        id: (u64, &str),
        pos: Vector3<f64>,
        radius: (f64, &str),
    ) -> Result<(), InputError> {
        if id.0 == 0 {
            return Err(InputError::at(
                path,
                line,
                id.1,
                "id must be a positive integer, got 0",
            ));
        }
        if radius.0 <= 0.0 {
            return Err(InputError::at(
                path,
                line,
                radius.1,
                format!("radius must be > 0, got {:e}", radius.0),
            ));
        }
        self.ids.push(id.0);
        self.pos.push(pos);
        self.radius.push(radius.0);
        self.lines.push(line);
        Ok(())
    }

    /// The packing in ascending id order (the order of a parallel code's output is not
    /// meaningful), after refusing duplicate ids, an empty file and a thin cell.
    fn finish(self, path: &Path) -> Result<Packing, InputError> {
        if self.ids.is_empty() {
            return Err(InputError::file(path, "no particles"));
        }
        let mut first: HashMap<u64, usize> = HashMap::with_capacity(self.ids.len());
        for (k, &id) in self.ids.iter().enumerate() {
            if let Some(&j) = first.get(&id) {
                return Err(InputError::at(
                    path,
                    self.lines[k],
                    "id",
                    format!("duplicate id {id} (first at line {})", self.lines[j]),
                ));
            }
            first.insert(id, k);
        }
        let mut order: Vec<usize> = (0..self.ids.len()).collect();
        order.sort_by_key(|&k| self.ids[k]);
        let p = Packing {
            ids: self.ids,
            pos: self.pos,
            radius: self.radius,
            cell: self.cell,
            meta: Map::new(),
        }
        .reordered(&order);
        check_cell(&p, path, self.cell_field)?;
        Ok(p)
    }
}

fn read_text(path: &Path) -> Result<String, InputError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| InputError::file(path, format!("cannot read: {e}")))?;
    if text.trim().is_empty() {
        return Err(InputError::file(path, "empty file"));
    }
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(name: &str, text: &str, opts: ReadOptions) -> Result<Packing, InputError> {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join(name);
        std::fs::write(&p, text).unwrap();
        read_any(&p, &opts)
    }

    #[test]
    fn a_data_file_with_an_origin_image_flags_and_a_hash_title_reads_to_known_positions() {
        let text = "# a title\n\n2 atoms\n-1e-3 1e-3 xlo xhi\n0 2e-3 ylo yhi\n0 2e-3 zlo zhi\n\
                    5e-4 0 0 xy xz yz\n\nAtoms # sphere\n\n2 1 2e-4 2500 0 1e-3 1e-3 1 0 -1\n\
                    1 1 2e-4 2500 -9e-4 1e-4 1e-4\n\nVelocities\n\n1 0 0 0 0 0 0\n";
        let p = read("a", text, ReadOptions::default()).unwrap();
        assert_eq!(p.ids, [1, 2]);
        assert_eq!(p.radius, [1e-4, 1e-4]);
        // x - xlo, then + a - c with a = (2e-3, 0, 0), b = (5e-4, 2e-3, 0), c = (0, 0, 2e-3)
        assert_eq!(p.pos[1], Vector3::new(1e-3 + 2e-3, 1e-3, 1e-3 - 2e-3));
        assert_eq!(p.cell.vectors()[1], [5e-4, 2e-3, 0.0]);
    }

    #[test]
    fn a_dump_reads_its_last_frame_or_the_one_asked_for_in_any_column_order() {
        let frame = |t: u32, x: &str| {
            format!(
                "ITEM: TIMESTEP\n{t}\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS xy xz yz pp pp pp\n\
                 -2e-4 2e-3 -2e-4\n0 2e-3 0\n0 2e-3 0\nITEM: ATOMS diameter zs id ys xs\n\
                 2e-4 0.5 7 0.5 {x}\n2e-4 0.1 3 0.1 0.1\n"
            )
        };
        let text = frame(0, "0.25") + &frame(100, "0.5");
        let last = read("d", &text, ReadOptions::default()).unwrap();
        // bounding box: xlo = -2e-4 - min(0, xy) = 0, xhi = 2e-3 - max(0, xy) = 2e-3, xy = -2e-4
        assert_eq!(last.cell.vectors()[1], [-2e-4, 2e-3, 0.0]);
        assert_eq!(last.ids, [3, 7]);
        assert_eq!(last.radius, [1e-4, 1e-4]);
        assert_eq!(last.pos[1], last.cell.to_cart(&Vector3::new(0.5, 0.5, 0.5)));
        let first = ReadOptions {
            frame: Some(0),
            ..Default::default()
        };
        let p = read("d", &text, first).unwrap();
        assert_eq!(p.pos[1], p.cell.to_cart(&Vector3::new(0.25, 0.5, 0.5)));
    }

    #[test]
    fn extxyz_and_yade_text_read_cells_origins_and_diameters() {
        let xyz = "2\nLattice=\"2e-3 0 0 0 2e-3 0 0 0 2e-3\" Origin=\"-1e-3 0 0\" \
                   Properties=species:S:1:pos:R:3:diameter:R:1:id:I:1\n\
                   X -1e-3 0 0 2e-4 9\nX 0 0 0 2e-4 4\n";
        let p = read("x", xyz, ReadOptions::default()).unwrap();
        assert_eq!(p.ids, [4, 9]);
        assert_eq!(p.pos, [Vector3::new(1e-3, 0.0, 0.0), Vector3::zeros()]);
        assert_eq!(p.radius, [1e-4, 1e-4]);
        let yade = "#format id_x_y_z_r_matId\n# cell 2e-3 2e-3 2e-3\n0 1e-4 1e-4 1e-4 1e-4 0\n\
                    5 5e-4 1e-4 1e-4 1e-4 0\n";
        let p = read("y", yade, ReadOptions::default()).unwrap();
        assert_eq!(p.ids, [1, 6]);
        assert_eq!(p.cell.vectors()[2], [0.0, 0.0, 2e-3]);
        let flag = ReadOptions {
            cell: Some(parse_cell("3e-3,3e-3,3e-3").unwrap()),
            ..Default::default()
        };
        assert_eq!(
            read("y", yade, flag).unwrap().cell.volume(),
            3e-3f64.powi(3)
        );
        assert!(parse_cell("1,2").is_err());
        assert_eq!(
            Format::sniff(Path::new("a"), "#format x_y_z_r\n").unwrap(),
            Format::YadeText
        );
    }
}
