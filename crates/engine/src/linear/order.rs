//! A fill-reducing ordering of the unknowns for the sparse Cholesky factor: geometric nested
//! dissection over the grains (George 1973; the geometric form of what METIS does on the graph).
//!
//! The grains with unknowns are split at the median of their coordinate along the widest extent
//! of the part; the grains of one side that touch the other (the side with fewer) form the
//! separator, which is numbered after both halves, each numbered the same way in turn, down to
//! parts of [`LEAF`] grains. The split is on the contact graph, so contacts across the periodic
//! boundary are cut like any other. A grain's unknowns stay together (translation, then rotation).
//!
//! For a 3D network this bounds the factor's fill by O(n^(4/3)) against the minimum-degree
//! ordering's larger fronts: at N = 10^5 frictionless the approximate-minimum-degree factor did
//! not fit in 12 GB (`docs/hard_cases.md`). The ordering changes only the rounding of the factor.

use super::assemble::{active, Contact, Dofs};
use crate::space::Cell;
use nalgebra::Vector3;

/// Parts this small (grains) are not split further.
pub const LEAF: usize = 64;

/// A permutation of the unknowns (`new -> old`) by nested dissection over the grains, from each
/// grain's position `pos` (any periodic image) and the contacts between grains with unknowns.
pub fn nested_dissection(pos: &[Vector3<f64>], cs: &[Contact], dofs: &Dofs) -> Vec<usize> {
    let n = pos.len();
    let has = |g: usize| dofs.trans[g].is_some() || dofs.rot[g].is_some();
    // adjacency in compressed rows over the grains
    let mut count = vec![0usize; n + 1];
    let edges: Vec<(usize, usize)> = cs
        .iter()
        .filter(|c| active(c, dofs) && c.i != c.j && has(c.i) && has(c.j))
        .map(|c| (c.i, c.j))
        .collect();
    for &(i, j) in &edges {
        count[i + 1] += 1;
        count[j + 1] += 1;
    }
    for g in 0..n {
        count[g + 1] += count[g];
    }
    let mut fill = count.clone();
    let mut adj = vec![0usize; count[n]];
    for &(i, j) in &edges {
        adj[fill[i]] = j;
        fill[i] += 1;
        adj[fill[j]] = i;
        fill[j] += 1;
    }
    let graph = Graph {
        start: &count,
        adj: &adj,
        pos,
    };
    let grains: Vec<usize> = (0..n).filter(|&g| has(g)).collect();
    let mut part = vec![u32::MAX; n];
    let mut order = Vec::with_capacity(grains.len());
    graph.dissect(grains, &mut part, &mut order);
    let mut perm = Vec::with_capacity(dofs.len);
    for g in order {
        for first in [dofs.trans[g], dofs.rot[g]].into_iter().flatten() {
            perm.extend(first..first + 3);
        }
    }
    perm
}

struct Graph<'a> {
    start: &'a [usize],
    adj: &'a [usize],
    pos: &'a [Vector3<f64>],
}

impl Graph<'_> {
    fn neighbors(&self, g: usize) -> &[usize] {
        &self.adj[self.start[g]..self.start[g + 1]]
    }

    /// Append the grains of `set` to `order`, each part's halves first and its separator after
    /// them. `part[g]` marks which side of the current split a grain is on.
    fn dissect(&self, set: Vec<usize>, part: &mut [u32], order: &mut Vec<usize>) {
        enum Work {
            Split(Vec<usize>),
            Emit(Vec<usize>),
        }
        let mut work = vec![Work::Split(set)];
        let mut next = 0;
        while let Some(w) = work.pop() {
            match w {
                Work::Emit(s) => order.extend(s),
                Work::Split(s) if s.len() <= LEAF => order.extend(s),
                Work::Split(s) => {
                    let (a, b, sep) = self.split(s, part, &mut next);
                    work.push(Work::Emit(sep));
                    work.push(Work::Split(b));
                    work.push(Work::Split(a));
                }
            }
        }
    }

    /// Split `set` at the median of its widest coordinate; returns the two halves and the
    /// separator (the grains of the smaller boundary).
    fn split(
        &self,
        mut set: Vec<usize>,
        part: &mut [u32],
        next: &mut u32,
    ) -> (Vec<usize>, Vec<usize>, Vec<usize>) {
        let extent = |k: usize| {
            let (lo, hi) = set.iter().fold((f64::MAX, f64::MIN), |(lo, hi), &g| {
                (lo.min(self.pos[g][k]), hi.max(self.pos[g][k]))
            });
            hi - lo
        };
        let axis = (0..3)
            .max_by(|&a, &b| extent(a).total_cmp(&extent(b)))
            .expect("three axes");
        let mid = set.len() / 2;
        set.select_nth_unstable_by(mid, |&a, &b| {
            self.pos[a][axis]
                .total_cmp(&self.pos[b][axis])
                .then(a.cmp(&b))
        });
        let (la, lb) = (*next + 1, *next + 2);
        *next += 2;
        for (k, &g) in set.iter().enumerate() {
            part[g] = if k < mid { la } else { lb };
        }
        let touches = |g: usize, other: u32| self.neighbors(g).iter().any(|&h| part[h] == other);
        let bound_a: Vec<usize> = set[..mid]
            .iter()
            .copied()
            .filter(|&g| touches(g, lb))
            .collect();
        let bound_b: Vec<usize> = set[mid..]
            .iter()
            .copied()
            .filter(|&g| touches(g, la))
            .collect();
        let sep = if bound_a.len() <= bound_b.len() {
            bound_a
        } else {
            bound_b
        };
        *next += 1;
        for &g in &sep {
            part[g] = *next;
        }
        let (mut a, mut b) = (Vec::with_capacity(mid), Vec::with_capacity(set.len() - mid));
        for &g in &set {
            if part[g] == la {
                a.push(g);
            } else if part[g] == lb {
                b.push(g);
            }
        }
        (a, b, sep)
    }
}

