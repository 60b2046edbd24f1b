//! The six strained runs (three tests, two signs) and how each is realised on a LAMMPS cell.
//!
//! The protocol maps the cell and the grains by F = I - s eps (compression positive). LAMMPS keeps
//! its triclinic cell in a restricted form: cell vector a along x, b in the xy plane. F h is in
//! that form for the uniaxial and biaxial tests, but a symmetric shear turns a out of the x axis,
//! so LAMMPS is given M = R F instead, with R the rotation that brings F h back to the restricted
//! form (the same state seen in a rotated frame). The grains spin with R's angular velocity while
//! they move, so the rotation adds no tangential displacement at the contacts, and the measured
//! stress is turned back into the protocol's frame with R^T sigma R.

use nalgebra::{Matrix3, Vector3};

use crate::spec::TestKind;

/// One strained run: a test and the sign of its strain.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Case {
    /// Which test.
    pub test: TestKind,
    /// +1 or -1.
    pub sign: i8,
}

impl Case {
    /// The six runs, in the order the input runs them.
    pub fn all() -> Vec<Case> {
        TestKind::ALL
            .iter()
            .flat_map(|&test| [1, -1].map(|sign| Case { test, sign }))
            .collect()
    }

    /// File and log name, e.g. `uniaxial_plus`.
    pub fn name(&self) -> String {
        let s = if self.sign > 0 { "plus" } else { "minus" };
        format!("{}_{s}", self.test.key())
    }

    /// The deformation gradient of the protocol, F = I - s eps.
    pub fn gradient(&self, e: f64) -> Matrix3<f64> {
        Matrix3::identity() - self.test.strain(e) * f64::from(self.sign)
    }
}

/// What LAMMPS is given for one run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LammpsDeformation {
    /// R: the protocol's state is R^T times the LAMMPS state.
    pub rotation: Matrix3<f64>,
    /// D = R F - I: the grains move by x -> x + D x.
    pub gradient: Matrix3<f64>,
    /// The cell after the step, R F h, in LAMMPS' restricted form (columns a, b, c).
    pub cell: Matrix3<f64>,
}

impl LammpsDeformation {
    /// The rotation that carries the deformed cell `F h` into LAMMPS' restricted form, and the
    /// resulting motion. `h` must already be in that form.
    pub fn new(h: &Matrix3<f64>, f: &Matrix3<f64>) -> Self {
        let g = f * h;
        let a: Vector3<f64> = g.column(0).into();
        let b: Vector3<f64> = g.column(1).into();
        let e1 = a / a.norm();
        let n = a.cross(&b);
        let e3 = n / n.norm();
        let e2 = e3.cross(&e1);
        let rotation = Matrix3::from_rows(&[e1.transpose(), e2.transpose(), e3.transpose()]);
        let mut cell = rotation * g;
        cell[(1, 0)] = 0.0;
        cell[(2, 0)] = 0.0;
        cell[(2, 1)] = 0.0;
        // D = R F - I = (R - I) - s R eps, written so that R = I gives D = F - I exactly.
        let gradient = (rotation - Matrix3::identity()) + rotation * (f - Matrix3::identity());
        LammpsDeformation {
            rotation,
            gradient,
            cell,
        }
    }

    /// The angular velocity of the rotation part of D applied over `duration`, rad/s.
    pub fn spin(&self, duration: f64) -> Vector3<f64> {
        let d = &self.gradient;
        let w = (d - d.transpose()) * 0.5;
        Vector3::new(w[(2, 1)], w[(0, 2)], w[(1, 0)]) / duration
    }

    /// A LAMMPS-frame tensor turned back into the protocol's frame: R^T t R.
    pub fn unrotate(&self, t: &Matrix3<f64>) -> Matrix3<f64> {
        self.rotation.transpose() * t * self.rotation
    }
}

/// Why a cell cannot be given to LAMMPS as it is, if it cannot.
pub fn restricted_form_error(h: &Matrix3<f64>) -> Option<String> {
    if h[(1, 0)] != 0.0 || h[(2, 0)] != 0.0 || h[(2, 1)] != 0.0 {
        return Some(
            "LAMMPS needs cell vector a along x and b in the xy plane (h = [[ax,0,0],[bx,by,0],[cx,cy,cz]])"
                .into(),
        );
    }
    let (lx, ly) = (h[(0, 0)], h[(1, 1)]);
    let tilts = [
        (h[(0, 1)], lx, "xy"),
        (h[(0, 2)], lx, "xz"),
        (h[(1, 2)], ly, "yz"),
    ];
    for (t, l, name) in tilts {
        if t.abs() > 0.5 * l {
            return Some(format!(
                "LAMMPS refuses a tilt {name} = {t:e} larger than half the cell length {l:e}"
            ));
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube() -> Matrix3<f64> {
        Matrix3::from_diagonal(&Vector3::new(1e-3, 1.1e-3, 0.9e-3))
    }

    #[test]
    fn diagonal_tests_need_no_rotation_and_move_exactly_by_f() {
        let e = 1e-7;
        for c in Case::all()
            .into_iter()
            .filter(|c| c.test != TestKind::PureShear)
        {
            let f = c.gradient(e);
            let d = LammpsDeformation::new(&cube(), &f);
            assert_eq!(d.rotation, Matrix3::identity());
            assert_eq!(d.gradient, f - Matrix3::identity());
            assert_eq!(d.spin(1.0), Vector3::zeros());
        }
    }

    #[test]
    fn pure_shear_is_a_rotated_symmetric_shear() {
        let e = 2e-7;
        let c = Case {
            test: TestKind::PureShear,
            sign: 1,
        };
        let f = c.gradient(e);
        let h = cube();
        let d = LammpsDeformation::new(&h, &f);
        // R is orthogonal, the cell is in restricted form, and R^T (I + D) = F.
        assert!((d.rotation.transpose() * d.rotation - Matrix3::identity()).norm() < 1e-15);
        assert!(restricted_form_error(&d.cell).is_none());
        let back = d.rotation.transpose() * (Matrix3::identity() + d.gradient);
        assert!((back - f).norm() < 1e-15);
        assert!((d.cell - (Matrix3::identity() + d.gradient) * h).norm() < 1e-18);
        // The rotation is by atan(e) about z: the cell's a stays on x, b tilts by 2 e.
        let w = d.spin(1.0);
        assert!((w.z - e).abs() < 1e-12 * e && w.x == 0.0 && w.y == 0.0);
        assert!((d.cell[(0, 1)] / h[(1, 1)] + 2.0 * e).abs() < 1e-12 * e);
        // A tensor rotated with R comes back.
        let s = Matrix3::new(1.0, 0.2, 0.3, 0.2, 2.0, 0.1, 0.3, 0.1, 3.0);
        let turned = d.rotation * s * d.rotation.transpose();
        assert!((d.unrotate(&turned) - s).norm() < 1e-14);
    }

    #[test]
    fn cells_lammps_cannot_take_are_named() {
        let mut h = cube();
        h[(1, 0)] = 1e-5;
        assert!(restricted_form_error(&h).unwrap().contains("a along x"));
        let mut h = cube();
        h[(0, 1)] = 0.6e-3;
        assert!(restricted_form_error(&h).unwrap().contains("xy"));
        assert!(restricted_form_error(&cube()).is_none());
    }
}
