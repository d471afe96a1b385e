//! A move that takes over from a running one without a jolt (docs/control-law.md,
//! "Retargeting").
//!
//! The new move's path starts where the arm is, from rest; the arm is not at rest. For a window
//! `T_b` the desired state is a blend of the old move's (which runs on along its own
//! trajectory) and the new one's, `x_d = (1 − w)·x_old + w·x_new` with `w(t)` the quintic
//! from 0 to 1 over `T_b`: `ẇ = ẅ = 0` at both ends, so the desired velocity and acceleration
//! are continuous when the new move takes over and when the old one drops out. Orientation is
//! blended along the axis-angle from the old rotation to the new one. The blended acceleration
//! is bounded by about `5·|q̇|/T_b` (the terms `2·ẇ·(v_new − v_old)` and `ẅ·(x_new − x_old)`),
//! so `T_b = 5·max_j |q̇_j|/a_j` keeps it near the acceleration limits.
//!
//! Why not Ruckig (`rsruckig`): it plans point-to-point in joint space from any state, but a
//! Cartesian move must stay on its straight line (or its path through waypoints) once the
//! blend is over, and Ruckig's joint-space transition would leave it. The blend reuses the two
//! trajectories the moves already have and needs no second planner.
//!
//! Moves of different kinds (a joint move taking over from a Cartesian one) have no common
//! desired state; their commands are blended instead, `q̇ = (1 − w)·q̇_old + w·q̇_new`.

use super::plan::{Desired, Plan, PlanStep};
use crate::kinematics::Joints;
use crate::model::{JointLimits, RobotModel};
use crate::motion::{
    AxisAngle, ControlError, DesiredPose, JointSample, QuinticScaling, Scaling, SmallestSingularValue,
};
use nalgebra::Rotation3;

/// `T_b = RETARGET_FACTOR · max_j |q̇_j| / a_j` (s).
pub const RETARGET_FACTOR: f64 = 5.0;
/// Shortest blend window (s).
pub const MIN_RETARGET_WINDOW: f64 = 0.05;

/// The blend window for an arm commanded at `qdot` (rad/s).
pub fn retarget_window(qdot: &Joints, limits: &JointLimits) -> f64 {
    let worst = (0..6).map(|j| qdot[j].abs() / limits.acceleration_max[j]).fold(0.0, f64::max);
    (RETARGET_FACTOR * worst).max(MIN_RETARGET_WINDOW)
}

/// A plan being run, its clock, and the move it is taking over from.
#[derive(Debug, Clone, PartialEq)]
pub struct Leg {
    /// The plan.
    pub plan: Plan,
    /// Time along the plan (s): the trajectory's clock, which the speed fraction slows.
    pub elapsed: f64,
    blend: Option<Box<Blend>>,
}

#[derive(Debug, Clone, PartialEq)]
struct Blend {
    from: Leg,
    window: QuinticScaling,
    elapsed: f64,
}

impl Leg {
    /// `plan` from its start.
    pub fn new(plan: Plan) -> Self {
        Self { plan, elapsed: 0.0, blend: None }
    }

    /// `plan` taking over from `from` over `window` seconds.
    pub fn taking_over(plan: Plan, from: Leg, window: f64) -> Self {
        let blend = Blend { from, window: QuinticScaling::new(window), elapsed: 0.0 };
        Self { plan, elapsed: 0.0, blend: Some(Box::new(blend)) }
    }

    /// Whether the move it took over from still contributes.
    pub fn blending(&self) -> bool {
        self.blend.is_some()
    }

    /// Moves every clock on by `dt` (s); a finished blend lets go of the old move.
    pub fn advance(&mut self, dt: f64) {
        self.elapsed += dt;
        if let Some(blend) = &mut self.blend {
            blend.elapsed += dt;
            blend.from.advance(dt);
            if blend.elapsed >= blend.window.duration() {
                self.blend = None;
            }
        }
    }

    /// The desired state now, blended with the old move's while the window lasts (when both
    /// are of the same kind).
    pub fn desired(&self) -> Desired {
        let own = self.plan.desired(self.elapsed);
        let Some(blend) = &self.blend else { return own };
        if !blend.from.plan.same_kind(&self.plan) {
            return own;
        }
        let w = blend.window.sample(blend.elapsed);
        match (blend.from.desired(), own) {
            (Desired::Pose(old), Desired::Pose(new)) => Desired::Pose(mix_poses(&old, &new, &w)),
            (Desired::Joints(old), Desired::Joints(new)) => Desired::Joints(mix_joints(&old, &new, &w)),
            (_, own) => own,
        }
    }

    /// This tick's step at measured joints `q`.
    pub fn step(
        &self,
        model: &RobotModel,
        q: &Joints,
        estimate: &mut SmallestSingularValue,
    ) -> Result<PlanStep, ControlError> {
        match &self.blend {
            Some(blend) if !blend.from.plan.same_kind(&self.plan) => {
                let w = blend.window.sample(blend.elapsed).r;
                let old = blend.from.step(model, q, &mut estimate.clone())?;
                let mut new = self.plan.step(model, q, self.elapsed, estimate)?;
                new.qdot = old.qdot * (1.0 - w) + new.qdot * w;
                Ok(new)
            }
            Some(_) => self.plan.track(model, q, &self.desired(), estimate),
            None => self.plan.step(model, q, self.elapsed, estimate),
        }
    }
}

fn mix_poses(old: &DesiredPose, new: &DesiredPose, w: &Scaling) -> DesiredPose {
    let turn = AxisAngle::between(&old.rotation, &new.rotation);
    let rotation = Rotation3::from_matrix_unchecked(old.rotation.matrix() * turn.scaled_rotation(w.r));
    DesiredPose {
        position: old.position * (1.0 - w.r) + new.position * w.r,
        velocity: old.velocity * (1.0 - w.r) + new.velocity * w.r + (new.position - old.position) * w.r_dot,
        rotation,
        angular_velocity: old.angular_velocity * (1.0 - w.r)
            + new.angular_velocity * w.r
            + old.rotation * turn.rotation_vector() * w.r_dot,
        segment: new.segment,
    }
}

fn mix_joints(old: &JointSample, new: &JointSample, w: &Scaling) -> JointSample {
    JointSample {
        position: old.position * (1.0 - w.r) + new.position * w.r,
        velocity: old.velocity * (1.0 - w.r) + new.velocity * w.r + (new.position - old.position) * w.r_dot,
        segment: new.segment,
    }
}
