//! What a 2D preparation (`PrepareJob::dim == 2`) does differently: a gas of disks in a square 2D
//! cell, and the pressure scales of its time step and first compression. The pressure of a 2D
//! job is the mean in-plane stress (sigma_xx + sigma_yy) / 2, N/m, compression positive; the
//! stages run as in 3D with the cell scaled in x and y only (`state::scale`).

use super::state::skin;
use super::PrepareJob;
use crate::io::Packing;
use crate::plane::plane_cell;
use crate::system::System;
use anyhow::anyhow;
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use serde_json::{json, Map};

/// The largest radius of the job, m.
fn r_max(job: &PrepareJob) -> f64 {
    job.radii[0].max(job.radii[1])
}

/// A pressure of the job as the 3D pressure the time-step estimate is made for: a 2D pressure
/// (N/m) over half the larger radius, which overestimates the mean contact force of disks
/// (2 pi r p / (Z phi), Z = 4, phi = 0.84) by a factor 1.2, on the safe side; a 3D pressure as it is.
pub(super) fn pressure_for_step(job: &PrepareJob, p: f64) -> f64 {
    if job.dim == 2 {
        p / (0.5 * r_max(job))
    } else {
        p
    }
}

/// The inverse of [`pressure_for_step`]: a 3D step pressure in the job's units.
pub(super) fn from_step_pressure(job: &PrepareJob, p: f64) -> f64 {
    if job.dim == 2 {
        p * (0.5 * r_max(job))
    } else {
        p
    }
}

/// Mean overlap ratio delta / (r_i + r_j) expected at a 2D target pressure for disks of mean
/// radius `r`: mean contact force 2 pi r p / (Z phi) with Z = 4, phi = 0.84, Hertz with R* = r/2.
pub(super) fn target_overlap_ratio(job: &PrepareJob, r: f64) -> f64 {
    let f = 2.0 * std::f64::consts::PI * r * job.pressure / (4.0 * 0.84);
    let delta = (f / (4.0 / 3.0 * job.material.e_star() * (0.5 * r).sqrt())).powf(2.0 / 3.0);
    delta / (2.0 * r)
}

/// Stage 0 in 2D: disks at random non-overlapping positions in the z = 0 plane of a square cell
/// at area fraction phi_gas (random sequential addition on a bin grid).
pub(super) fn gas(job: &PrepareJob) -> anyhow::Result<System> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(job.seed);
    let radius: Vec<f64> = (0..job.n).map(|i| job.radii[i % 2]).collect();
    let area: f64 = radius.iter().map(|r| std::f64::consts::PI * r * r).sum();
    let l = (area / job.settings.phi_gas).sqrt();
    let rmax = r_max(job);
    let nb = ((l / (2.0 * rmax)).floor() as usize).max(1);
    let bin = |x: f64| ((x / l * nb as f64) as usize).min(nb - 1);
    let mut grid: Vec<Vec<usize>> = vec![Vec::new(); nb * nb];
    let cell = plane_cell([[l, 0.0], [0.0, l]], rmax)?;
    let mut pos: Vec<Vector3<f64>> = Vec::with_capacity(job.n);
    for (i, &ri) in radius.iter().enumerate() {
        let mut placed = false;
        for _ in 0..100_000 {
            let x = Vector3::new(rng.gen::<f64>() * l, rng.gen::<f64>() * l, 0.0);
            let b = [bin(x.x), bin(x.y)];
            let idx = |k: usize, d: usize| (b[k] + nb + d - 1) % nb;
            let free = (0..9).all(|k| {
                grid[idx(0, k / 3) * nb + idx(1, k % 3)]
                    .iter()
                    .all(|&j| cell.min_image(&(pos[j] - x)).norm() >= ri + radius[j])
            });
            if free {
                grid[b[0] * nb + b[1]].push(i);
                pos.push(x);
                placed = true;
                break;
            }
        }
        if !placed {
            return Err(anyhow!(
                "could not place disk {} of {} without overlap at phi_gas = {} (lower \
                 [prepare] phi_gas)",
                i + 1,
                job.n,
                job.settings.phi_gas
            ));
        }
    }
    let mut meta = Map::new();
    meta.insert("dim".into(), json!(2));
    let p = Packing {
        ids: (1..=job.n as u64).collect(),
        pos,
        radius,
        cell,
        meta,
    };
    Ok(System::from_packing(&p, &job.material, skin(job)))
}
