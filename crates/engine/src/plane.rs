//! Two dimensions with the 3D types: disks (spheres whose centres stay in the z = 0 plane) in a
//! cell whose third vector is (0, 0, `thickness`), thicker than two of the largest radii so no
//! image through z ever touches. The 2D cell is the upper-left 2x2 block of the cell matrix; the
//! frozen degrees of freedom (z, rotations about x and y) are held at zero by
//! [`crate::dynamics::plane::freeze`]. Lengths in m, 2D stress in N/m (force per length),
//! compression positive.

use crate::space::Cell;
use crate::EngineError;
use nalgebra::Matrix3;
use serde_json::{Map, Value};

/// The z extent of a 2D cell over the largest radius.
pub const THICKNESS_PER_RADIUS: f64 = 4.0;

/// The z extent of a 2D cell for grains of largest radius `r_max`, m.
pub fn thickness(r_max: f64) -> f64 {
    THICKNESS_PER_RADIUS * r_max
}

/// The dimension a packing's metadata declares: 2 for `"dim": 2`, 3 otherwise.
pub fn dim_of(meta: &Map<String, Value>) -> usize {
    match meta.get("dim").and_then(Value::as_u64) {
        Some(2) => 2,
        _ => 3,
    }
}

/// A 2D cell from its two in-plane vectors (rows, as the packing JSON's 2x2 `h` writes them),
/// with the z extent for grains of largest radius `r_max`.
pub fn plane_cell(h: [[f64; 2]; 2], r_max: f64) -> Result<Cell, EngineError> {
    Cell::from_vectors([
        [h[0][0], h[0][1], 0.0],
        [h[1][0], h[1][1], 0.0],
        [0.0, 0.0, thickness(r_max)],
    ])
}

/// The two in-plane cell vectors (rows).
pub fn plane_vectors(cell: &Cell) -> [[f64; 2]; 2] {
    let v = cell.vectors();
    [[v[0][0], v[0][1]], [v[1][0], v[1][1]]]
}

/// True when the cell is a 2D cell: its in-plane vectors have no z part and its third vector is
/// along z.
pub fn is_plane_cell(cell: &Cell) -> bool {
    let h = cell.matrix();
    h[(2, 0)] == 0.0 && h[(2, 1)] == 0.0 && h[(0, 2)] == 0.0 && h[(1, 2)] == 0.0
}

/// The area of a 2D cell, m^2.
pub fn area(cell: &Cell) -> f64 {
    let h = cell.matrix();
    h[(0, 0)] * h[(1, 1)] - h[(0, 1)] * h[(1, 0)]
}

/// Area fraction of disks of radii `radius` in a 2D cell.
pub fn disk_fraction(radius: &[f64], cell: &Cell) -> f64 {
    radius
        .iter()
        .map(|r| std::f64::consts::PI * r * r)
        .sum::<f64>()
        / area(cell)
}

/// The measure stress is divided by: the volume in 3D (Pa), the area in 2D (N/m).
pub fn cell_measure(cell: &Cell, dim: usize) -> f64 {
    if dim == 2 {
        area(cell)
    } else {
        cell.volume()
    }
}

/// A tensor with its z row and column set to zero (a strain or stress of the plane).
pub fn in_plane(m: &Matrix3<f64>) -> Matrix3<f64> {
    let mut out = *m;
    for k in 0..3 {
        out[(2, k)] = 0.0;
        out[(k, 2)] = 0.0;
    }
    out
}

/// The mean normal stress of a tensor in `dim` dimensions: tr / dim (Pa in 3D, N/m in 2D).
pub fn mean_normal(m: &Matrix3<f64>, dim: usize) -> f64 {
    if dim == 2 {
        (m[(0, 0)] + m[(1, 1)]) / 2.0
    } else {
        m.trace() / 3.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_plane_cell_keeps_its_vectors_and_area() {
        let h = [[2e-3, 0.0], [3e-4, 1.5e-3]];
        let c = plane_cell(h, 1e-4).unwrap();
        assert_eq!(plane_vectors(&c), h);
        assert!(is_plane_cell(&c));
        assert!((area(&c) - 3e-6).abs() < 1e-20);
        assert!((c.volume() - 3e-6 * 4e-4).abs() < 1e-22);
        let mut meta = Map::new();
        assert_eq!(dim_of(&meta), 3);
        meta.insert("dim".into(), 2.into());
        assert_eq!(dim_of(&meta), 2);
    }
}
