//! Block-Jacobi preconditioned conjugate gradients for the six right-hand sides at once.
//!
//! The Hessian is stored once as a symmetric CSR matrix; each iteration does one product with an
//! n x 6 block of vectors (rows in parallel, each row summed in column order, so the result does
//! not depend on the thread count). The preconditioner inverts the 3 x 3 diagonal block of every
//! translation and rotation unknown triple. With friction the contact network is far from
//! isostatic and well conditioned, so CG needs a few hundred iterations where a sparse Cholesky
//! factor of the 6N unknowns fills in heavily.

use crate::EngineError;
use faer::sparse::Triplet;
use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;

/// A symmetric sparse matrix in compressed rows (both triangles stored).
struct Csr {
    start: Vec<usize>,
    col: Vec<u32>,
    val: Vec<f64>,
}

impl Csr {
    /// The full matrix from its lower triangle (duplicates summed, in triplet order).
    fn from_lower(n: usize, lower: &[Triplet<usize, usize, f64>]) -> Csr {
        let mut count = vec![0usize; n + 1];
        for t in lower {
            count[t.row + 1] += 1;
            if t.row != t.col {
                count[t.col + 1] += 1;
            }
        }
        for k in 0..n {
            count[k + 1] += count[k];
        }
        let mut fill = count.clone();
        let nnz = count[n];
        let (mut col, mut val) = (vec![0u32; nnz], vec![0.0; nnz]);
        let mut put = |r: usize, c: usize, v: f64| {
            col[fill[r]] = c as u32;
            val[fill[r]] = v;
            fill[r] += 1;
        };
        for t in lower {
            put(t.row, t.col, t.val);
            if t.row != t.col {
                put(t.col, t.row, t.val);
            }
        }
        Csr {
            start: count,
            col,
            val,
        }
    }

    /// y = A x for six vectors stored row-major (`x[6 i + k]` is entry i of vector k).
    fn apply(&self, x: &[f64], y: &mut [f64]) {
        y.par_chunks_mut(6).enumerate().for_each(|(r, out)| {
            let mut s = [0.0; 6];
            for p in self.start[r]..self.start[r + 1] {
                let (c, v) = (self.col[p] as usize, self.val[p]);
                for k in 0..6 {
                    s[k] += v * x[6 * c + k];
                }
            }
            out.copy_from_slice(&s);
        });
    }

    /// The 3 x 3 block at rows and columns `b..b+3`.
    fn block(&self, b: usize) -> Matrix3<f64> {
        let mut m = Matrix3::zeros();
        for a in 0..3 {
            for p in self.start[b + a]..self.start[b + a + 1] {
                let c = self.col[p] as usize;
                if (b..b + 3).contains(&c) {
                    m[(a, c - b)] += self.val[p];
                }
            }
        }
        m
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
    let a = Csr::from_lower(n, lower);
    let inv: Vec<Matrix3<f64>> = (0..n / 3)
        .map(|b| {
            a.block(3 * b).try_inverse().ok_or_else(|| {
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
    loop {
        let rr = dots(&r, &r);
        for k in 0..6 {
            done[k] = done[k] || rr[k] <= target[k];
        }
        if done.iter().all(|d| *d) {
            break;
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
