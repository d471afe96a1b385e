//! The geometric Jacobian at the effector point (the seed's "Calcul de la Jacobienne").
//!
//! `J06` is the Jacobian of frame 6's origin; the effector sits `p = R06·O67` beyond it, so
//! `J = [I3 D; 0 C]·J06` with `D = −S(p)` and `C = I3`. Rows are `vx vy vz wx wy wz`, base frame.

use nalgebra::{Matrix3, Matrix6, Vector3};

use super::forward::{EffectorPose, Frames, forward_frames};
use super::{Joints, skew};
use crate::model::RobotModel;

/// `J06`: column `i` is `[z_i × (P_6 − P_i); z_i]` (revolute joints).
pub fn flange_jacobian(frames: &Frames) -> Matrix6<f64> {
    let flange = frames.origins[5];
    let mut j06 = Matrix6::zeros();
    for i in 0..6 {
        let axis = frames.axes[i];
        let linear = axis.cross(&(flange - frames.origins[i]));
        j06.fixed_view_mut::<3, 1>(0, i).copy_from(&linear);
        j06.fixed_view_mut::<3, 1>(3, i).copy_from(&axis);
    }
    j06
}

/// `J = [I3 D; 0 I3]·J06` with `D = −S(p)`: moves the linear rows from `P_6` to `O7 = P_6 + p`.
pub fn effector_jacobian(j06: &Matrix6<f64>, effector_offset: &Vector3<f64>) -> Matrix6<f64> {
    let d: Matrix3<f64> = -skew(effector_offset);
    let mut j = *j06;
    let angular = j06.fixed_rows::<3>(3);
    let correction = d * angular;
    let mut linear = j.fixed_rows_mut::<3>(0);
    linear += correction;
    j
}

/// FK and Jacobian from one walk of the chain: what a control tick needs.
pub fn forward_and_jacobian(model: &RobotModel, q: &Joints) -> (EffectorPose, Matrix6<f64>) {
    let frames = forward_frames(model, q);
    let j = effector_jacobian(&flange_jacobian(&frames), &frames.effector_offset);
    (frames.effector_pose(), j)
}

/// The 6×6 Jacobian at the effector point `O7`.
pub fn jacobian(model: &RobotModel, q: &Joints) -> Matrix6<f64> {
    forward_and_jacobian(model, q).1
}
