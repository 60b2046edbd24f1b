//! Stage 0 of a preparation: the gas.

use super::state::skin;
use super::PrepareJob;
use crate::io::Packing;
use crate::space::Cell;
use crate::system::System;
use anyhow::anyhow;
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use serde_json::Map;

/// Stage 0: random non-overlapping positions (random sequential addition on a bin grid).
pub(super) fn gas(job: &PrepareJob) -> anyhow::Result<System> {
    if job.dim == 2 {
        return super::plane::gas(job);
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(job.seed);
    let radius: Vec<f64> = (0..job.n).map(|i| job.radii[i % 2]).collect();
    let vs: f64 = radius
        .iter()
        .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3))
        .sum();
    let l = (vs / job.settings.phi_gas).cbrt();
    let rmax = job.radii[0].max(job.radii[1]);
    let nb = ((l / (2.0 * rmax)).floor() as usize).max(1);
    let bin = |x: f64| ((x / l * nb as f64) as usize).min(nb - 1);
    let mut grid: Vec<Vec<usize>> = vec![Vec::new(); nb * nb * nb];
    let cell = Cell::orthorhombic([l, l, l])?;
    let mut pos: Vec<Vector3<f64>> = Vec::with_capacity(job.n);
    for (i, &ri) in radius.iter().enumerate() {
        let mut placed = false;
        for _ in 0..100_000 {
            let x = Vector3::new(rng.gen::<f64>(), rng.gen::<f64>(), rng.gen::<f64>()) * l;
            let b = [bin(x.x), bin(x.y), bin(x.z)];
            let mut free = true;
            'scan: for dx in 0..3 {
                for dy in 0..3 {
                    for dz in 0..3 {
                        let idx = |k: usize, d: usize| (b[k] + nb + d - 1) % nb;
                        let g = (idx(0, dx) * nb + idx(1, dy)) * nb + idx(2, dz);
                        for &j in &grid[g] {
                            let d = cell.min_image(&(pos[j] - x));
                            if d.norm() < ri + radius[j] {
                                free = false;
                                break 'scan;
                            }
                        }
                    }
                }
            }
            if free {
                grid[(b[0] * nb + b[1]) * nb + b[2]].push(i);
                pos.push(x);
                placed = true;
                break;
            }
        }
        if !placed {
            return Err(anyhow!(
                "could not place grain {} of {} without overlap at phi_gas = {} (lower \
                 [prepare] phi_gas)",
                i + 1,
                job.n,
                job.settings.phi_gas
            ));
        }
    }
    let p = Packing {
        ids: (1..=job.n as u64).collect(),
        pos,
        radius,
        cell,
        meta: Map::new(),
    };
    Ok(System::from_packing(&p, &job.material, skin(job)))
}
