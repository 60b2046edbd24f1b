//! Neighbor search: a cell list in fractional coordinates feeding a Verlet list with a skin.
//!
//! Each pair stores the integer image of its second grain, so `d = x_j + h n - x_i` is right for any
//! sheared cell and survives cell deformation between builds. A build is O(N) (counting sort into
//! bins, 27 neighbor bins per grain) and parallel over grains, with the pair order fixed by the
//! grain order, so the list does not depend on the number of threads.

use super::Cell;
use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;

/// One candidate pair: grains `i < j`, with `j` seen through the integer image `image`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Pair {
    /// First grain.
    pub i: u32,
    /// `j << 5 | s`: the second grain (`j > i`, below 2^27) and its image's index
    /// `s = (n_x + 1) + 3 (n_y + 1) + 9 (n_z + 1)` (8 bytes a pair rather than 12).
    j_image: u32,
}

impl Pair {
    /// Bits of `j_image` holding the image index.
    const IMAGE_BITS: u32 = 5;

    /// Grains a list can hold: `j` must fit above the image bits.
    pub const MAX_GRAINS: usize = 1 << (32 - Self::IMAGE_BITS);

    /// The pair of grains `i < j` (`j` below [`Pair::MAX_GRAINS`], which the list build checks
    /// once) with `j` seen through `image` (each entry -1, 0 or 1).
    #[inline(always)]
    pub fn new(i: u32, j: u32, image: [i8; 3]) -> Pair {
        debug_assert!((j as usize) < Self::MAX_GRAINS);
        let s = image
            .iter()
            .rev()
            .fold(0u32, |s, &a| 3 * s + (a + 1) as u32);
        Pair {
            i,
            j_image: j << Self::IMAGE_BITS | s,
        }
    }

    /// Second grain (`j > i`).
    #[inline(always)]
    pub fn j(&self) -> u32 {
        self.j_image >> Self::IMAGE_BITS
    }

    /// Index `(n_x + 1) + 3 (n_y + 1) + 9 (n_z + 1)` of the image, in 0..27.
    #[inline(always)]
    pub fn image_index(&self) -> usize {
        (self.j_image & ((1 << Self::IMAGE_BITS) - 1)) as usize
    }

    /// Image n of `j`: the separation is `x_j + h n - x_i` (each entry -1, 0 or 1 at a build,
    /// since positions are wrapped into the cell then).
    #[inline(always)]
    pub fn image(&self) -> [i8; 3] {
        let s = self.image_index();
        [s % 3, s / 3 % 3, s / 9].map(|a| a as i8 - 1)
    }
}

/// A Verlet list with the per-grain adjacency needed to gather pair forces in a fixed order.
#[derive(Debug, Clone)]
pub struct NeighborList {
    /// Candidate pairs, ordered by `i` then by bin scan order.
    pub pairs: Vec<Pair>,
    /// Skin added to the contact distance r_i + r_j, m.
    pub skin: f64,
    /// Pairs `first[k]..first[k + 1]` are those whose `i` is grain k (the list is ordered by `i`).
    pub first: Vec<u32>,
    /// For grain k, `adjacency[offsets[k]..offsets[k + 1]]` are the pairs whose `j` is k, in
    /// increasing order: all of them come before the pairs whose `i` is k, so these then
    /// `first[k]..first[k + 1]` are grain k's pairs in increasing pair order.
    pub offsets: Vec<u32>,
    /// See `offsets`.
    pub adjacency: Vec<u32>,
    ref_pos: Vec<Vector3<f64>>,
    ref_h: Matrix3<f64>,
    /// The skin changed since the build: the next test rebuilds.
    stale: bool,
    /// Number of builds so far.
    pub builds: u64,
}

impl NeighborList {
    /// Build a list for wrapped positions `pos` (fractional coordinates in [0, 1)).
    pub fn build(pos: &[Vector3<f64>], radius: &[f64], cell: &Cell, skin: f64) -> NeighborList {
        let mut nl = NeighborList {
            pairs: Vec::new(),
            skin,
            first: Vec::new(),
            offsets: Vec::new(),
            adjacency: Vec::new(),
            ref_pos: Vec::new(),
            ref_h: *cell.matrix(),
            stale: false,
            builds: 0,
        };
        nl.rebuild(pos, radius, cell);
        nl
    }

