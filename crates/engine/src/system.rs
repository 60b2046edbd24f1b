//! The simulated state (grains in a periodic cell) and the one generic pair loop.
//!
//! Forces are computed per pair in parallel, stored per pair, then gathered per grain in the fixed
//! order of the neighbor list's adjacency, so the result is bitwise the same on any thread count.

use crate::material::Material;
use crate::packing::Packing;
use crate::physics::{ContactLaw, Geometry};
use crate::space::{Cell, NeighborList};
use crate::EngineError;
use nalgebra::{Matrix3, Vector3};
pub use pairs::PairGeometry;
use rayon::prelude::*;

mod pairs;

/// Grains in a periodic cell with their kinematics. Angular quantities are only touched by
/// frictional laws.
#[derive(Debug, Clone)]
pub struct System {
    /// Periodic cell.
    pub cell: Cell,
    /// Grain ids from the packing.
    pub ids: Vec<u64>,
    /// Radii, m.
    pub radius: Vec<f64>,
    /// Masses, kg.
    pub mass: Vec<f64>,
    /// Moments of inertia 2/5 m r^2, kg m^2.
    pub inertia: Vec<f64>,
    /// Centres, m.
    pub pos: Vec<Vector3<f64>>,
    /// Velocities, m/s.
    pub vel: Vec<Vector3<f64>>,
    /// Angular velocities, rad/s.
    pub omega: Vec<Vector3<f64>>,
    /// Net contact force per grain, N.
    pub force: Vec<Vector3<f64>>,
    /// Net contact torque per grain, N m.
    pub torque: Vec<Vector3<f64>>,
    /// Verlet list.
    pub nl: NeighborList,
    /// 3, or 2 for disks in the x-y plane (`crate::plane`; z and the spins about x, y frozen).
    pub dim: usize,
}

/// A contact law with its per-pair history and the last per-pair forces.
#[derive(Debug, Clone)]
pub struct Contacts<L: ContactLaw> {
    /// The law.
    pub law: L,
    /// History per neighbor-list pair.
    pub hist: Vec<L::History>,
    /// Force on grain i per pair (zero when not touching) of a frictionless law (empty for a
    /// frictional one: read [`Contacts::pair_force`]).
    pub normal_pair_force: Vec<Vector3<f64>>,
    /// Per pair of a frictional law, the unit normal n from i to j (zero when not touching; empty
    /// for a frictionless law; between [`System::affine_strain`] and the next force evaluation,
    /// the affine displacement of the pair's contact points).
    pub pair_normal: Vec<Vector3<f64>>,
    /// Per pair of a frictional law, the normal force f_n, N (zero when not touching; empty for
    /// a frictionless law): with the stored tangential force F_t the force on i is F_t - n f_n.
    pub pair_normal_force: Vec<f64>,
    /// Per pair, half the overlap: each grain's lever arm is its radius less this (empty for a
    /// frictionless law).
    pub pair_half_overlap: Vec<f64>,
    /// Contacts that slid in the last force evaluation.
    pub slid: usize,
    /// Whether the frictionless pair loop also sums the virial into [`Contacts::virial`] (box
    /// FIRE turns it on; off, the loop does no more than the forces).
    pub sum_virial: bool,
    /// With a frictionless law and `sum_virial`, the virial -sum f . d over the touching pairs of
    /// the last force evaluation (f the force on i, d = x_j - x_i), N m, summed by the pair loop;
    /// `None` otherwise.
    pub virial: Option<f64>,
}

/// A touching pair of the last force evaluation, with its geometry computed once: the list
/// index, the grains, the branch vector d = x_j - x_i (nearest image), |d|, the overlap
/// delta = r_i + r_j - |d| > 0 and R* = r_i r_j / (r_i + r_j).
#[derive(Debug, Clone, Copy)]
pub struct Touch {
    /// Index of the pair in the neighbor list (and in the per-pair arrays of [`Contacts`]).
    pub k: usize,
    /// First grain.
    pub i: usize,
    /// Second grain.
    pub j: usize,
    /// Branch vector from i to j, m.
    pub d: Vector3<f64>,
    /// |d|, m.
    pub dist: f64,
    /// Overlap, m.
    pub delta: f64,
    /// Effective radius, m.
    pub r_star: f64,
}

impl Touch {
    /// Unit normal from i to j.
    #[inline(always)]
    pub fn normal(&self) -> Vector3<f64> {
        self.d / self.dist
    }

    /// The law's view of the pair.
    #[inline(always)]
    pub fn geometry(&self) -> Geometry {
        Geometry {
            n: self.normal(),
            delta: self.delta,
            r_star: self.r_star,
        }
    }
}