/// Each grain's position for [`nested_dissection`]: wrapped into the cell, in fractional
/// coordinates scaled by the cell's perpendicular widths (so extents compare across axes and a
/// median split is a plane parallel to two cell vectors).
pub fn layout(cell: &Cell, pos: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
    let w = cell.perpendicular_widths();
    pos.iter()
        .map(|x| {
            let s = cell.to_frac(x);
            Vector3::from_fn(|k, _| (s[k] - s[k].floor()) * w[k])
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lattice::fcc;
    use crate::linear::assemble::{contacts, number_dofs};
    use crate::material::Material;
    use crate::physics::{Hertz, HertzMindlin};
    use crate::system::{Contacts, System};

    /// Whether `set` is split by removing `sep`: no contact joins a grain of `a` to one of `b`.
    fn separated(cs: &[Contact], a: &[usize], b: &[usize]) -> bool {
        let (mut ia, mut ib) = (vec![false; 4096], vec![false; 4096]);
        a.iter().for_each(|&g| ia[g] = true);
        b.iter().for_each(|&g| ib[g] = true);
        cs.iter()
            .all(|c| !((ia[c.i] && ib[c.j]) || (ib[c.i] && ia[c.j])))
    }

    #[test]
    fn dissection_orders_every_unknown_once_and_its_separator_splits_the_network() {
        // an FCC crystal of 4^3 cells (256 grains, 12 contacts each, across the periodic boundary
        // too): two halves that no contact joins, the separator between them
        let p = fcc(4, 1e-4, 1e-3);
        let m = Material::default();
        let mut sys = System::from_packing(&p, &m, 1e-5);
        for frictional in [false, true] {
            let (cs, dofs) = if frictional {
                let mut c = Contacts::new(HertzMindlin::from_material(&m, 1.0, 0.3));
                sys.compute_forces(&mut c, 0.0, false);
                let cs = contacts(&sys, &c);
                (cs.clone(), number_dofs(sys.len(), &cs, true))
            } else {
                let mut c = Contacts::new(Hertz::from_material(&m));
                sys.compute_forces(&mut c, 0.0, false);
                let cs = contacts(&sys, &c);
                (cs.clone(), number_dofs(sys.len(), &cs, false))
            };
            assert_eq!(cs.len(), 6 * 256);
            let layout = layout(&sys.cell, &sys.pos);
            let perm = nested_dissection(&layout, &cs, &dofs);
            let mut seen = perm.clone();
            seen.sort();
            assert_eq!(seen, (0..dofs.len).collect::<Vec<_>>());
            // the top-level split by hand
            let graph_grains: Vec<usize> = (0..256).filter(|&g| dofs.trans[g].is_some()).collect();
            assert_eq!(graph_grains.len(), 255, "one grain pinned");
            let mut count = vec![0usize; 257];
            for c in &cs {
                count[c.i + 1] += 1;
                count[c.j + 1] += 1;
            }
            for g in 0..256 {
                count[g + 1] += count[g];
            }
            let mut fill = count.clone();
            let mut adj = vec![0; count[256]];
            for c in &cs {
                adj[fill[c.i]] = c.j;
                fill[c.i] += 1;
                adj[fill[c.j]] = c.i;
                fill[c.j] += 1;
            }
            let graph = Graph {
                start: &count,
                adj: &adj,
                pos: &layout,
            };
            let grains: Vec<usize> = (0..256).collect();
            let (a, b, sep) = graph.split(grains, &mut vec![u32::MAX; 256], &mut 0);
            assert_eq!(a.len() + b.len() + sep.len(), 256);
            assert!(
                !a.is_empty() && !b.is_empty() && sep.len() < 128,
                "{}",
                sep.len()
            );
            assert!(separated(&cs, &a, &b));
        }
    }
}