    /// True when some pair may have come within contact since the last build: twice the largest
    /// grain displacement plus the largest change of an image shift exceeds the skin.
    pub fn needs_rebuild(&self, pos: &[Vector3<f64>], cell: &Cell) -> bool {
        if self.stale {
            return true;
        }
        let max_d2 = pos
            .par_iter()
            .zip(self.ref_pos.par_iter())
            .map(|(a, b)| (a - b).norm_squared())
            .reduce(|| 0.0, f64::max);
        let dh = (cell.matrix() - self.ref_h).norm() * 3f64.sqrt();
        2.0 * max_d2.sqrt() + dh > self.skin
    }

    /// Change the skin (m); the next [`NeighborList::needs_rebuild`] asks for a build with it
    /// (a list built with a smaller skin misses pairs the larger one allows for).
    pub fn set_skin(&mut self, skin: f64) {
        self.skin = skin;
        self.stale = true;
    }

    /// Rebuild from wrapped positions.
    pub fn rebuild(&mut self, pos: &[Vector3<f64>], radius: &[f64], cell: &Cell) {
        let n = pos.len();
        assert!(
            n <= Pair::MAX_GRAINS,
            "{n} grains: a neighbor list holds at most {}",
            Pair::MAX_GRAINS
        );
        // the old lookups are not needed for the new list: free them before it is built
        self.first = Vec::new();
        self.offsets = Vec::new();
        self.adjacency = Vec::new();
        let rmax = radius.iter().cloned().fold(0.0, f64::max);
        let cutoff = 2.0 * rmax + self.skin;
        let widths = cell.perpendicular_widths();
        let nb: [usize; 3] =
            std::array::from_fn(|k| ((widths[k] / cutoff).floor() as usize).clamp(1, 1024));
        let frac: Vec<Vector3<f64>> = pos.par_iter().map(|x| cell.to_frac(x)).collect();
        let bin_of = |s: &Vector3<f64>| -> [u32; 3] {
            std::array::from_fn(|k| {
                ((s[k] * nb[k] as f64).floor() as i64).clamp(0, nb[k] as i64 - 1) as u32
            })
        };
        let flat = |b: [usize; 3]| (b[2] * nb[1] + b[1]) * nb[0] + b[0];
        let nbins = nb[0] * nb[1] * nb[2];
        let bins: Vec<[u32; 3]> = frac.iter().map(bin_of).collect();
        drop(frac);
        let flat_of = |b: &[u32; 3]| flat([b[0] as usize, b[1] as usize, b[2] as usize]);
        let mut start = vec![0u32; nbins + 1];
        for b in &bins {
            start[flat_of(b) + 1] += 1;
        }
        for k in 0..nbins {
            start[k + 1] += start[k];
        }
        let mut fill = start.clone();
        let mut members = vec![0u32; n];
        for (i, b) in bins.iter().enumerate() {
            let f = flat_of(b);
            members[fill[f] as usize] = i as u32;
            fill[f] += 1;
        }
        let h = *cell.matrix();
        let skin = self.skin;
        let scan = |i: usize, out: &mut Vec<Pair>| {
            let bi = bins[i];
            for dz in -1i32..=1 {
                for dy in -1i32..=1 {
                    for dx in -1i32..=1 {
                        let off = [dx, dy, dz];
                        let mut b = [0usize; 3];
                        let mut image = [0i8; 3];
                        for k in 0..3 {
                            let raw = bi[k] as i32 + off[k];
                            let m = nb[k] as i32;
                            image[k] = raw.div_euclid(m) as i8;
                            b[k] = raw.rem_euclid(m) as usize;
                        }
                        let f = flat(b);
                        let shift =
                            h * Vector3::new(image[0] as f64, image[1] as f64, image[2] as f64);
                        for &j in &members[start[f] as usize..start[f + 1] as usize] {
                            if j as usize <= i {
                                continue;
                            }
                            let d = pos[j as usize] + shift - pos[i];
                            let reach = radius[i] + radius[j as usize] + skin;
                            if d.norm_squared() < reach * reach {
                                out.push(Pair::new(i as u32, j, image));
                            }
                        }
                    }
                }
            }
        };
        // Grains in fixed chunks, each chunk's pairs in grain order: the list does not depend on
        // the thread count, and there is one allocation per chunk rather than per grain.
        const CHUNK: usize = 512;
        let per_chunk: Vec<Vec<Pair>> = (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .map(|c| {
                let mut out = Vec::with_capacity(CHUNK * 8);
                for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
                    scan(i, &mut out);
                }
                out
            })
            .collect();
        self.pairs = per_chunk.concat();
        self.build_adjacency(n);
        self.ref_pos.clear();
        self.ref_pos.extend_from_slice(pos);
        self.ref_h = h;
        self.stale = false;
        self.builds += 1;
    }