impl<L: ContactLaw> Contacts<L> {
    /// A law with empty history.
    pub fn new(law: L) -> Self {
        Contacts {
            law,
            hist: Vec::new(),
            normal_pair_force: Vec::new(),
            pair_normal: Vec::new(),
            pair_normal_force: Vec::new(),
            pair_half_overlap: Vec::new(),
            slid: 0,
            sum_virial: false,
            virial: None,
        }
    }

    /// Pairs of the last force evaluation (the neighbor list's).
    pub fn pair_count(&self) -> usize {
        self.hist.len()
    }

    /// Force on grain i of pair `k` in the last force evaluation (zero when not touching): for a
    /// frictional law F_t - n f_n, recomputed from the stored tangential force with the pair
    /// loop's arithmetic, so the same bits the gather sums.
    #[inline(always)]
    pub fn pair_force(&self, k: usize) -> Vector3<f64> {
        if L::FRICTIONAL {
            self.law.stored_tangential(&self.hist[k])
                - self.pair_normal[k] * self.pair_normal_force[k]
        } else {
            self.normal_pair_force[k]
        }
    }

    /// [`Contacts::pair_force`] of every pair, in list order.
    pub fn pair_forces(&self) -> impl Iterator<Item = Vector3<f64>> + '_ {
        (0..self.pair_count()).map(|k| self.pair_force(k))
    }
}

