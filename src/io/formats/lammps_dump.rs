//! LAMMPS and LIGGGHTS `dump custom` files: frames of `ITEM: TIMESTEP`, `ITEM: NUMBER OF ATOMS`,
//! `ITEM: BOX BOUNDS [xy xz yz] ...` and `ITEM: ATOMS col col ...` (other items are skipped).
//!
//! Columns in any order: `id`; `x y z`, `xu yu zu`, `xs ys zs` or `xsu ysu zsu`; `radius` or
//! `diameter`; `ix iy iz` (applied to wrapped positions). The bounds of a triclinic box are its
//! bounding box (`xlo_bound = xlo + min(0, xy, xz, xy+xz)`, `xhi_bound = xhi + max(...)`, `ylo_bound
//! = ylo + min(0, yz)`, `yhi_bound = yhi + max(0, yz)`); they are converted back to `xlo xhi ylo
//! yhi` before the cell is formed. The last frame is read unless a frame (from 0) is asked for.
//!
//! LIGGGHTS (3.8) writes the bounds with `%g`, six digits: give its exact cell with `--cell`, which
//! replaces the box's.
//!
//! Written as one frame of `id type radius x y z` with `{:e}` numbers: orthogonal cells and every
//! position round-trip bit for bit; a triclinic cell's lengths go through the bounding box
//! (`(lx + m) - m`), which can move their last bit. Scaled coordinates (`xs`) cannot be exact.

use super::{
    cell_of_lammps_box, fields, integer, not_lammps_form, number, numbers, Format, Grains,
};
use crate::io::{InputError, Packing};
use nalgebra::Vector3;
use std::fmt::Write as _;
use std::path::Path;

/// Position columns: names and whether they are scaled (fractional) and wrapped.
const POSITIONS: [([&str; 3], bool, bool); 4] = [
    (["x", "y", "z"], false, true),
    (["xu", "yu", "zu"], false, false),
    (["xs", "ys", "zs"], true, true),
    (["xsu", "ysu", "zsu"], true, false),
];

/// The column layout of an `ITEM: ATOMS` line.
struct Columns {
    n: usize,
    id: usize,
    pos: [usize; 3],
    scaled: bool,
    image: Option<[usize; 3]>,
    radius: usize,
    /// The radius column holds diameters.
    diameter: bool,
}

fn columns(path: &Path, line: usize, names: &[&str]) -> Result<Columns, InputError> {
    let find = |c: &str| names.iter().position(|n| *n == c);
    let missing =
        |what: &str| InputError::at(path, line, "ITEM: ATOMS", format!("missing column {what}"));
    let id = find("id").ok_or_else(|| missing("id"))?;
    let (pos, scaled, wrapped) = POSITIONS
        .iter()
        .find_map(|(c, s, w)| Some(([find(c[0])?, find(c[1])?, find(c[2])?], *s, *w)))
        .ok_or_else(|| missing("x y z (or xu yu zu, xs ys zs, xsu ysu zsu)"))?;
    let (radius, diameter) = match (find("radius"), find("diameter")) {
        (Some(r), _) => (r, false),
        (None, Some(d)) => (d, true),
        (None, None) => return Err(missing("radius (or diameter)")),
    };
    let image = match (find("ix"), find("iy"), find("iz")) {
        (Some(a), Some(b), Some(c)) if wrapped => Some([a, b, c]),
        _ => None,
    };
    Ok(Columns {
        n: names.len(),
        id,
        pos,
        scaled,
        image,
        radius,
        diameter,
    })
}

/// The cell and the box corner of a `BOX BOUNDS` item (its header words after `BOX BOUNDS` and
/// its three lines).
fn box_cell(
    path: &Path,
    line: usize,
    head: &str,
    rows: &[&str],
) -> Result<(super::Cell, Vector3<f64>), InputError> {
    let triclinic = head.split_whitespace().take(3).collect::<Vec<_>>() == ["xy", "xz", "yz"];
    let n = if triclinic { 3 } else { 2 };
    let mut b = [[0.0; 3]; 3];
    for (d, row) in rows.iter().enumerate() {
        let v = numbers(path, line + 1 + d, "BOX BOUNDS", row, n)?;
        b[d][..n].copy_from_slice(&v);
    }
    let (xy, xz, yz) = (b[0][2], b[1][2], b[2][2]);
    let (xlo, xhi) = (
        b[0][0] - 0f64.min(xy).min(xz).min(xy + xz),
        b[0][1] - 0f64.max(xy).max(xz).max(xy + xz),
    );
    let (ylo, yhi) = (b[1][0] - 0f64.min(yz), b[1][1] - 0f64.max(yz));
    let (zlo, zhi) = (b[2][0], b[2][1]);
    let cell = cell_of_lammps_box(
        path,
        line,
        "BOX BOUNDS",
        [xhi - xlo, yhi - ylo, zhi - zlo, xy, xz, yz],
    )?;
    Ok((cell, Vector3::new(xlo, ylo, zlo)))
}

/// The 0-based line index where each frame (`ITEM: TIMESTEP`) starts.
fn frame_starts(lines: &[&str]) -> Vec<usize> {
    lines
        .iter()
        .enumerate()
        .filter(|(_, l)| l.trim() == "ITEM: TIMESTEP")
        .map(|(k, _)| k)
        .collect()
}

