//! Position and orientation errors and the matrix `L` (the seed's §3.3).

use nalgebra::{Matrix3, Vector3};

use super::trajectory::DesiredPose;
use crate::kinematics::{EffectorPose, skew};

/// The tracking error between the desired and the actual effector pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackingError {
    /// `e_p = x_d − x_e` (m).
    pub position: Vector3<f64>,
    /// `e_o = ½ (n_e × n_d + s_e × s_d + a_e × a_d)` (rad, for small errors).
    pub orientation: Vector3<f64>,
    /// `L = −½ (S(n_d)S(n_e) + S(s_d)S(s_e) + S(a_d)S(a_e))`.
    pub coupling: Matrix3<f64>,
}

impl TrackingError {
    /// Errors of `actual` against `desired`.
    pub fn new(actual: &EffectorPose, desired: &DesiredPose) -> Self {
        let re = actual.rotation.matrix();
        let rd = desired.rotation.matrix();
        let mut orientation = Vector3::zeros();
        let mut coupling = Matrix3::zeros();
        for k in 0..3 {
            let e = re.column(k).into_owned();
            let d = rd.column(k).into_owned();
            orientation += e.cross(&d);
            coupling += skew(&d) * skew(&e);
        }
        Self {
            position: desired.position - actual.position,
            orientation: orientation * 0.5,
            coupling: coupling * -0.5,
        }
    }

    /// `|e_p|` (m).
    pub fn position_norm(&self) -> f64 {
        self.position.norm()
    }

    /// `|e_o|`.
    pub fn orientation_norm(&self) -> f64 {
        self.orientation.norm()
    }
}
