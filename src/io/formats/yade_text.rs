//! YADE's `export.text` / `export.textExt` files: a `#format x_y_z_r` line (or `x_y_z_r_matId`,
//! `id_x_y_z_r_matId`), `#` comment lines, then one sphere per line. YADE writes no cell: it comes
//! from `--cell` or from a comment `# cell Lx Ly Lz` or `# cell ax ay az bx by bz cx cy cz` (the
//! cell vectors, YADE's `O.cell.hSize` columns; `textExt(..., comment='cell ...')` writes one).
//! crossdem ids are YADE body ids + 1: line order for `x_y_z_r`, the id column otherwise.
//!
//! Written by crossdem with the `# cell` comment and `{:e}` numbers (YADE's own export uses `%g`,
//! six digits), as `x_y_z_r` when the ids are 1..N in order, else `id_x_y_z_r_matId`.

use super::{cell_words, fields, number, parse_cell, Cell, Grains};
use crate::io::{InputError, Packing};
use nalgebra::Vector3;
use std::fmt::Write as _;
use std::path::Path;

/// The data formats read, with their column count and whether the first column is the id.
const LAYOUTS: [(&str, usize, bool); 3] = [
    ("x_y_z_r", 4, false),
    ("x_y_z_r_matId", 5, false),
    ("id_x_y_z_r_matId", 6, true),
];

/// Read a YADE text export; `cell` (from `--cell`) wins over a `# cell` comment.
pub(super) fn read(path: &Path, text: &str, cell: Option<Cell>) -> Result<Grains, InputError> {
    let mut layout = LAYOUTS[0];
    let mut comment_cell = None;
    let mut rows = Vec::new();
    for (k, raw) in text.lines().enumerate() {
        let line = k + 1;
        let s = raw.trim();
        if let Some(c) = s.strip_prefix('#') {
            let c = c.trim();
            if let Some(f) = c.strip_prefix("format") {
                let f = f.trim();
                layout = *LAYOUTS.iter().find(|l| l.0 == f).ok_or_else(|| {
                    InputError::at(
                        path,
                        line,
                        "format",
                        format!(
                            "format {f:?}: expected x_y_z_r, x_y_z_r_matId or id_x_y_z_r_matId"
                        ),
                    )
                })?;
            } else if let Some(v) = c.strip_prefix("cell") {
                comment_cell =
                    Some(parse_cell(v).map_err(|e| InputError::at(path, line, "cell", e))?);
            }
        } else if !s.is_empty() {
            rows.push((line, s));
        }
    }
    let cell = cell.or(comment_cell).ok_or_else(|| {
        InputError::field(
            path,
            "cell",
            "missing box: a YADE text file holds no cell; give --cell Lx,Ly,Lz (or the nine \
             numbers of the cell vectors), or a `# cell ...` comment line",
        )
    })?;
    let (name, n, with_id) = layout;
    let mut g = Grains::new(cell, "cell");
    for (k, (line, s)) in rows.into_iter().enumerate() {
        let w = fields(path, line, s, n, &format!("#format {name}"))?;
        let (id, rest) = if with_id {
            let id = w[0].parse::<u64>().map_err(|_| {
                InputError::at(path, line, "id", format!("not a YADE body id: {:?}", w[0]))
            })?;
            (id + 1, &w[1..])
        } else {
            (k as u64 + 1, &w[..])
        };
        let x = Vector3::new(
            number(path, line, "x", rest[0])?,
            number(path, line, "y", rest[1])?,
            number(path, line, "z", rest[2])?,
        );
        let r = number(path, line, "r", rest[3])?;
        g.push(path, line, (id, "id"), x, (r, "r"))?;
    }
    Ok(g)
}

/// The text export of a packing, with its `# cell` comment.
pub(super) fn write(p: &Packing) -> String {
    let in_order = p.ids.iter().enumerate().all(|(k, &id)| id == k as u64 + 1);
    let mut s = String::with_capacity(80 * p.len() + 256);
    let format = if in_order {
        "x_y_z_r"
    } else {
        "id_x_y_z_r_matId"
    };
    let _ = writeln!(s, "#format {format}");
    let _ = writeln!(s, "# cell {}", cell_words(&p.cell));
    for i in 0..p.len() {
        let x = &p.pos[i];
        if !in_order {
            let _ = write!(s, "{}\t", p.ids[i] - 1);
        }
        let _ = write!(s, "{:e}\t{:e}\t{:e}\t{:e}", x.x, x.y, x.z, p.radius[i]);
        s.push_str(if in_order { "\n" } else { "\t0\n" });
    }
    s
}