/// Read frame `frame` (from 0; None: the last) of a dump; `cell` (`--cell`) replaces the box's
/// cell, whose corner stays the origin of unscaled positions.
pub(super) fn read(
    path: &Path,
    text: &str,
    frame: Option<usize>,
    cell: Option<super::Cell>,
) -> Result<Grains, InputError> {
    let lines: Vec<&str> = text.lines().collect();
    let starts = frame_starts(&lines);
    if starts.is_empty() {
        return Err(InputError::at(
            path,
            1,
            "ITEM: TIMESTEP",
            "not a dump: no ITEM: TIMESTEP",
        ));
    }
    let f = frame.unwrap_or(starts.len() - 1);
    let Some(&start) = starts.get(f) else {
        return Err(InputError::flag(
            "--frame",
            format!(
                "frame {f} does not exist: {} has {} frames (0 to {})",
                path.display(),
                starts.len(),
                starts.len() - 1
            ),
        ));
    };
    let end = starts.get(f + 1).copied().unwrap_or(lines.len());
    read_frame(path, &lines[..end], start, cell)
}

/// Parse one frame: `lines[start..]` up to the end of the slice.
fn read_frame(
    path: &Path,
    lines: &[&str],
    start: usize,
    given: Option<super::Cell>,
) -> Result<Grains, InputError> {
    let mut natoms = None;
    let mut cell = None;
    let mut k = start;
    while k < lines.len() {
        let item = lines[k].trim();
        let line = k + 1;
        k += 1;
        let Some(item) = item.strip_prefix("ITEM:").map(str::trim) else {
            continue;
        };
        if item == "NUMBER OF ATOMS" {
            let s = lines.get(k).map(|l| l.trim()).unwrap_or("");
            natoms = Some(s.parse::<usize>().map_err(|_| {
                InputError::at(
                    path,
                    k + 1,
                    "NUMBER OF ATOMS",
                    format!("not a count: {s:?}"),
                )
            })?);
        } else if let Some(head) = item.strip_prefix("BOX BOUNDS") {
            if lines.len() < k + 3 {
                return Err(InputError::at(
                    path,
                    line,
                    "BOX BOUNDS",
                    "needs three lines",
                ));
            }
            cell = Some(box_cell(path, line, head, &lines[k..k + 3])?);
        } else if let Some(cols) = item.strip_prefix("ATOMS") {
            let frame_line = start + 1;
            let boxed = match (given, cell) {
                (Some(c), b) => (c, b.map_or(Vector3::zeros(), |b| b.1)),
                (None, Some(b)) => b,
                (None, None) => {
                    return Err(InputError::at(
                        path,
                        frame_line,
                        "BOX BOUNDS",
                        "missing box: this frame has no ITEM: BOX BOUNDS (or give --cell)",
                    ))
                }
            };
            let n = natoms.ok_or_else(|| {
                InputError::at(
                    path,
                    frame_line,
                    "NUMBER OF ATOMS",
                    "missing: this frame has no ITEM: NUMBER OF ATOMS",
                )
            })?;
            let names: Vec<&str> = cols.split_whitespace().collect();
            let c = columns(path, line, &names)?;
            return atoms(path, (lines, k), n, &c, boxed);
        }
    }
    Err(InputError::at(
        path,
        start + 1,
        "ITEM: ATOMS",
        "missing: this frame has no ITEM: ATOMS",
    ))
}

/// The `n` atom lines from `lines[k..]`.
fn atoms(
    path: &Path,
    (lines, k): (&[&str], usize),
    n: usize,
    c: &Columns,
    (cell, origin): (super::Cell, Vector3<f64>),
) -> Result<Grains, InputError> {
    let mut g = Grains::new(cell, "BOX BOUNDS");
    let radius_field = if c.diameter { "diameter" } else { "radius" };
    for j in 0..n {
        let line = k + j + 1;
        let s = lines.get(k + j).map(|l| l.trim()).unwrap_or("");
        if s.starts_with("ITEM:") || k + j >= lines.len() {
            return Err(InputError::at(
                path,
                line,
                "ITEM: ATOMS",
                format!("NUMBER OF ATOMS is {n}, the frame has {j} atom lines"),
            ));
        }
        let w = fields(path, line, s, c.n, "the ITEM: ATOMS columns")?;
        let id = w[c.id].parse::<u64>().map_err(|_| {
            InputError::at(
                path,
                line,
                "id",
                format!("id must be a positive integer, got {:?}", w[c.id]),
            )
        })?;
        let names = ["x", "y", "z"];
        let mut v = Vector3::zeros();
        for d in 0..3 {
            v[d] = number(path, line, names[d], w[c.pos[d]])?;
        }
        let mut x = if c.scaled {
            cell.to_cart(&v)
        } else {
            v - origin
        };
        if let Some(im) = c.image {
            let m = [
                integer(path, line, "ix", w[im[0]])?,
                integer(path, line, "iy", w[im[1]])?,
                integer(path, line, "iz", w[im[2]])?,
            ];
            if m != [0, 0, 0] {
                x += cell.image_shift(&m);
            }
        }
        let r = number(path, line, radius_field, w[c.radius])?;
        let r = if c.diameter { 0.5 * r } else { r };
        g.push(path, line, (id, "id"), x, (r, radius_field))?;
    }
    Ok(g)
}

/// One frame (timestep 0) of `id type radius x y z`.
pub(super) fn write(p: &Packing) -> Result<String, InputError> {
    let bounds =
        crate::io::dump::box_bounds(&p.cell).ok_or_else(|| not_lammps_form(Format::LammpsDump))?;
    let mut s = format!(
        "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n{}\n{bounds}ITEM: ATOMS id type radius x y z\n",
        p.len()
    );
    for i in 0..p.len() {
        let x = &p.pos[i];
        let _ = writeln!(
            s,
            "{} 1 {:e} {:e} {:e} {:e}",
            p.ids[i], p.radius[i], x.x, x.y, x.z
        );
    }
    Ok(s)
}
