//! LAMMPS data files of `atom_style sphere`: the header's `N atoms`, `xlo xhi`, `ylo yhi`, `zlo
//! zhi` and optional `xy xz yz` (restricted triclinic: a = (lx,0,0), b = (xy,ly,0), c =
//! (xz,yz,lz)), and the `Atoms # sphere` section, columns `id type diameter density x y z` with
//! optional image flags `ix iy iz` (positions are unwrapped by them and moved so the box corner
//! `xlo ylo zlo` is the origin). Other sections are skipped. Written with `{:e}` numbers (the
//! shortest that round-trip), the diameter as 2 r (exact), one atom type, image flags 0.

use super::{cell_of_lammps_box, integer, lammps_box, not_lammps_form, number, Format, Grains};
use crate::io::{InputError, Packing};
use crate::material::Material;
use nalgebra::Vector3;
use std::fmt::Write as _;
use std::path::Path;

/// The text before a `#` comment.
fn strip(line: &str) -> &str {
    line.split('#').next().unwrap_or("").trim()
}

/// What the header gives: the atom count and the box.
struct Header {
    atoms: Option<usize>,
    lo: [Option<f64>; 3],
    hi: [f64; 3],
    tilt: [f64; 3],
    box_line: usize,
}

/// Read the header (line 2 to the first section keyword); the index of the first section line.
fn header(path: &Path, lines: &[&str]) -> Result<(Header, usize), InputError> {
    let mut h = Header {
        atoms: None,
        lo: [None; 3],
        hi: [0.0; 3],
        tilt: [0.0; 3],
        box_line: 1,
    };
    let mut k = 1;
    while k < lines.len() {
        let s = strip(lines[k]);
        let line = k + 1;
        if s.starts_with(|c: char| c.is_ascii_alphabetic()) {
            break;
        }
        let w: Vec<&str> = s.split_whitespace().collect();
        let bounds = ["xlo xhi", "ylo yhi", "zlo zhi"];
        let tail = |n: usize| w[w.len().min(n)..].join(" ");
        if w.len() == 2 && w[1] == "atoms" {
            let n = w[0].parse::<usize>().map_err(|_| {
                InputError::at(path, line, "atoms", format!("not a count: {:?}", w[0]))
            })?;
            h.atoms = Some(n);
        } else if let Some(d) = bounds.iter().position(|b| w.len() == 4 && tail(2) == *b) {
            h.lo[d] = Some(number(path, line, bounds[d], w[0])?);
            h.hi[d] = number(path, line, bounds[d], w[1])?;
            h.box_line = line;
        } else if w.len() == 6 && tail(3) == "xy xz yz" {
            for (t, word) in h.tilt.iter_mut().zip(&w) {
                *t = number(path, line, "xy xz yz", word)?;
            }
        }
        k += 1;
    }
    Ok((h, k))
}

