//! Plain packing data: spheres in a periodic cell and the metadata that travels with them. The
//! engine reads and writes no files; the formats live in the harness's `io`.

use crate::space::Cell;
use nalgebra::Vector3;
use serde_json::{Map, Value};

/// Spheres in a periodic cell, with the sidecar's metadata.
#[derive(Debug, Clone, PartialEq)]
pub struct Packing {
    /// Positive, unique ids.
    pub ids: Vec<u64>,
    /// Centres, m (not necessarily wrapped into the cell).
    pub pos: Vec<Vector3<f64>>,
    /// Radii, m, all > 0.
    pub radius: Vec<f64>,
    /// The periodic cell.
    pub cell: Cell,
    /// Sidecar keys other than `L` and `h`.
    pub meta: Map<String, Value>,
}

impl Packing {
    /// The same grains listed in `order` (a permutation of the indices).
    pub fn reordered(&self, order: &[usize]) -> Packing {
        Packing {
            ids: order.iter().map(|&i| self.ids[i]).collect(),
            pos: order.iter().map(|&i| self.pos[i]).collect(),
            radius: order.iter().map(|&i| self.radius[i]).collect(),
            cell: self.cell,
            meta: self.meta.clone(),
        }
    }

    /// Number of grains.
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    /// True when there are no grains.
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }

    /// The dimension: 2 when the sidecar says `"dim": 2` (disks' centres in the x-y plane of a
    /// [`crate::plane`] cell), 3 otherwise.
    pub fn dim(&self) -> usize {
        crate::plane::dim_of(&self.meta)
    }

    /// Solid volume fraction (in 2D the area fraction of the disks, sum pi r^2 / A).
    pub fn phi(&self) -> f64 {
        if self.dim() == 2 {
            return crate::plane::disk_fraction(&self.radius, &self.cell);
        }
        let vs: f64 = self
            .radius
            .iter()
            .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3))
            .sum();
        vs / self.cell.volume()
    }

    /// Largest radius.
    pub fn max_radius(&self) -> f64 {
        self.radius.iter().cloned().fold(0.0, f64::max)
    }
}