impl System {
    /// A resting system from a packing, with a neighbor skin in metres.
    pub fn from_packing(p: &Packing, material: &Material, skin: f64) -> System {
        let n = p.len();
        let mass: Vec<f64> = p
            .radius
            .iter()
            .map(|r| material.density * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3))
            .collect();
        let inertia = mass
            .iter()
            .zip(&p.radius)
            .map(|(m, r)| 0.4 * m * r * r)
            .collect();
        let pos: Vec<Vector3<f64>> = p.pos.iter().map(|x| p.cell.wrap(x)).collect();
        let nl = NeighborList::build(&pos, &p.radius, &p.cell, skin);
        System {
            cell: p.cell,
            ids: p.ids.clone(),
            radius: p.radius.clone(),
            mass,
            inertia,
            pos,
            vel: vec![Vector3::zeros(); n],
            omega: vec![Vector3::zeros(); n],
            force: vec![Vector3::zeros(); n],
            torque: vec![Vector3::zeros(); n],
            nl,
            dim: p.dim(),
        }
    }

    /// Number of grains.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// True when there are no grains.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// The current state as a packing (positions wrapped into the cell), with metadata.
    pub fn to_packing(&self, mut meta: serde_json::Map<String, serde_json::Value>) -> Packing {
        if self.dim == 2 {
            meta.insert("dim".into(), 2.into());
        }
        Packing {
            ids: self.ids.clone(),
            pos: self.pos.iter().map(|x| self.cell.wrap(x)).collect(),
            radius: self.radius.clone(),
            cell: self.cell,
            meta,
        }
    }

    /// Separation vector of a list pair, `x_j + h n - x_i`.
    #[inline(always)]
    pub fn separation(&self, k: usize) -> Vector3<f64> {
        let p = &self.nl.pairs[k];
        let h = self.cell.matrix();
        self.pos[p.j() as usize] + h * image(p.image()) - self.pos[p.i as usize]
    }

    /// The geometry of list pair `k` (meaningful when it touches: `delta` > 0).
    #[inline(always)]
    pub fn touch(&self, k: usize) -> Touch {
        let p = &self.nl.pairs[k];
        let (i, j) = (p.i as usize, p.j() as usize);
        let d = self.separation(k);
        let dist = d.norm();
        let (ri, rj) = (self.radius[i], self.radius[j]);
        Touch {
            k,
            i,
            j,
            d,
            dist,
            delta: ri + rj - dist,
            r_star: ri * rj / (ri + rj),
        }
    }

    /// The pairs that carried a force in the last force evaluation of `c`, in list order: the one
    /// reader of contact geometry for measurements, surveys, the linear solver and the emitters.
    pub fn touching<'a, L: ContactLaw>(
        &'a self,
        c: &'a Contacts<L>,
    ) -> impl Iterator<Item = Touch> + 'a {
        (0..c.pair_count())
            .filter(|&k| c.pair_force(k).norm_squared() > 0.0)
            .map(move |k| self.touch(k))
    }

    /// Rebuild the neighbor list if needed, carrying each touching pair's history across.
    pub fn refresh_neighbors<L: ContactLaw>(&mut self, contacts: &mut Contacts<L>) {
        if !self.nl.needs_rebuild(&self.pos, &self.cell)
            && contacts.hist.len() == self.nl.pairs.len()
        {
            return;
        }
        let cell = self.cell;
        self.pos.par_iter_mut().for_each(|x| *x = cell.wrap(x));
        // The per-pair results start from zero on the new list (the next force evaluation writes
        // them): free them first, so the old and the new list's storage do not add up.
        contacts.normal_pair_force = Vec::new();
        contacts.pair_normal = Vec::new();
        contacts.pair_normal_force = Vec::new();
        contacts.pair_half_overlap = Vec::new();
        let carry = L::FRICTIONAL && contacts.hist.len() == self.nl.pairs.len();
        if !carry {
            contacts.hist = Vec::new();
        }
        let old_pairs = std::mem::take(&mut self.nl.pairs);
        self.nl.rebuild(&self.pos, &self.radius, &self.cell);
        let np = self.nl.pairs.len();
        contacts.hist = if carry {
            // both lists are ordered by i: look each new pair up among the old pairs of its i
            let old_hist = &contacts.hist;
            self.nl
                .pairs
                .par_iter()
                .map(|p| {
                    let from = old_pairs.partition_point(|q| q.i < p.i);
                    old_pairs[from..]
                        .iter()
                        .take_while(|q| q.i == p.i)
                        .position(|q| q.j() == p.j())
                        .map(|k| old_hist[from + k])
                        .unwrap_or_default()
                })
                .collect()
        } else {
            vec![L::History::default(); np]
        };
        drop(old_pairs);
        if L::FRICTIONAL {
            contacts.pair_normal = vec![Vector3::zeros(); np];
            contacts.pair_normal_force = vec![0.0; np];
            contacts.pair_half_overlap = vec![0.0; np];
        } else {
            contacts.normal_pair_force = vec![Vector3::zeros(); np];
        }
    }

    /// Evaluate contact forces (and torques for a frictional law). With `advance`, tangential
    /// history moves by the relative contact-point velocity times `dt`; without it, history is
    /// only read (a force evaluation that changes nothing).
    pub fn compute_forces<L: ContactLaw>(
        &mut self,
        contacts: &mut Contacts<L>,
        dt: f64,
        advance: bool,
    ) {
        self.refresh_neighbors(contacts);
        let at = PairGeometry::new(self);
        (contacts.slid, contacts.virial) = if L::FRICTIONAL {
            let slid = pairs::frictional(&at, contacts, (&self.vel, &self.omega), dt, advance);
            (slid, None)
        } else if contacts.sum_virial {
            (0, Some(pairs::frictionless::<L, true>(&at, contacts)))
        } else {
            pairs::frictionless::<L, false>(&at, contacts);
            (0, None)
        };
        let nl = &self.nl;
        pairs::gather(
            contacts,
            nl,
            &self.radius,
            &mut self.force,
            &mut self.torque,
        );
    }

    /// Apply an affine strain (compression positive): grains and cell follow F = I - eps, no spin.
    /// With a frictional law every touching contact's tangential spring is loaded with the affine
    /// tangential displacement of its contact points, as if the strain were applied slowly at
    /// constant rate (the reference codes need many steps with affine velocities for this).
    pub fn affine_strain<L: ContactLaw>(
        &mut self,
        contacts: &mut Contacts<L>,
        eps: &Matrix3<f64>,
    ) -> Result<(), EngineError> {
        let f = Cell::deformation_gradient(eps);
        self.refresh_neighbors(contacts);
        if L::FRICTIONAL {
            // relative displacement of the contact points: du = (F - I) d = -eps d, kept in
            // `pair_normal` (rewritten by the next force evaluation) rather than in a vector of its
            // own
            for k in 0..self.nl.pairs.len() {
                contacts.pair_normal[k] = -(eps * self.separation(k));
            }
            self.pos.iter_mut().for_each(|x| *x = f * *x);
            self.cell.deform(&f)?;
            let h = *self.cell.matrix();
            let (pos, radius, law) = (&self.pos, &self.radius, &contacts.law);
            let seps = &contacts.pair_normal;
            for (k, p) in self.nl.pairs.iter().enumerate() {
                let (i, j) = (p.i as usize, p.j() as usize);
                let d = pos[j] + h * image(p.image()) - pos[i];
                let dist = d.norm();
                let delta = radius[i] + radius[j] - dist;
                if delta <= 0.0 {
                    contacts.hist[k] = L::History::default();
                    continue;
                }
                let r_star = radius[i] * radius[j] / (radius[i] + radius[j]);
                let geo = Geometry {
                    n: d / dist,
                    delta,
                    r_star,
                };
                let f_n = law.normal_force(delta, r_star);
                law.tangential(&mut contacts.hist[k], &geo, &seps[k], 0.0, f_n);
            }
        } else {
            self.pos.iter_mut().for_each(|x| *x = f * *x);
            self.cell.deform(&f)?;
        }
        Ok(())
    }
}

