//! Crystal packings with known answers: a face-centred cubic crystal of equal spheres, slightly
//! compressed, whose moduli follow from a lattice sum over its twelve contact directions, and its
//! 2D counterpart, a triangular crystal of equal disks with six.

use crate::packing::Packing;
use crate::space::Cell;
use nalgebra::Vector3;

/// An FCC crystal of `cells^3` cubic unit cells (4 grains each) of spheres of radius `r`, with
/// nearest neighbours at 2 r (1 - `overlap_ratio`), so each of the 12 contacts has overlap
/// delta = 2 r `overlap_ratio`.
pub fn fcc(cells: usize, r: f64, overlap_ratio: f64) -> Packing {
    let a = 2.0 * r * (1.0 - overlap_ratio) * 2f64.sqrt();
    let basis = [
        [0.0, 0.0, 0.0],
        [0.5, 0.5, 0.0],
        [0.5, 0.0, 0.5],
        [0.0, 0.5, 0.5],
    ];
    let mut pos = Vec::new();
    for i in 0..cells {
        for j in 0..cells {
            for k in 0..cells {
                for b in &basis {
                    let s = Vector3::new(
                        i as f64 + b[0] + 0.25,
                        j as f64 + b[1] + 0.25,
                        k as f64 + b[2] + 0.25,
                    );
                    pos.push(s * a);
                }
            }
        }
    }
    let l = a * cells as f64;
    let n = pos.len();
    let mut meta = serde_json::Map::new();
    meta.insert(
        "generator".into(),
        format!("crossdem fcc cells={cells} r={r:e} overlap_ratio={overlap_ratio:e}").into(),
    );
    Packing {
        ids: (1..=n as u64).collect(),
        pos,
        radius: vec![r; n],
        cell: Cell::orthorhombic([l, l, l]).expect("positive edges"),
        meta,
    }
}

/// A 2D triangular crystal (`crate::plane`) of `nx` by `ny` disks of radius `r` (`ny` even, so
/// the rows close periodically), nearest neighbours at 2 r (1 - `overlap_ratio`): six contacts
/// per disk, at 0, 60 and 120 degrees.
pub fn triangular(nx: usize, ny: usize, r: f64, overlap_ratio: f64) -> Packing {
    assert!(
        ny.is_multiple_of(2),
        "a periodic triangular crystal needs an even number of rows"
    );
    let a = 2.0 * r * (1.0 - overlap_ratio);
    let row = a * 3f64.sqrt() / 2.0;
    let mut pos = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            let x = (i as f64 + 0.5 * (j % 2) as f64 + 0.25) * a;
            pos.push(Vector3::new(x, (j as f64 + 0.25) * row, 0.0));
        }
    }
    let n = pos.len();
    let mut meta = serde_json::Map::new();
    meta.insert("dim".into(), 2.into());
    meta.insert(
        "generator".into(),
        format!("crossdem triangular {nx}x{ny} r={r:e} overlap_ratio={overlap_ratio:e}").into(),
    );
    Packing {
        ids: (1..=n as u64).collect(),
        pos,
        radius: vec![r; n],
        cell: crate::plane::plane_cell([[nx as f64 * a, 0.0], [0.0, ny as f64 * row]], r)
            .expect("positive edges"),
        meta,
    }
}
