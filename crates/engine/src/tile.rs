//! Periodic replicas of a packing: the cell repeated `nx x ny x nz` times. Every grain of a replica
//! touches the replicas of the grains it touched, with the same overlaps, so a static (jammed)
//! packing tiles into a static packing of the same stress, volume fraction and contact number
//! (its contact network is as jammed as the original's). A quick way to a large scene from a small
//! prepared one (e.g. `crossdem convert P.csv --tile 2,2,2`); it is not a new random packing: its
//! structure repeats with the original cell's period.

use crate::packing::Packing;
use crate::space::Cell;
use crate::EngineError;
use nalgebra::{Matrix3, Vector3};
use serde_json::json;

impl Packing {
    /// The packing repeated `n[a]` times along cell vector a (each at least 1). Replica (a, b, c)
    /// is the original shifted by a h_0 + b h_1 + c h_2, listed replica after replica (x fastest),
    /// its ids offset by the replica's index times the largest original id. The metadata is kept,
    /// with `tiled_from` (the original grain count) and `tiles` added.
    pub fn tiled(&self, n: [usize; 3]) -> Result<Packing, EngineError> {
        if n.contains(&0) {
            return Err(EngineError::Cell(format!(
                "tiles must be at least 1 along every cell vector, got {n:?}"
            )));
        }
        let h = self.cell.matrix();
        let big = h * Matrix3::from_diagonal(&Vector3::new(n[0] as f64, n[1] as f64, n[2] as f64));
        let cell = Cell::from_matrix(big)?;
        let id_step = self.ids.iter().copied().max().unwrap_or(0);
        let copies = n[0] * n[1] * n[2];
        let mut out = Packing {
            ids: Vec::with_capacity(copies * self.len()),
            pos: Vec::with_capacity(copies * self.len()),
            radius: Vec::with_capacity(copies * self.len()),
            cell,
            meta: self.meta.clone(),
        };
        let mut k = 0u64;
        for c in 0..n[2] {
            for b in 0..n[1] {
                for a in 0..n[0] {
                    let shift = self.cell.image_shift(&[a as i32, b as i32, c as i32]);
                    out.ids.extend(self.ids.iter().map(|id| id + k * id_step));
                    out.pos.extend(self.pos.iter().map(|x| x + shift));
                    out.radius.extend_from_slice(&self.radius);
                    k += 1;
                }
            }
        }
        out.meta.insert("tiled_from".into(), json!(self.len()));
        out.meta.insert("tiles".into(), json!(n));
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use crate::material::Material;
    use crate::packing::Packing;
    use crate::physics::Hertz;
    use crate::space::Cell;
    use crate::system::{Contacts, System};
    use nalgebra::{Matrix3, Vector3};

    /// An FCC crystal of 2^3 unit cells (32 grains, 12 contacts each), its grains moved off the
    /// lattice by a few percent of the overlap and its radii varied, in a sheared cell: forces and
    /// stress differ from grain to grain, some contacts cross the periodic boundary.
    fn small() -> Packing {
        let (r, ratio) = (1e-4, 1e-2);
        let mut p = crate::lattice::fcc(2, r, ratio);
        for (k, (x, rad)) in p.pos.iter_mut().zip(p.radius.iter_mut()).enumerate() {
            let w = |a: f64| (a * k as f64).sin() * 0.3 * ratio * r;
            *x += Vector3::new(w(1.3), w(2.9), w(4.1));
            *rad *= 1.0 + 0.2 * ratio * (0.7 * k as f64).cos();
        }
        let shear = Matrix3::new(1.0, 0.02, 0.0, 0.0, 1.0, 0.01, 0.0, 0.0, 1.0);
        p.pos.iter_mut().for_each(|x| *x = shear * *x);
        p.cell = Cell::from_matrix(shear * p.cell.matrix()).unwrap();
        p.ids.iter_mut().for_each(|id| *id = 2 * *id + 1);
        p
    }

    /// Stress, contact count and each grain's force, with forces evaluated once.
    fn state(p: &Packing) -> (Matrix3<f64>, usize, Vec<Vector3<f64>>) {
        let m = Material::default();
        let mut sys = System::from_packing(p, &m, 0.1 * p.max_radius());
        let mut c = Contacts::new(Hertz::from_material(&m));
        sys.compute_forces(&mut c, 0.0, false);
        let pairs = crate::measure::contact_pairs(&sys, &c).len();
        (crate::measure::stress_tensor(&sys, &c), pairs, sys.force)
    }

    #[test]
    fn replicas_have_the_originals_stress_and_forces() {
        let p = small();
        let (s0, z0, f0) = state(&p);
        assert!(
            z0 >= 6 * p.len() - 20,
            "the scene is a contact network: {z0}"
        );
        let t = p.tiled([2, 1, 3]).unwrap();
        assert_eq!(t.len(), 6 * p.len());
        assert!((t.cell.volume() / p.cell.volume() - 6.0).abs() < 1e-12);
        assert!((t.phi() - p.phi()).abs() < 1e-12 * p.phi());
        let mut ids = t.ids.clone();
        ids.sort();
        ids.dedup();
        assert_eq!(ids.len(), t.len(), "ids are unique");
        let (s, z, f) = state(&t);
        assert_eq!(z, 6 * z0);
        let scale = s0.abs().max();
        assert!((s - s0).abs().max() < 1e-9 * scale, "{s} vs {s0}");
        let fs = f0.iter().map(|x| x.norm()).fold(0.0, f64::max);
        for (k, x) in f.iter().enumerate() {
            assert!((x - f0[k % p.len()]).norm() < 1e-9 * fs, "grain {k}");
        }
        assert_eq!(t.meta["tiles"], serde_json::json!([2, 1, 3]));
    }

    #[test]
    fn zero_tiles_are_refused() {
        assert!(small().tiled([1, 0, 1]).is_err());
    }
}