#[inline(always)]
fn image(n: [i8; 3]) -> Vector3<f64> {
    Vector3::new(n[0] as f64, n[1] as f64, n[2] as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::{Hertz, HertzMindlin};

    const R: [f64; 3] = [1.05e-4, 0.95e-4, 1e-4];

    /// Grains at `pos` (radii `R`) in a cubic cell of side 1 mm, at rest.
    fn system(pos: &[Vector3<f64>]) -> System {
        let n = pos.len();
        let p = Packing {
            ids: (1..=n as u64).collect(),
            pos: pos.to_vec(),
            radius: R[..n].to_vec(),
            cell: Cell::orthorhombic([1e-3; 3]).unwrap(),
            meta: Default::default(),
        };
        System::from_packing(&p, &Material::default(), 1e-5)
    }

    fn mindlin() -> HertzMindlin {
        HertzMindlin::from_material(&Material::default(), 1.0, 0.3)
    }

    #[test]
    fn a_pair_across_the_periodic_boundary_feels_the_hertz_force_equal_and_opposite() {
        // grain 2 sits left of grain 1 through the x boundary, overlap delta
        let delta = 2e-7;
        let a = Vector3::new(5e-5, 5e-4, 5e-4);
        let b = a - Vector3::new(R[0] + R[1] - delta, 0.0, 0.0) + Vector3::new(1e-3, 0.0, 0.0);
        let mut sys = system(&[a, b]);
        let e_star = Material::default().e_star();
        let mut c = Contacts::new(Hertz { e_star });
        sys.compute_forces(&mut c, 0.0, false);
        let r_star = R[0] * R[1] / (R[0] + R[1]);
        let f_n = 4.0 / 3.0 * e_star * r_star.sqrt() * delta.powf(1.5);
        // separation vectors only carry rounding of the positions: relative 1e-9 of the overlap
        let want = Vector3::new(f_n, 0.0, 0.0);
        assert!(
            (sys.force[0] - want).norm() < 1e-8 * f_n,
            "{}",
            sys.force[0]
        );
        assert_eq!(sys.force[1], -sys.force[0]);
    }

    #[test]
    fn a_sliding_step_gives_mindlin_force_and_torques_from_the_contact_point() {
        let delta = 2e-7;
        let a = Vector3::new(4e-4, 5e-4, 5e-4);
        let b = a + Vector3::new(R[0] + R[1] - delta, 0.0, 0.0);
        let mut sys = system(&[a, b]);
        let law = mindlin();
        let mut c = Contacts::new(law);
        sys.compute_forces(&mut c, 0.0, false);
        // grain 2 moves along y at v for one increment dt: the spring takes k_t v dt
        let (v, dt) = (1e-3, 1e-9);
        sys.vel[1] = Vector3::new(0.0, v, 0.0);
        sys.compute_forces(&mut c, dt, true);
        let r_star = R[0] * R[1] / (R[0] + R[1]);
        let k_t = law.tangential.kt_coef * (r_star * delta).sqrt();
        let ft = k_t * v * dt;
        assert!(
            (sys.force[0].y / ft - 1.0).abs() < 1e-12,
            "{}",
            sys.force[0]
        );
        assert_eq!(sys.force[1], -sys.force[0]);
        // each grain's torque is its lever (r - delta/2) times n x F_t: along +z (n = x, F_t = y)
        for (g, r) in [(0, R[0]), (1, R[1])] {
            let want = Vector3::new(0.0, 0.0, (r - 0.5 * delta) * ft);
            assert!((sys.torque[g] - want).norm() < 1e-12 * want.norm(), "{g}");
        }
        assert_eq!(c.slid, 0);
    }

    #[test]
    fn tangential_history_survives_a_neighbour_list_rebuild() {
        let delta = 2e-7;
        let a = Vector3::new(4e-4, 5e-4, 5e-4);
        let b = a + Vector3::new(R[0] + R[1] - delta, 0.0, 0.0);
        let far = Vector3::new(1e-4, 1e-4, 1e-4);
        let mut sys = system(&[a, b, far]);
        let mut c = Contacts::new(mindlin());
        sys.compute_forces(&mut c, 0.0, false);
        sys.vel[1] = Vector3::new(0.0, 1e-3, 0.0);
        sys.compute_forces(&mut c, 1e-9, true);
        let loaded = sys.force[0];
        assert!(loaded.y > 0.0);
        // moving the far grain by more than the skin forces a rebuild; the pair keeps its spring
        let builds = sys.nl.builds;
        sys.pos[2].x += 2e-5;
        sys.compute_forces(&mut c, 0.0, false);
        assert_eq!(sys.nl.builds, builds + 1);
        // the spring is carried bit for bit; the normal force sees the positions wrapped anew
        assert_eq!(sys.force[0].y, loaded.y);
        assert!((sys.force[0] - loaded).norm() < 1e-12 * loaded.norm());
    }
}
