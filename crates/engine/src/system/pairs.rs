//! The pair loop and the ordered gather of [`super::System::compute_forces`].
//!
//! Both run over fixed chunks (a plain loop inside each parallel work item), and the image shift
//! `h n` of a pair is looked up among the 27 computed once per force evaluation: the same bits as
//! computing `h n` per pair, without the matrix product per pair. Each pair's force depends on that
//! pair only and each grain sums its pairs in adjacency order, so the result is the same on any
//! number of threads.

use super::{image, Contacts, System};
use crate::physics::{ContactLaw, Geometry};
use crate::space::{NeighborList, Pair};
use nalgebra::Vector3;
use rayon::prelude::*;

/// Pairs per parallel work item of the pair loop.
const PAIR_CHUNK: usize = 1024;
/// Grains per parallel work item of the gather.
const GRAIN_CHUNK: usize = 256;

/// A list pair closer than contact: its grains, `d = x_j + h n - x_i`, |d|^2 and the radii.
pub(super) struct Near {
    pub i: usize,
    pub j: usize,
    pub d: Vector3<f64>,
    pub dist2: f64,
    pub ri: f64,
    pub rj: f64,
}

/// What the pair loop reads to find a pair's separation: positions, radii, the pairs, and the
/// 27 image shifts `h n` (n in {-1, 0, 1}^3, the images a build gives), each computed exactly as
/// `h * n` for a pair would be. Sums over pairs ([`crate::measure::stress_tensor`], the pressure
/// of [`crate::dynamics::box_fire`]) read separations through it too: the bits of
/// [`System::separation`] without its matrix product per pair.
pub struct PairGeometry<'a> {
    pos: &'a [Vector3<f64>],
    radius: &'a [f64],
    pairs: &'a [Pair],
    shifts: [Vector3<f64>; 27],
}

impl<'a> PairGeometry<'a> {
    /// The geometry of `sys` as it is now (positions, cell, list).
    pub fn new(sys: &'a System) -> Self {
        let h = *sys.cell.matrix();
        let shifts = std::array::from_fn(|s| {
            let n = [s % 3, s / 3 % 3, s / 9].map(|a| a as i8 - 1);
            h * image(n)
        });
        PairGeometry {
            pos: &sys.pos,
            radius: &sys.radius,
            pairs: &sys.nl.pairs,
            shifts,
        }
    }

    /// The separation `x_j + h n - x_i` of a list pair.
    #[inline(always)]
    pub(super) fn separation(&self, p: &Pair) -> Vector3<f64> {
        self.pos[p.j() as usize] + self.shifts[p.image_index()] - self.pos[p.i as usize]
    }

    /// The separation `x_j + h n - x_i` of list pair `k`: [`System::separation`]'s bits.
    #[inline(always)]
    pub fn separation_of(&self, k: usize) -> Vector3<f64> {
        self.separation(&self.pairs[k])
    }

    /// Pair `k` when it touches (|d| < r_i + r_j).
    #[inline(always)]
    pub(super) fn touching(&self, k: usize) -> Option<Near> {
        let p = &self.pairs[k];
        let (i, j) = (p.i as usize, p.j() as usize);
        let d = self.separation(p);
        let (ri, rj) = (self.radius[i], self.radius[j]);
        let dist2 = d.norm_squared();
        (dist2 < (ri + rj) * (ri + rj)).then_some(Near {
            i,
            j,
            d,
            dist2,
            ri,
            rj,
        })
    }
}

/// The frictional pair loop: per pair the unit normal n, the normal force f_n and the half overlap
/// (zero for pairs apart, whose history is cleared), the force on i being the stored tangential
/// force F_t less n f_n (see [`Contacts::pair_force`]); with `advance` the tangential springs move by the
/// relative contact-point velocity times `dt`. Returns how many contacts slid.
pub(super) fn frictional<L: ContactLaw>(
    at: &PairGeometry<'_>,
    c: &mut Contacts<L>,
    (vel, omega): (&[Vector3<f64>], &[Vector3<f64>]),
    dt: f64,
    advance: bool,
) -> usize {
    let law = &c.law;
    c.hist
        .par_chunks_mut(PAIR_CHUNK)
        .zip(c.pair_normal.par_chunks_mut(PAIR_CHUNK))
        .zip(c.pair_normal_force.par_chunks_mut(PAIR_CHUNK))
        .zip(c.pair_half_overlap.par_chunks_mut(PAIR_CHUNK))
        .enumerate()
        .map(|(chunk, (((hist, normal), fnr), hd))| {
            let mut slid = 0;
            for m in 0..hist.len() {
                let Some(g) = at.touching(chunk * PAIR_CHUNK + m) else {
                    hist[m] = L::History::default();
                    normal[m] = Vector3::zeros();
                    fnr[m] = 0.0;
                    hd[m] = 0.0;
                    continue;
                };
                let (i, j, ri, rj) = (g.i, g.j, g.ri, g.rj);
                let dist = g.dist2.sqrt();
                let n = g.d / dist;
                let delta = ri + rj - dist;
                let r_star = ri * rj / (ri + rj);
                let f_n = law.normal_force(delta, r_star);
                let geo = Geometry { n, delta, r_star };
                let half = law.lever_offset(delta);
                let (li, lj) = (ri - half, rj - half);
                if advance {
                    let v_rel = vel[j] - vel[i] - (omega[i] * li + omega[j] * lj).cross(&n);
                    let twist = 0.5 * (omega[i] + omega[j]).dot(&n) * dt;
                    // the returned force is the stored one, which the gather reads back
                    let (_, s) = law.tangential(&mut hist[m], &geo, &(v_rel * dt), twist, f_n);
                    slid += s as usize;
                }
                normal[m] = n;
                fnr[m] = f_n;
                hd[m] = half;
            }
            slid
        })
        .sum()
}