    fn build_adjacency(&mut self, n: usize) {
        let mut first = vec![0u32; n + 1];
        let mut count = vec![0u32; n + 1];
        for p in &self.pairs {
            first[p.i as usize + 1] += 1;
            count[p.j() as usize + 1] += 1;
        }
        for k in 0..n {
            first[k + 1] += first[k];
            count[k + 1] += count[k];
        }
        let mut fill = count.clone();
        let mut adj = vec![0u32; self.pairs.len()];
        for (k, p) in self.pairs.iter().enumerate() {
            adj[fill[p.j() as usize] as usize] = k as u32;
            fill[p.j() as usize] += 1;
        }
        self.first = first;
        self.offsets = count;
        self.adjacency = adj;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// Every pair closer than r_i + r_j + skin, found by brute force over the 27 images.
    fn brute(pos: &[Vector3<f64>], r: &[f64], cell: &Cell, skin: f64) -> Vec<(u32, u32, [i8; 3])> {
        let mut v = Vec::new();
        for i in 0..pos.len() {
            for j in i + 1..pos.len() {
                for a in -1..=1 {
                    for b in -1..=1 {
                        for c in -1..=1 {
                            let im = [a, b, c];
                            let d = pos[j] + cell.image_shift(&im) - pos[i];
                            if d.norm() < r[i] + r[j] + skin {
                                v.push((i as u32, j as u32, [a as i8, b as i8, c as i8]));
                            }
                        }
                    }
                }
            }
        }
        v.sort();
        v
    }

    #[test]
    fn matches_brute_force_in_a_sheared_cell_of_any_bin_count() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for l in [4.5, 7.0, 12.0] {
            let cell = Cell::from_vectors([[l, 0.0, 0.0], [0.4, l, 0.0], [-0.3, 0.2, l]]).unwrap();
            let n = (l * l * l * 0.8) as usize;
            let r: Vec<f64> = (0..n).map(|_| rng.gen_range(0.4..0.6)).collect();
            let pos: Vec<Vector3<f64>> = (0..n)
                .map(|_| cell.to_cart(&Vector3::new(rng.gen(), rng.gen(), rng.gen())))
                .collect();
            let nl = NeighborList::build(&pos, &r, &cell, 0.1);
            let mut got: Vec<_> = nl.pairs.iter().map(|p| (p.i, p.j(), p.image())).collect();
            got.sort();
            assert_eq!(got, brute(&pos, &r, &cell, 0.1), "L = {l}");
            // each grain's pairs: those where it is j (adjacency), then those where it is i
            for g in 0..n {
                let as_j = &nl.adjacency[nl.offsets[g] as usize..nl.offsets[g + 1] as usize];
                let mut mine: Vec<u32> = as_j.to_vec();
                mine.extend(nl.first[g]..nl.first[g + 1]);
                let want: Vec<u32> = (0..nl.pairs.len() as u32)
                    .filter(|&k| {
                        let p = nl.pairs[k as usize];
                        p.i as usize == g || p.j() as usize == g
                    })
                    .collect();
                assert_eq!(mine, want, "grain {g}");
                assert!(as_j.iter().all(|&k| nl.pairs[k as usize].j() as usize == g));
            }
        }
    }

    #[test]
    fn a_new_skin_rebuilds_the_list_at_the_next_test_and_the_build_uses_it() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let cell =
            Cell::from_vectors([[6.0, 0.0, 0.0], [0.3, 6.0, 0.0], [0.0, -0.2, 6.0]]).unwrap();
        let r: Vec<f64> = (0..150).map(|_| rng.gen_range(0.4..0.6)).collect();
        let pos: Vec<Vector3<f64>> = (0..150)
            .map(|_| cell.to_cart(&Vector3::new(rng.gen(), rng.gen(), rng.gen())))
            .collect();
        let mut nl = NeighborList::build(&pos, &r, &cell, 0.1);
        assert!(!nl.needs_rebuild(&pos, &cell));
        // nothing moved, yet a wider skin must rebuild: the list lacks the pairs it allows for
        nl.set_skin(0.4);
        assert!(nl.needs_rebuild(&pos, &cell));
        nl.rebuild(&pos, &r, &cell);
        assert!(!nl.needs_rebuild(&pos, &cell));
        let mut got: Vec<_> = nl.pairs.iter().map(|p| (p.i, p.j(), p.image())).collect();
        got.sort();
        let want = brute(&pos, &r, &cell, 0.4);
        assert!(want.len() > brute(&pos, &r, &cell, 0.1).len());
        assert_eq!(got, want);
    }
}
