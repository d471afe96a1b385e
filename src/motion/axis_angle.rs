//! Axis-angle of a rotation and Rodrigues' formula (the seed's "Calcul de l'axe de rotation").
//!
//! The seed takes `θ = tan⁻¹(sin θ / cos θ)`, which folds angles above 90°; here
//! `θ = atan2(sin θ, cos θ) ∈ [0, π]`. The seed's axis `u = v / (2 sin θ)` (with `v` the skew
//! part of `R`) loses precision as `θ → π`; there the axis comes from the symmetric part
//! `(R + Rᵀ)/2 − cos θ·I = (1 − cos θ)·u·uᵀ`, its sign from `v`.

use nalgebra::{Matrix3, Rotation3, Unit, Vector3};

/// Below this angle (rad) a rotation is the identity for interpolation purposes.
const IDENTITY_ANGLE: f64 = 1e-12;
/// Below this `sin θ`, with `cos θ < 0`, the axis is taken from the symmetric part.
const NEAR_PI_SIN: f64 = 1e-3;

/// A rotation by `angle ∈ [0, π]` about a unit `axis`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisAngle {
    /// Unit rotation axis (`z` by convention when the angle is 0).
    pub axis: Unit<Vector3<f64>>,
    /// Rotation angle (rad), in `[0, π]`.
    pub angle: f64,
}

impl AxisAngle {
    /// The axis-angle of `R`.
    pub fn of_rotation(r: &Matrix3<f64>) -> Self {
        let skew_part = Vector3::new(r[(2, 1)] - r[(1, 2)], r[(0, 2)] - r[(2, 0)], r[(1, 0)] - r[(0, 1)]);
        let cos = ((r.trace() - 1.0) / 2.0).clamp(-1.0, 1.0);
        let sin = skew_part.norm() / 2.0;
        let angle = sin.atan2(cos);
        let axis = if angle < IDENTITY_ANGLE {
            Vector3::z_axis()
        } else if cos < 0.0 && sin < NEAR_PI_SIN {
            axis_near_pi(r, cos, &skew_part)
        } else {
            Unit::new_unchecked(skew_part / (2.0 * sin))
        };
        Self { axis, angle }
    }

    /// The axis-angle of `from⁻¹·to`: the rotation that takes `from` to `to`, in `from`'s frame.
    pub fn between(from: &Rotation3<f64>, to: &Rotation3<f64>) -> Self {
        Self::of_rotation(&(from.matrix().transpose() * to.matrix()))
    }

    /// `rot(u, s·θ)` by Rodrigues' formula (the seed's matrix).
    pub fn scaled_rotation(&self, scale: f64) -> Matrix3<f64> {
        rodrigues(&self.axis, scale * self.angle)
    }

    /// `θ·u` (rad), UR's rotation-vector form.
    pub fn rotation_vector(&self) -> Vector3<f64> {
        self.axis.into_inner() * self.angle
    }
}

/// `rot(u, φ) = cos φ·I + sin φ·S(u) + (1 − cos φ)·u·uᵀ`.
pub fn rodrigues(axis: &Unit<Vector3<f64>>, angle: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    let u = axis.as_ref();
    Matrix3::identity() * c + crate::kinematics::skew(u) * s + (u * u.transpose()) * (1.0 - c)
}

/// The axis of a rotation close to π, from `B = (R + Rᵀ)/2 − cos θ·I = (1 − cos θ)·u·uᵀ`.
fn axis_near_pi(r: &Matrix3<f64>, cos: f64, skew_part: &Vector3<f64>) -> Unit<Vector3<f64>> {
    let b = (r + r.transpose()) * 0.5 - Matrix3::identity() * cos;
    // The column of the largest diagonal entry is the best-conditioned multiple of u.
    let k = (0..3).fold(0, |best, i| if b[(i, i)] > b[(best, best)] { i } else { best });
    let mut axis = b.column(k).into_owned();
    // u and −u are the same rotation only at exactly π; elsewhere the skew part picks the sign.
    if axis.dot(skew_part) < 0.0 {
        axis = -axis;
    }
    Unit::new_normalize(axis)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn check_round_trip(axis: Vector3<f64>, angle: f64) {
        let axis = Unit::new_normalize(axis);
        let r = Rotation3::from_axis_angle(&axis, angle);
        let aa = AxisAngle::of_rotation(r.matrix());
        assert!((aa.angle - angle).abs() < 1e-9, "angle {} vs {}", aa.angle, angle);
        let rebuilt = aa.scaled_rotation(1.0);
        assert!((rebuilt - r.matrix()).norm() < 1e-12, "angle {angle}: {rebuilt} vs {r}");
    }

    #[test]
    fn angles_above_ninety_degrees_are_not_folded() {
        // The seed's tan⁻¹(sin/cos) returns 60° here; atan2 returns the true 120°.
        check_round_trip(Vector3::new(1.0, 2.0, -0.5), 2.0 * PI / 3.0);
    }

    #[test]
    fn exactly_pi_and_just_below() {
        for angle in [PI, PI - 1e-9, PI - 1e-6, PI - 1e-4, PI - 2e-3] {
            check_round_trip(Vector3::new(0.3, -0.4, 0.8), angle);
            check_round_trip(Vector3::new(0.0, 0.0, 1.0), angle);
            check_round_trip(Vector3::new(1.0, 0.0, 0.0), angle);
        }
    }

    #[test]
    fn identity_has_zero_angle() {
        let aa = AxisAngle::of_rotation(&Matrix3::identity());
        assert_eq!(aa.angle, 0.0);
        assert_eq!(aa.scaled_rotation(0.7), Matrix3::identity());
    }
}