/// Read a data file of `atom_style sphere`.
pub(super) fn read(path: &Path, text: &str) -> Result<Grains, InputError> {
    let lines: Vec<&str> = text.lines().collect();
    let (h, mut k) = header(path, &lines)?;
    let natoms = h
        .atoms
        .ok_or_else(|| InputError::field(path, "atoms", "missing: the header has no `N atoms`"))?;
    let mut lo = [0.0; 3];
    for (d, name) in ["xlo xhi", "ylo yhi", "zlo zhi"].iter().enumerate() {
        lo[d] = h.lo[d].ok_or_else(|| {
            InputError::field(
                path,
                name,
                format!("missing box: the header has no `{name}`"),
            )
        })?;
    }
    let [xy, xz, yz] = h.tilt;
    let lengths = [h.hi[0] - lo[0], h.hi[1] - lo[1], h.hi[2] - lo[2]];
    let cell = cell_of_lammps_box(
        path,
        h.box_line,
        "xlo xhi",
        [lengths[0], lengths[1], lengths[2], xy, xz, yz],
    )?;
    let origin = Vector3::from(lo);
    // Find the Atoms section; skip the others (their data lines start with a number).
    loop {
        let Some(raw) = lines.get(k) else {
            return Err(InputError::field(
                path,
                "Atoms",
                "missing: the file has no Atoms section",
            ));
        };
        let line = k + 1;
        k += 1;
        let s = raw.trim();
        if !s.starts_with("Atoms") {
            continue;
        }
        let style = s.split_once('#').map(|(_, c)| c.trim()).unwrap_or("");
        if !style.is_empty() && style != "sphere" {
            return Err(InputError::at(
                path,
                line,
                "Atoms",
                format!("atom style {style:?}: only `Atoms # sphere` is read (id type diameter density x y z)"),
            ));
        }
        break;
    }
    let mut g = Grains::new(cell, "xlo xhi");
    while g.ids.len() < natoms {
        let Some(raw) = lines.get(k) else {
            return Err(InputError::field(
                path,
                "Atoms",
                format!(
                    "the header says {natoms} atoms, the Atoms section has {}",
                    g.ids.len()
                ),
            ));
        };
        let line = k + 1;
        k += 1;
        let s = strip(raw);
        if s.is_empty() {
            continue;
        }
        let w: Vec<&str> = s.split_whitespace().collect();
        if w.len() != 7 && w.len() != 10 {
            return Err(InputError::at(
                path,
                line,
                "record",
                format!(
                    "{} values, expected 7 (id type diameter density x y z) or 10 (with ix iy iz)",
                    w.len()
                ),
            ));
        }
        let id = w[0].parse::<u64>().map_err(|_| {
            InputError::at(
                path,
                line,
                "id",
                format!("id must be a positive integer, got {:?}", w[0]),
            )
        })?;
        let d = number(path, line, "diameter", w[2])?;
        let mut x = Vector3::new(
            number(path, line, "x", w[4])?,
            number(path, line, "y", w[5])?,
            number(path, line, "z", w[6])?,
        ) - origin;
        if w.len() == 10 {
            let n = [
                integer(path, line, "ix", w[7])?,
                integer(path, line, "iy", w[8])?,
                integer(path, line, "iz", w[9])?,
            ];
            if n != [0, 0, 0] {
                x += cell.image_shift(&n);
            }
        }
        g.push(path, line, (id, "id"), x, (0.5 * d, "diameter"))?;
    }
    Ok(g)
}

/// The data file of a packing (density from the sidecar's `material.density`, else the paper's
/// glass).
pub(super) fn write(p: &Packing) -> Result<String, InputError> {
    let [lx, ly, lz, xy, xz, yz] =
        lammps_box(&p.cell).ok_or_else(|| not_lammps_form(Format::LammpsData))?;
    let density = p
        .meta
        .get("material")
        .and_then(|m| m.get("density"))
        .and_then(|d| d.as_f64())
        .unwrap_or(Material::default().density);
    let mut s = String::with_capacity(96 * p.len() + 512);
    let _ = writeln!(
        s,
        "LAMMPS data file (atom_style sphere), {} grains, written by crossdem convert\n",
        p.len()
    );
    let _ = writeln!(s, "{} atoms\n1 atom types\n", p.len());
    let _ = writeln!(s, "0 {lx:e} xlo xhi\n0 {ly:e} ylo yhi\n0 {lz:e} zlo zhi");
    if !p.cell.is_orthorhombic() {
        let _ = writeln!(s, "{xy:e} {xz:e} {yz:e} xy xz yz");
    }
    let _ = writeln!(s, "\nAtoms # sphere\n");
    for i in 0..p.len() {
        let x = &p.pos[i];
        let _ = writeln!(
            s,
            "{} 1 {:e} {density:e} {:e} {:e} {:e} 0 0 0",
            p.ids[i],
            2.0 * p.radius[i],
            x.x,
            x.y,
            x.z
        );
    }
    Ok(s)
}
