//! Block-Jacobi preconditioned conjugate gradients for the six right-hand sides at once.
//!
//! The Hessian is stored once as a symmetric matrix of 3 x 3 blocks in compressed rows (each
//! block summed once from every contact's share); each iteration does one product with an n x 6
//! block of vectors (block rows in parallel, each row summed in column order, so the result does
//! not depend on the thread count). The preconditioner inverts the 3 x 3 diagonal block of every
//! translation and rotation unknown triple. With friction the contact network is far from
//! isostatic and well conditioned, so CG needs a few hundred iterations where a sparse Cholesky
//! factor of the 6N unknowns fills in heavily.

use crate::EngineError;
use faer::sparse::Triplet;
use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;

/// A symmetric sparse matrix in compressed rows of 3 x 3 blocks (both triangles stored, each
/// block once: the contributions of every contact to a block are summed when it is built).
struct BlockCsr {
    /// Where each block row starts in `col` and `val`.
    start: Vec<usize>,
    /// Block column of each stored block, ascending within a block row.
    col: Vec<u32>,
    /// The block's entries, row-major.
    val: Vec<[f64; 9]>,
}

impl BlockCsr {
    /// The full matrix of `n` unknowns (a multiple of three) from its lower triangle; duplicate
    /// entries are summed in triplet order.
    fn from_lower(n: usize, lower: &[Triplet<usize, usize, f64>]) -> BlockCsr {
        let nb = n / 3;
        let mut cols: Vec<Vec<u32>> = vec![Vec::new(); nb];
        let mut last = (usize::MAX, usize::MAX);
        for t in lower {
            let key = (t.row / 3, t.col / 3);
            if key != last {
                cols[key.0].push(key.1 as u32);
                cols[key.1].push(key.0 as u32);
                last = key;
            }
        }
        let mut start = Vec::with_capacity(nb + 1);
        start.push(0);
        let mut col = Vec::new();
        for row in &mut cols {
            row.sort_unstable();
            row.dedup();
            col.extend_from_slice(row);
            start.push(col.len());
            *row = Vec::new();
        }
        let mut val = vec![[0.0; 9]; col.len()];
        let at = |br: usize, bc: usize| -> usize {
            let row = &col[start[br]..start[br + 1]];
            start[br]
                + row
                    .binary_search(&(bc as u32))
                    .expect("block in the pattern")
        };
        for t in lower {
            let (br, bc) = (t.row / 3, t.col / 3);
            let (a, b) = (t.row % 3, t.col % 3);
            val[at(br, bc)][3 * a + b] += t.val;
            if t.row != t.col {
                val[at(bc, br)][3 * b + a] += t.val;
            }
        }
        BlockCsr { start, col, val }
    }

    /// y = A x for six vectors stored row-major (`x[6 i + k]` is entry i of vector k); each
    /// row is summed over its blocks in column order, whatever the thread count.
    fn apply(&self, x: &[f64], y: &mut [f64]) {
        y.par_chunks_mut(18).enumerate().for_each(|(br, out)| {
            let mut s = [[0.0; 6]; 3];
            for p in self.start[br]..self.start[br + 1] {
                let c = self.col[p] as usize;
                let (v, xs) = (&self.val[p], &x[18 * c..18 * c + 18]);
                for (a, sa) in s.iter_mut().enumerate() {
                    for b in 0..3 {
                        let w = v[3 * a + b];
                        for k in 0..6 {
                            sa[k] += w * xs[6 * b + k];
                        }
                    }
                }
            }
            for (a, sa) in s.iter().enumerate() {
                out[6 * a..6 * a + 6].copy_from_slice(sa);
            }
        });
    }

    /// The diagonal 3 x 3 block of block row `br` (zero where none is stored).
    fn diagonal(&self, br: usize) -> Matrix3<f64> {
        let row = &self.col[self.start[br]..self.start[br + 1]];
        match row.binary_search(&(br as u32)) {
            Ok(p) => Matrix3::from_row_slice(&self.val[self.start[br] + p]),
            Err(_) => Matrix3::zeros(),
        }
    }
}

/// Per column k of six, the dot product of `a` and `b` (fixed summation order).
fn dots(a: &[f64], b: &[f64]) -> [f64; 6] {
    let partial: Vec<[f64; 6]> = a
        .par_chunks(6 * 1024)
        .zip(b.par_chunks(6 * 1024))
        .map(|(x, y)| {
            let mut s = [0.0; 6];
            for (u, v) in x.chunks(6).zip(y.chunks(6)) {
                for k in 0..6 {
                    s[k] += u[k] * v[k];
                }
            }
            s
        })
        .collect();
    partial.iter().fold([0.0; 6], |mut acc, s| {
        for k in 0..6 {
            acc[k] += s[k];
        }
        acc
    })
}

/// Iterations without the worst residual halving after which the solve is stopped as stalled.
const STALL_ITERATIONS: usize = 2000;

/// The outcome of a PCG solve.
pub struct PcgSolution {
    /// Unknowns per right-hand side.
    pub q: [Vec<f64>; 6],
    /// Iterations taken (the slowest right-hand side).
    pub iterations: usize,
}

