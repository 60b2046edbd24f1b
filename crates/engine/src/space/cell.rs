//! The periodic cell: a 3x3 matrix whose columns are the cell vectors a, b, c, with the origin at 0.
//!
//! Cartesian x = h s for fractional s. Strains are compression positive: a strain tensor eps maps
//! the cell by the deformation gradient F = I - eps.

use crate::EngineError;
use nalgebra::{Matrix3, Vector3};

/// A periodic parallelepiped cell spanned by the columns of `h`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cell {
    h: Matrix3<f64>,
    h_inv: Matrix3<f64>,
}

impl Cell {
    /// An orthorhombic cell with edge lengths `l` and a corner at the origin.
    pub fn orthorhombic(l: [f64; 3]) -> Result<Self, EngineError> {
        if l.iter().any(|x| !x.is_finite() || *x <= 0.0) {
            return Err(EngineError::Cell(format!(
                "cell lengths must be positive and finite, got {l:?}"
            )));
        }
        Self::from_matrix(Matrix3::from_diagonal(&Vector3::new(l[0], l[1], l[2])))
    }

    /// A cell from three cell vectors (the rows of the packing JSON's `h`).
    pub fn from_vectors(v: [[f64; 3]; 3]) -> Result<Self, EngineError> {
        let h = Matrix3::from_columns(&[
            Vector3::from(v[0]),
            Vector3::from(v[1]),
            Vector3::from(v[2]),
        ]);
        Self::from_matrix(h)
    }

    /// A cell from its matrix of column vectors; refuses non-finite, singular or left-handed cells.
    pub fn from_matrix(h: Matrix3<f64>) -> Result<Self, EngineError> {
        if h.iter().any(|x| !x.is_finite()) {
            return Err(EngineError::Cell("cell vectors must be finite".into()));
        }
        let det = h.determinant();
        let scale = h.column(0).norm() * h.column(1).norm() * h.column(2).norm();
        if det.is_nan() || det <= 1e-12 * scale {
            return Err(EngineError::Cell(format!(
                "cell matrix is singular or left-handed (det = {det:e})"
            )));
        }
        let h_inv = h
            .try_inverse()
            .ok_or_else(|| EngineError::Cell("cell matrix is singular".into()))?;
        Ok(Cell { h, h_inv })
    }

    /// The matrix of cell vectors (columns).
    pub fn matrix(&self) -> &Matrix3<f64> {
        &self.h
    }

    /// The three cell vectors as rows, as the packing JSON writes them.
    pub fn vectors(&self) -> [[f64; 3]; 3] {
        let c = |k: usize| [self.h[(0, k)], self.h[(1, k)], self.h[(2, k)]];
        [c(0), c(1), c(2)]
    }

    /// True when the cell vectors are along x, y, z.
    pub fn is_orthorhombic(&self) -> bool {
        (0..3).all(|i| (0..3).all(|j| i == j || self.h[(i, j)] == 0.0))
    }

    /// Cell volume.
    pub fn volume(&self) -> f64 {
        self.h.determinant()
    }

    /// Fractional coordinates of a Cartesian point.
    pub fn to_frac(&self, x: &Vector3<f64>) -> Vector3<f64> {
        self.h_inv * x
    }

    /// Cartesian point of fractional coordinates.
    pub fn to_cart(&self, s: &Vector3<f64>) -> Vector3<f64> {
        self.h * s
    }

    /// The Cartesian shift of an integer image vector.
    pub fn image_shift(&self, n: &[i32; 3]) -> Vector3<f64> {
        self.h * Vector3::new(n[0] as f64, n[1] as f64, n[2] as f64)
    }

    /// The point wrapped into the cell (fractional coordinates in [0, 1)).
    pub fn wrap(&self, x: &Vector3<f64>) -> Vector3<f64> {
        let s = self.to_frac(x).map(|c| {
            let w = c - c.floor();
            if w >= 1.0 {
                0.0
            } else {
                w
            }
        });
        self.to_cart(&s)
    }

    /// Minimum-image separation by rounding fractional coordinates. Exact for separations shorter
    /// than half the smallest perpendicular width in a cell whose shear is small (all cells here);
    /// the neighbor list keeps explicit image vectors instead, which are right for any shear.
    pub fn min_image(&self, d: &Vector3<f64>) -> Vector3<f64> {
        let s = self.to_frac(d).map(|c| c - c.round());
        self.to_cart(&s)
    }

    /// Distances between opposite faces (the perpendicular widths), in the order of a, b, c.
    pub fn perpendicular_widths(&self) -> [f64; 3] {
        let (a, b, c) = (self.h.column(0), self.h.column(1), self.h.column(2));
        let v = self.volume();
        [
            v / b.cross(&c).norm(),
            v / c.cross(&a).norm(),
            v / a.cross(&b).norm(),
        ]
    }

    /// The deformation gradient of a strain tensor, compression positive: F = I - eps.
    pub fn deformation_gradient(eps: &Matrix3<f64>) -> Matrix3<f64> {
        Matrix3::identity() - eps
    }

    /// Deform the cell by the gradient F: h -> F h.
    pub fn deform(&mut self, f: &Matrix3<f64>) -> Result<(), EngineError> {
        *self = Cell::from_matrix(f * self.h)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sheared() -> Cell {
        Cell::from_vectors([[1.0, 0.0, 0.0], [0.3, 1.1, 0.0], [0.1, -0.2, 0.9]]).unwrap()
    }

    #[test]
    fn frac_round_trip_and_wrap() {
        let c = sheared();
        let x = Vector3::new(3.7, -2.2, 5.1);
        assert!((c.to_cart(&c.to_frac(&x)) - x).norm() < 1e-12);
        let w = c.wrap(&x);
        let s = c.to_frac(&w);
        assert!(s.iter().all(|v| (0.0..1.0).contains(v)));
        let n = c.to_frac(&(x - w)).map(|v| v.round());
        assert!((c.to_frac(&(x - w)) - n).norm() < 1e-9);
    }

    #[test]
    fn singular_and_bad_cells_are_refused() {
        assert!(Cell::from_vectors([[1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 0.0, 1.0]]).is_err());
        assert!(Cell::orthorhombic([1.0, 0.0, 1.0]).is_err());
        assert!(Cell::orthorhombic([1.0, f64::NAN, 1.0]).is_err());
    }

    #[test]
    fn widths_of_an_orthorhombic_cell_are_its_edges() {
        let c = Cell::orthorhombic([1.0, 2.0, 3.0]).unwrap();
        let w = c.perpendicular_widths();
        assert!(
            (w[0] - 1.0).abs() < 1e-15 && (w[1] - 2.0).abs() < 1e-15 && (w[2] - 3.0).abs() < 1e-15
        );
        assert!(c.is_orthorhombic() && !sheared().is_orthorhombic());
    }

    #[test]
    fn compression_positive_strain_shrinks_the_cell() {
        let mut c = Cell::orthorhombic([1.0, 1.0, 1.0]).unwrap();
        let eps = Matrix3::from_diagonal(&Vector3::new(1e-3, 0.0, 0.0));
        c.deform(&Cell::deformation_gradient(&eps)).unwrap();
        assert!((c.volume() - (1.0 - 1e-3)).abs() < 1e-15);
    }
}
