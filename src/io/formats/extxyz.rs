//! Extended XYZ as ASE and OVITO write it: frames of an atom count, a comment line of `key=value`
//! pairs (`Lattice="ax ay az bx by bz cx cy cz"`, the cell vectors; `Properties=name:type:cols:...`;
//! optional `Origin="x y z"`), and one atom per line. Read: `pos` (R:3), a radius column (`radius`,
//! `radii`, `Radius`, or `diameter`/`Diameter`), ids from `id`/`ID`/`identifier` (else line order
//! 1..N); the last frame unless one (from 0) is asked for; `--cell` instead of a missing `Lattice`.
//!
//! Written with `Properties=id:I:1:species:S:1:pos:R:3:radius:R:1`, species `X` (ASE's dummy
//! atom) and `{:e}` numbers: grains and cell round-trip bit for bit.

use super::{cell_words, fields, number, parse_cell, Cell, Grains};
use crate::io::{InputError, Packing};
use nalgebra::Vector3;
use std::fmt::Write as _;
use std::path::Path;

/// The `key=value` pairs of a comment line (values may be in double quotes).
fn pairs(s: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut chars = s.chars().peekable();
    loop {
        while chars.peek().is_some_and(|c| c.is_whitespace()) {
            chars.next();
        }
        let key: String = chars.by_ref().take_while(|c| *c != '=').collect();
        if key.is_empty() {
            return out;
        }
        let value: String = if chars.peek() == Some(&'"') {
            chars.next();
            chars.by_ref().take_while(|c| *c != '"').collect()
        } else {
            chars.by_ref().take_while(|c| !c.is_whitespace()).collect()
        };
        out.push((key.trim().to_string(), value));
    }
}

/// Where the columns are: id, position, radius (and whether it holds diameters), and the count.
struct Layout {
    n: usize,
    id: Option<usize>,
    pos: usize,
    radius: usize,
    diameter: bool,
}

fn layout(path: &Path, line: usize, props: &str) -> Result<Layout, InputError> {
    let f: Vec<&str> = props.split(':').collect();
    if !f.len().is_multiple_of(3) {
        return Err(InputError::at(
            path,
            line,
            "Properties",
            "expected name:type:count triples",
        ));
    }
    let (mut col, mut id, mut pos, mut radius) = (0, None, None, None);
    for t in f.chunks(3) {
        let count: usize = t[2].parse().map_err(|_| {
            InputError::at(
                path,
                line,
                "Properties",
                format!("not a column count: {:?}", t[2]),
            )
        })?;
        match (t[0], count) {
            ("id" | "ID" | "identifier" | "Identifier", 1) => id = Some(col),
            ("pos" | "Pos" | "Position", 3) => pos = Some(col),
            ("radius" | "radii" | "Radius", 1) => radius = Some((col, false)),
            ("diameter" | "Diameter", 1) if radius.is_none() => radius = Some((col, true)),
            _ => {}
        }
        col += count;
    }
    let pos = pos.ok_or_else(|| InputError::at(path, line, "Properties", "no pos:R:3 column"))?;
    let (radius, diameter) = radius.ok_or_else(|| {
        InputError::at(path, line, "Properties", "no radius (or diameter) column")
    })?;
    Ok(Layout {
        n: col,
        id,
        pos,
        radius,
        diameter,
    })
}

/// The 0-based line index of each frame's count line.
fn frame_starts(path: &Path, lines: &[&str]) -> Result<Vec<(usize, usize)>, InputError> {
    let mut starts = Vec::new();
    let mut k = 0;
    while k < lines.len() {
        let s = lines[k].trim();
        if s.is_empty() {
            k += 1;
            continue;
        }
        let n: usize = s.parse().map_err(|_| {
            InputError::at(
                path,
                k + 1,
                "count",
                format!("expected the atom count of a frame, got {s:?}"),
            )
        })?;
        starts.push((k, n));
        k += n + 2;
    }
    Ok(starts)
}

/// Read frame `frame` (None: the last); `cell` is used where the frame has no `Lattice`.
pub(super) fn read(
    path: &Path,
    text: &str,
    frame: Option<usize>,
    cell: Option<Cell>,
) -> Result<Grains, InputError> {
    let lines: Vec<&str> = text.lines().collect();
    let starts = frame_starts(path, &lines)?;
    let f = frame.unwrap_or(starts.len().saturating_sub(1));
    let Some(&(k, n)) = starts.get(f) else {
        return Err(InputError::flag(
            "--frame",
            format!(
                "frame {f} does not exist: {} has {} frames",
                path.display(),
                starts.len()
            ),
        ));
    };
    let line = k + 2;
    let comment = lines.get(k + 1).copied().unwrap_or("");
    let kv = pairs(comment);
    let get = |key: &str| {
        kv.iter()
            .find(|(k, _)| k.eq_ignore_ascii_case(key))
            .map(|(_, v)| v.as_str())
    };
    let cell = match (cell, get("Lattice")) {
        (Some(c), _) => c,
        (None, Some(l)) => {
            let words = l.split_whitespace().count();
            if words != 9 {
                return Err(InputError::at(
                    path,
                    line,
                    "Lattice",
                    format!("expected 9 numbers, got {words}"),
                ));
            }
            parse_cell(l).map_err(|e| InputError::at(path, line, "Lattice", e))?
        }
        (None, None) => {
            return Err(InputError::at(
                path,
                line,
                "Lattice",
                "missing box: the comment line has no Lattice=\"...\" (or give --cell)",
            ))
        }
    };
    let origin = match get("Origin") {
        Some(o) => Vector3::from_column_slice(&super::numbers(path, line, "Origin", o, 3)?),
        None => Vector3::zeros(),
    };
    let props = get("Properties").unwrap_or("species:S:1:pos:R:3");
    let c = layout(path, line, props)?;
    let mut g = Grains::new(cell, "Lattice");
    for j in 0..n {
        let line = k + 3 + j;
        let Some(s) = lines.get(k + 2 + j) else {
            return Err(InputError::at(
                path,
                line,
                "record",
                format!("the frame says {n} atoms, the file ends after {j}"),
            ));
        };
        let w = fields(path, line, s, c.n, "the Properties columns")?;
        let id = match c.id {
            Some(i) => w[i].parse::<u64>().map_err(|_| {
                InputError::at(
                    path,
                    line,
                    "id",
                    format!("id must be a positive integer, got {:?}", w[i]),
                )
            })?,
            None => j as u64 + 1,
        };
        let x = Vector3::new(
            number(path, line, "pos", w[c.pos])?,
            number(path, line, "pos", w[c.pos + 1])?,
            number(path, line, "pos", w[c.pos + 2])?,
        ) - origin;
        let field = if c.diameter { "diameter" } else { "radius" };
        let r = number(path, line, field, w[c.radius])?;
        g.push(
            path,
            line,
            (id, "id"),
            x,
            (if c.diameter { 0.5 * r } else { r }, field),
        )?;
    }
    Ok(g)
}

/// One frame of a packing.
pub(super) fn write(p: &Packing) -> String {
    let mut s = String::with_capacity(80 * p.len() + 256);
    let _ = writeln!(
        s,
        "{}\nLattice=\"{}\" Properties=id:I:1:species:S:1:pos:R:3:radius:R:1 pbc=\"T T T\"",
        p.len(),
        cell_words(&p.cell)
    );
    for i in 0..p.len() {
        let x = &p.pos[i];
        let _ = writeln!(
            s,
            "{} X {:e} {:e} {:e} {:e}",
            p.ids[i], x.x, x.y, x.z, p.radius[i]
        );
    }
    s
}
