//! Brute-force O(N^2) contact search over minimum images and the frictionless Hertz forces it
//! implies: an independent check of the cell list and its skin (exact in orthorhombic cells and
//! cells of small shear, see [`Cell::min_image`]).

use super::Cell;
use nalgebra::Vector3;

/// Touching pairs `(i, j, d)`, i < j, with the minimum-image separation d = x_j - x_i.
pub fn touching_pairs(
    pos: &[Vector3<f64>],
    radius: &[f64],
    cell: &Cell,
) -> Vec<(usize, usize, Vector3<f64>)> {
    let mut out = Vec::new();
    for i in 0..pos.len() {
        for j in i + 1..pos.len() {
            let d = cell.min_image(&(pos[j] - pos[i]));
            if d.norm() < radius[i] + radius[j] {
                out.push((i, j, d));
            }
        }
    }
    out
}

/// Net force on each grain, N, from the Hertz law F_n = (4/3) E* sqrt(R*) delta^(3/2) written
/// out here, over the pairs of [`touching_pairs`].
pub fn hertz_forces(
    pos: &[Vector3<f64>],
    radius: &[f64],
    cell: &Cell,
    e_star: f64,
) -> Vec<Vector3<f64>> {
    let mut f = vec![Vector3::zeros(); pos.len()];
    for (i, j, d) in touching_pairs(pos, radius, cell) {
        let dist = d.norm();
        let delta = radius[i] + radius[j] - dist;
        let r_star = radius[i] * radius[j] / (radius[i] + radius[j]);
        let fn_mag = 4.0 / 3.0 * e_star * r_star.sqrt() * delta.powf(1.5);
        let on_j = d * (fn_mag / dist);
        f[j] += on_j;
        f[i] -= on_j;
    }
    f
}