/// The frictionless pair loop: per pair the normal force on i (zero for pairs apart). With
/// `VIRIAL` it returns the virial -sum f . d over the touching pairs, summed per work item and the
/// items in order (the same bits on any thread count); without, 0 (and does no more work).
pub(super) fn frictionless<L: ContactLaw, const VIRIAL: bool>(
    at: &PairGeometry<'_>,
    c: &mut Contacts<L>,
) -> f64 {
    let law = &c.law;
    let chunks = c.normal_pair_force.par_chunks_mut(PAIR_CHUNK).enumerate();
    if !VIRIAL {
        chunks.for_each(|(chunk, f)| {
            frictionless_chunk::<L, false>(at, law, chunk, f);
        });
        return 0.0;
    }
    let parts: Vec<f64> = chunks
        .map(|(chunk, f)| frictionless_chunk::<L, true>(at, law, chunk, f))
        .collect();
    parts.iter().sum()
}

/// One work item of [`frictionless`]: the forces of pairs `chunk * PAIR_CHUNK ..` into `f`, and
/// with `VIRIAL` their virial.
#[inline(always)]
fn frictionless_chunk<L: ContactLaw, const VIRIAL: bool>(
    at: &PairGeometry<'_>,
    law: &L,
    chunk: usize,
    f: &mut [Vector3<f64>],
) -> f64 {
    let mut virial = 0.0;
    for (m, f) in f.iter_mut().enumerate() {
        *f = match at.touching(chunk * PAIR_CHUNK + m) {
            Some(g) => {
                let dist = g.dist2.sqrt();
                let delta = g.ri + g.rj - dist;
                let r_star = g.ri * g.rj / (g.ri + g.rj);
                let force = g.d * (-law.normal_force(delta, r_star) / dist);
                if VIRIAL {
                    virial -= force.dot(&g.d);
                }
                force
            }
            None => Vector3::zeros(),
        };
    }
    virial
}