/// Solve A q_k = b_k for six right-hand sides to relative residual `tol` (|b_k - A q_k| no more
/// than tol times `scale[k]`), starting from zero. The unknowns come in triples (a grain's
/// translation or rotation), so `n` is a multiple of three.
pub fn solve(
    n: usize,
    lower: &[Triplet<usize, usize, f64>],
    rhs: &[Vec<f64>],
    scale: &[f64],
    tol: f64,
    max_iter: usize,
) -> Result<PcgSolution, EngineError> {
    let a = BlockCsr::from_lower(n, lower);
    let inv: Vec<Matrix3<f64>> = (0..n / 3)
        .map(|b| {
            a.diagonal(b).try_inverse().ok_or_else(|| {
                EngineError::Solve(format!(
                    "the stiffness matrix has a singular 3x3 block at unknown {}",
                    3 * b
                ))
            })
        })
        .collect::<Result<_, _>>()?;
    let precondition = |r: &[f64], z: &mut [f64]| {
        z.par_chunks_mut(18)
            .zip(r.par_chunks(18))
            .enumerate()
            .for_each(|(b, (zb, rb))| {
                for k in 0..6 {
                    let v = inv[b] * Vector3::new(rb[k], rb[6 + k], rb[12 + k]);
                    for a in 0..3 {
                        zb[6 * a + k] = v[a];
                    }
                }
            });
    };
    let mut r = vec![0.0; 6 * n];
    for (k, b) in rhs.iter().enumerate() {
        for i in 0..n {
            r[6 * i + k] = b[i];
        }
    }
    let mut x = vec![0.0; 6 * n];
    let mut z = vec![0.0; 6 * n];
    precondition(&r, &mut z);
    let mut p = z.clone();
    let mut ap = vec![0.0; 6 * n];
    let mut rz = dots(&r, &z);
    let target: [f64; 6] = std::array::from_fn(|k| (tol * scale[k]).powi(2));
    let mut done = [false; 6];
    let mut it = 0;
    let mut best = (f64::INFINITY, 0);
    loop {
        let rr = dots(&r, &r);
        for k in 0..6 {
            done[k] = done[k] || rr[k] <= target[k];
        }
        if done.iter().all(|d| *d) {
            break;
        }
        let worst = (0..6)
            .filter(|k| !done[*k])
            .map(|k| (rr[k] / target[k]).sqrt())
            .fold(0.0, f64::max);
        if worst < 0.5 * best.0 {
            best = (worst, it);
        } else if it - best.1 >= STALL_ITERATIONS {
            return Err(EngineError::Solve(format!(
                "conjugate gradients stalled at a relative residual of {:.1e} (no halving in \
                 {STALL_ITERATIONS} iterations): the stiffness matrix is not positive definite \
                 (an unstable or floppy mode that rattler removal and pinning do not catch)",
                worst * tol
            )));
        }
        if it == max_iter {
            return Err(EngineError::Solve(format!(
                "conjugate gradients did not reach {tol:e} in {max_iter} iterations"
            )));
        }
        a.apply(&p, &mut ap);
        let pap = dots(&p, &ap);
        let alpha: [f64; 6] = std::array::from_fn(|k| {
            if done[k] || pap[k] <= 0.0 {
                0.0
            } else {
                rz[k] / pap[k]
            }
        });
        x.par_chunks_mut(6)
            .zip(r.par_chunks_mut(6))
            .zip(p.par_chunks(6).zip(ap.par_chunks(6)))
            .for_each(|((xi, ri), (pi, api))| {
                for k in 0..6 {
                    xi[k] += alpha[k] * pi[k];
                    ri[k] -= alpha[k] * api[k];
                }
            });
        precondition(&r, &mut z);
        let rz_new = dots(&r, &z);
        let beta: [f64; 6] =
            std::array::from_fn(|k| if rz[k] > 0.0 { rz_new[k] / rz[k] } else { 0.0 });
        rz = rz_new;
        p.par_chunks_mut(6)
            .zip(z.par_chunks(6))
            .for_each(|(pi, zi)| {
                for k in 0..6 {
                    pi[k] = zi[k] + beta[k] * pi[k];
                }
            });
        it += 1;
    }
    Ok(PcgSolution {
        q: std::array::from_fn(|k| (0..n).map(|i| x[6 * i + k]).collect()),
        iterations: it,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Six unknowns: a positive and a negative definite 3 x 3 block, coupled.
    fn indefinite() -> Vec<Triplet<usize, usize, f64>> {
        let mut t = Vec::new();
        for a in 0..3 {
            t.push(Triplet::new(a, a, 2.0));
            t.push(Triplet::new(3 + a, 3 + a, -1.0));
            t.push(Triplet::new(3 + a, a, 0.5));
        }
        t
    }

    #[test]
    fn the_block_matrix_sums_duplicates_and_mirrors_the_lower_triangle() {
        let mut t = indefinite();
        t.push(Triplet::new(4, 0, 0.25));
        t.push(Triplet::new(4, 0, 0.25));
        let a = BlockCsr::from_lower(6, &t);
        let x: Vec<f64> = (0..36).map(|v| v as f64).collect();
        let mut y = vec![0.0; 36];
        a.apply(&x, &mut y);
        let mut dense = [[0.0; 6]; 6];
        for t in &t {
            dense[t.row][t.col] += t.val;
            if t.row != t.col {
                dense[t.col][t.row] += t.val;
            }
        }
        for r in 0..6 {
            for k in 0..6 {
                let want: f64 = (0..6).map(|c| dense[r][c] * x[6 * c + k]).sum();
                assert!((y[6 * r + k] - want).abs() < 1e-12, "row {r} vector {k}");
            }
        }
    }

    #[test]
    fn an_indefinite_matrix_is_reported_not_iterated_for_ever() {
        let rhs: Vec<Vec<f64>> = (0..6)
            .map(|k| (0..6).map(|i| (i + k) as f64).collect())
            .collect();
        let out = solve(6, &indefinite(), &rhs, &[1.0; 6], 1e-12, 1_000_000);
        let err = out.err().expect("no solve").to_string();
        assert!(err.contains("stalled"), "{err}");
    }
}
