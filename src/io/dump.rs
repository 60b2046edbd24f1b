//! LAMMPS-style dumps that OVITO opens: `dump custom` of grains (id type radius x y z fx fy fz)
//! and a `dump local`-style file of contacts (the two ids, the force on the first, its normal
//! part and the overlap). Type 1 is the larger radius, 2 the smaller.

use super::write_atomic;
use crate::space::Cell;
use nalgebra::Vector3;
use std::fmt::Write as _;
use std::path::Path;

/// One contact of a contact dump.
#[derive(Debug, Clone, Copy)]
pub struct DumpContact {
    /// Id of the first grain.
    pub id1: u64,
    /// Id of the second grain.
    pub id2: u64,
    /// Force on the first grain, N.
    pub force: Vector3<f64>,
    /// Normal force magnitude, N (repulsive positive).
    pub f_n: f64,
    /// Overlap, m.
    pub overlap: f64,
}

/// The `BOX BOUNDS` item of a cell in LAMMPS form (a along x, b in the xy plane); None otherwise.
pub(crate) fn box_bounds(cell: &Cell) -> Option<String> {
    let h = cell.matrix();
    let (lx, ly, lz) = (h[(0, 0)], h[(1, 1)], h[(2, 2)]);
    if h[(1, 0)] != 0.0 || h[(2, 0)] != 0.0 || h[(2, 1)] != 0.0 {
        return None;
    }
    if cell.is_orthorhombic() {
        return Some(format!(
            "ITEM: BOX BOUNDS pp pp pp\n0 {lx:e}\n0 {ly:e}\n0 {lz:e}\n"
        ));
    }
    let (xy, xz, yz) = (h[(0, 1)], h[(0, 2)], h[(1, 2)]);
    let xlo = 0f64.min(xy).min(xz).min(xy + xz);
    let xhi = lx + 0f64.max(xy).max(xz).max(xy + xz);
    let (ylo, yhi) = (0f64.min(yz), ly + 0f64.max(yz));
    Some(format!(
        "ITEM: BOX BOUNDS xy xz yz pp pp pp\n{xlo:e} {xhi:e} {xy:e}\n{ylo:e} {yhi:e} {xz:e}\n0 {lz:e} {yz:e}\n"
    ))
}

/// Write the grains as a LAMMPS `dump custom` (timestep 0).
pub fn write_grains(
    path: &Path,
    cell: &Cell,
    ids: &[u64],
    radius: &[f64],
    pos: &[Vector3<f64>],
    force: &[Vector3<f64>],
) -> std::io::Result<()> {
    let bounds = box_bounds(cell).ok_or_else(|| {
        std::io::Error::other("cell is not in LAMMPS form (a along x, b in the xy plane)")
    })?;
    let rmax = radius.iter().cloned().fold(0.0, f64::max);
    let mut s = format!(
        "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n{}\n{bounds}ITEM: ATOMS id type radius x y z fx fy fz\n",
        ids.len()
    );
    for i in 0..ids.len() {
        let t = if radius[i] == rmax { 1 } else { 2 };
        let (x, f) = (pos[i], force[i]);
        let _ = writeln!(
            s,
            "{} {t} {:e} {:e} {:e} {:e} {:e} {:e} {:e}",
            ids[i], radius[i], x.x, x.y, x.z, f.x, f.y, f.z
        );
    }
    write_atomic(path, s.as_bytes())
}

/// Write the contacts as a LAMMPS `dump local` (timestep 0).
pub fn write_contacts(path: &Path, cell: &Cell, contacts: &[DumpContact]) -> std::io::Result<()> {
    let bounds = box_bounds(cell).ok_or_else(|| {
        std::io::Error::other("cell is not in LAMMPS form (a along x, b in the xy plane)")
    })?;
    let mut s = format!(
        "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ENTRIES\n{}\n{bounds}ITEM: ENTRIES id1 id2 fx fy fz fn overlap\n",
        contacts.len()
    );
    for c in contacts {
        let _ = writeln!(
            s,
            "{} {} {:e} {:e} {:e} {:e} {:e}",
            c.id1, c.id2, c.force.x, c.force.y, c.force.z, c.f_n, c.overlap
        );
    }
    write_atomic(path, s.as_bytes())
}