/// Sum per-pair forces (and, for a frictional law, torques: each grain's lever is its radius
/// less the half overlap) into grains in increasing pair order: the pairs where the grain is `j`
/// (subtracted), then those where it is `i` (added). A frictional pair's force F_t - n f_n and
/// arm n x F_t are recomputed here from the stored F_t, n and f_n with the pair loop's arithmetic.
pub(super) fn gather<L: ContactLaw>(
    c: &Contacts<L>,
    nl: &NeighborList,
    radius: &[f64],
    force: &mut [Vector3<f64>],
    torque: &mut [Vector3<f64>],
) {
    let (first, offsets, adj) = (&nl.first, &nl.offsets, &nl.adjacency);
    let as_j = |g: usize| &adj[offsets[g] as usize..offsets[g + 1] as usize];
    let as_i = |g: usize| first[g] as usize..first[g + 1] as usize;
    if L::FRICTIONAL {
        let (law, hist, normal) = (&c.law, &c.hist, &c.pair_normal);
        let (fnr, half) = (&c.pair_normal_force, &c.pair_half_overlap);
        // the force on i and n x F_t of pair k
        let force_arm = |k: usize| {
            let (ft, n) = (law.stored_tangential(&hist[k]), normal[k]);
            (ft - n * fnr[k], n.cross(&ft))
        };
        force
            .par_chunks_mut(GRAIN_CHUNK)
            .zip(torque.par_chunks_mut(GRAIN_CHUNK))
            .enumerate()
            .for_each(|(chunk, (f, t))| {
                for m in 0..f.len() {
                    let g = chunk * GRAIN_CHUNK + m;
                    let (mut sf, mut st) = (Vector3::zeros(), Vector3::zeros());
                    let r = radius[g];
                    for &k in as_j(g) {
                        let k = k as usize;
                        let (pf, arm) = force_arm(k);
                        sf -= pf;
                        st += arm * (r - half[k]);
                    }
                    for k in as_i(g) {
                        let (pf, arm) = force_arm(k);
                        sf += pf;
                        st += arm * (r - half[k]);
                    }
                    f[m] = sf;
                    t[m] = st;
                }
            });
    } else {
        let pf = &c.normal_pair_force;
        force
            .par_chunks_mut(GRAIN_CHUNK)
            .enumerate()
            .for_each(|(chunk, f)| {
                for (m, out) in f.iter_mut().enumerate() {
                    let g = chunk * GRAIN_CHUNK + m;
                    let mut sf = Vector3::zeros();
                    for &k in as_j(g) {
                        sf -= pf[k as usize];
                    }
                    for k in as_i(g) {
                        sf += pf[k];
                    }
                    *out = sf;
                }
            });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::Material;
    use crate::packing::Packing;
    use crate::physics::HertzMindlin;
    use crate::space::Cell;
    use rand::{Rng, SeedableRng};

    /// 600 grains of radius 0.5 at random in a sheared cell (many overlapping, many pairs across
    /// each face), with random velocities and spins.
    fn sheared() -> System {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let cell =
            Cell::from_vectors([[7.0, 0.0, 0.0], [0.9, 7.0, 0.0], [-0.6, 0.4, 7.0]]).unwrap();
        let n = 600;
        let p = Packing {
            ids: (1..=n as u64).collect(),
            pos: (0..n)
                .map(|_| cell.to_cart(&Vector3::new(rng.gen(), rng.gen(), rng.gen())))
                .collect(),
            radius: (0..n).map(|_| rng.gen_range(0.45..0.55)).collect(),
            cell,
            meta: Default::default(),
        };
        let mut sys = System::from_packing(&p, &Material::default(), 0.1);
        for g in 0..n {
            sys.vel[g] = Vector3::from_fn(|_, _| rng.gen_range(-1.0..1.0));
            sys.omega[g] = Vector3::from_fn(|_, _| rng.gen_range(-1.0..1.0));
        }
        sys
    }

    #[test]
    fn the_looked_up_image_shift_gives_the_bits_of_the_matrix_product() {
        let sys = sheared();
        let at = PairGeometry::new(&sys);
        let across = sys.nl.pairs.iter().filter(|p| p.image() != [0; 3]).count();
        assert!(across > 100 && sys.nl.pairs.len() > PAIR_CHUNK, "{across}");
        for (k, p) in sys.nl.pairs.iter().enumerate() {
            assert_eq!(at.separation(p), sys.separation(k), "pair {k}");
        }
    }

    #[test]
    fn chunked_forces_and_torques_are_the_sums_over_each_grains_pairs_on_any_thread_count() {
        let law = HertzMindlin::from_material(&Material::default(), 1.0, 0.3);
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let mut sys = sheared();
                let mut c = Contacts::new(law);
                sys.compute_forces(&mut c, 1e-3, true);
                sys.compute_forces(&mut c, 1e-3, true);
                (sys, c)
            })
        };
        let (sys, c) = run(1);
        let (sys2, c2) = run(3);
        assert_eq!((&sys.force, &sys.torque), (&sys2.force, &sys2.torque));
        assert_eq!(c.hist, c2.hist);
        // each grain's force is the sum of its pairs' forces, each pair's torque n x F_t times the
        // lever r - delta / 2 (an independent sum over the pair list, to rounding)
        let mut want = vec![(Vector3::zeros(), Vector3::zeros()); sys.len()];
        let mut touching = 0;
        for t in sys.touching(&c) {
            touching += 1;
            let (f, ft) = (c.pair_force(t.k), c.hist[t.k]);
            let n = t.normal();
            want[t.i].0 += f;
            want[t.j].0 -= f;
            want[t.i].1 += n.cross(&ft) * (sys.radius[t.i] - 0.5 * t.delta);
            want[t.j].1 += n.cross(&ft) * (sys.radius[t.j] - 0.5 * t.delta);
        }
        assert!(touching > 500, "{touching}");
        let scale = c.pair_forces().map(|f| f.norm()).fold(0.0, f64::max);
        for (g, (f, t)) in want.iter().enumerate() {
            assert!((sys.force[g] - f).norm() <= 1e-12 * scale, "grain {g}");
            assert!((sys.torque[g] - t).norm() <= 1e-12 * scale, "grain {g}");
        }
    }
}
