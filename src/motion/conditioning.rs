//! A cheap estimate of the smallest singular value of the Jacobian, for the preflight's
//! report of how close a path comes to a singularity (docs/control-law.md, "Conditioning").
//!
//! An SVD at every predicted tick was most of a long preflight's cost. Instead, one step of
//! inverse iteration on `JᵀJ` a tick, warm-started from the previous tick's vector: `v ←
//! (JᵀJ)⁻¹v / ‖·‖`, estimate `σ̂ = ‖J·v‖`. For any unit `v`, `‖J·v‖ ≥ σ_min`, so the estimate
//! never reads closer to a singularity than the arm is; along a path `J` changes little per
//! tick and one step a tick keeps `v` on the smallest singular vector. Tested against the SVD
//! along the reference moves (`tests/properties.rs`).

use nalgebra::{Matrix6, Vector6};

/// Inverse-iteration steps taken on the first estimate (no warm start yet).
const FIRST_STEPS: usize = 6;

/// The running estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SmallestSingularValue {
    v: Vector6<f64>,
    started: bool,
}

impl Default for SmallestSingularValue {
    fn default() -> Self {
        Self { v: Vector6::repeat(1.0 / 6f64.sqrt()), started: false }
    }
}

impl SmallestSingularValue {
    /// Moves the estimate to `j` and returns `σ̂ ≥ σ_min(j)`. Exactly singular: the vector is
    /// kept and `‖J·v‖` is still an upper bound.
    pub fn update(&mut self, j: &Matrix6<f64>) -> f64 {
        self.update_with_manipulability(j).0
    }

    /// [`update`](Self::update), and `|det J| = √det(JᵀJ)`, the product of the diagonal of
    /// `JᵀJ`'s Cholesky factor the iteration computes anyway (0 where it does not exist).
    pub fn update_with_manipulability(&mut self, j: &Matrix6<f64>) -> (f64, f64) {
        let steps = if self.started { 1 } else { FIRST_STEPS };
        self.started = true;
        let mut manipulability = 0.0;
        if let Some(factor) = (j.transpose() * j).cholesky() {
            manipulability = factor.l_dirty().diagonal().iter().product::<f64>().abs();
            for _ in 0..steps {
                let w = factor.solve(&self.v);
                let norm = w.norm();
                if !(norm.is_finite() && norm > 0.0) {
                    break;
                }
                self.v = w / norm;
            }
        }
        ((j * self.v).norm(), manipulability)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::{Joints, jacobian};
    use crate::model::RobotModel;

    #[test]
    fn tracks_the_svd_along_a_path_through_the_wrist_singularity() {
        let model = RobotModel::ur10();
        let mut estimate = SmallestSingularValue::default();
        let mut worst: f64 = 0.0;
        for i in 0..=400 {
            // q5 sweeps through 0: the wrist singularity.
            let s = f64::from(i) / 400.0;
            let q = Joints::new(0.2, -1.3 + 0.3 * s, 1.6, -1.8, -0.4 + 0.8 * s, 0.3);
            let j = jacobian(&model, &q);
            let exact = j.singular_values().min();
            let sigma = estimate.update(&j);
            assert!(sigma >= exact - 1e-12, "an upper bound: {sigma} < {exact}");
            let (_, manipulability) = estimate.clone().update_with_manipulability(&j);
            let off = (manipulability - j.determinant().abs()).abs();
            // At the singular point itself JᵀJ squares the condition: a few 1e-9 of rounding.
            assert!(off < 1e-8, "manipulability {manipulability} against the LU determinant: off by {off}");
            worst = worst.max(sigma - exact);
        }
        assert!(worst < 2e-3, "largest excess over the SVD {worst}");
    }
}
