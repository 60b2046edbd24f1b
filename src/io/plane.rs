//! The 2D packing sidecar: `"dim": 2` with `"L": [Lx, Ly]` (a rectangle, corner at the origin) or
//! `"h": [[ax, ay], [bx, by]]` (the two in-plane cell vectors); the CSV's `z` column is 0. In
//! the engine the cell is a 3D cell whose third vector is (0, 0, 4 r_max) (`crate::plane`).
//! A sidecar without `"dim"`, or with `"dim": 3`, is the 3D format, unchanged.

use super::InputError;
use crate::plane::{is_plane_cell, plane_cell, plane_vectors};
use crate::space::Cell;
use nalgebra::Vector3;
use serde_json::{json, Map, Value};
use std::path::Path;

/// The dimension a sidecar declares (`"dim"`: 2 or 3, 3 when absent); other values are refused.
pub(crate) fn sidecar_dim(path: &Path, meta: &Map<String, Value>) -> Result<usize, InputError> {
    match meta.get("dim") {
        None => Ok(3),
        Some(v) => match v.as_u64() {
            Some(2) => Ok(2),
            Some(3) => Ok(3),
            _ => Err(InputError::field(
                path,
                "dim",
                format!("must be 2 or 3, got {v}"),
            )),
        },
    }
}

/// The cell of a 2D sidecar, for grains of largest radius `r_max`.
pub(crate) fn read_cell(
    path: &Path,
    meta: &Map<String, Value>,
    r_max: f64,
) -> Result<Cell, InputError> {
    let numbers = |key: &str, v: &Value| -> Result<[f64; 2], InputError> {
        let a = v.as_array().filter(|a| a.len() == 2).ok_or_else(|| {
            InputError::field(
                path,
                key,
                format!("a 2D sidecar (\"dim\": 2) needs two numbers here, got {v}"),
            )
        })?;
        let f = |x: &Value| {
            x.as_f64()
                .filter(|f| f.is_finite())
                .ok_or_else(|| InputError::field(path, key, format!("not a finite number: {x}")))
        };
        Ok([f(&a[0])?, f(&a[1])?])
    };
    match (meta.get("L"), meta.get("h")) {
        (Some(_), Some(_)) => Err(InputError::field(
            path,
            "L",
            "give either \"L\" or \"h\", not both",
        )),
        (None, None) => Err(InputError::field(
            path,
            "L",
            "missing: a 2D sidecar needs \"L\": [Lx, Ly] or \"h\": [[ax, ay], [bx, by]]",
        )),
        (Some(l), None) => {
            let l = numbers("L", l)?;
            if l.iter().any(|x| *x <= 0.0) {
                return Err(InputError::field(
                    path,
                    "L",
                    format!("cell lengths must be > 0, got {l:?}"),
                ));
            }
            plane_cell([[l[0], 0.0], [0.0, l[1]]], r_max)
                .map_err(|e| InputError::field(path, "L", e))
        }
        (None, Some(h)) => {
            let rows = h.as_array().filter(|a| a.len() == 2).ok_or_else(|| {
                InputError::field(
                    path,
                    "h",
                    "a 2D sidecar needs two cell vectors [[ax, ay], [bx, by]]",
                )
            })?;
            let v = [numbers("h", &rows[0])?, numbers("h", &rows[1])?];
            plane_cell(v, r_max).map_err(|e| InputError::field(path, "h", e))
        }
    }
}

/// Refuse a 2D packing with a grain off the plane, naming the CSV, the field and the grain.
pub(crate) fn check_plane(csv: &Path, ids: &[u64], pos: &[Vector3<f64>]) -> Result<(), InputError> {
    match ids.iter().zip(pos).find(|(_, x)| x.z != 0.0) {
        Some((id, x)) => Err(InputError::field(
            csv,
            "z",
            format!(
                "grain {id} has z = {:e}: a 2D packing (\"dim\": 2) has every z = 0",
                x.z
            ),
        )),
        None => Ok(()),
    }
}

/// The cell keys of a 2D sidecar: `L` for a rectangle, `h` (2x2) otherwise.
pub(crate) fn cell_json(cell: &Cell) -> (&'static str, Value) {
    let v = plane_vectors(cell);
    if v[0][1] == 0.0 && v[1][0] == 0.0 && is_plane_cell(cell) {
        ("L", json!([v[0][0], v[1][1]]))
    } else {
        ("h", json!(v))
    }
}
