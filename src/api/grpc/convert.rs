//! Between protobuf messages and the session's domain types, both ways. Requests build their
//! moves through the session's one constructor ([`MoveRequest::new`]), so absent fields take
//! the same defaults as over HTTP; an unknown enum value is refused naming its field.

use nalgebra::Vector3;
use tonic::Status;

use super::pb;
use crate::api::error::Problem;
use crate::api::wire::{PoseInput, QuaternionInput, pose_forms};
use crate::kinematics::{EffectorPose, Joints};
use crate::model::RobotModel;
use crate::session::prediction::Prediction;
use crate::session::servo::{ServoTarget, TwistFrame};
use crate::session::{MoveOptions, MoveRequest, MoveStatus, MoveTarget, SessionError, StateSample};

/// The gRPC status of a problem: the same detail as HTTP, its `code` in the `urmotion-code`
/// metadata, the gRPC code from the one error table.
pub fn status_of(problem: &Problem) -> Status {
    let mut status = Status::new(problem.code.grpc(), problem.detail.clone());
    status
        .metadata_mut()
        .insert("urmotion-code", tonic::metadata::MetadataValue::from_static(problem.code.as_str()));
    status
}

/// The gRPC status of a session refusal.
pub fn session_status(e: SessionError) -> Status {
    status_of(&Problem::from_session(&e))
}

/// `INVALID_ARGUMENT` naming `field`.
pub fn invalid(field: &str, problem: impl Into<String>) -> Status {
    session_status(SessionError::invalid(field, problem))
}

/// `values` as a fixed-size array, or `INVALID_ARGUMENT` naming `field`.
pub fn fixed<const N: usize>(field: &str, values: &[f64]) -> Result<[f64; N], Status> {
    values.try_into().map_err(|_| invalid(field, format!("expected {N} numbers, got {}", values.len())))
}

/// A pose target, checked by the same pose validator as HTTP's.
pub fn pose_target(target: Option<pb::PoseInput>) -> Result<MoveTarget, Status> {
    let target =
        target.ok_or_else(|| invalid("target", "missing; give a position and at most one orientation"))?;
    let position = fixed::<3>("target.position", &target.position)?;
    let mut input = PoseInput { position, rotation: None, quaternion: None, rotation_vector: None };
    match target.orientation {
        Some(pb::pose_input::Orientation::Rotation(r)) => {
            let v = fixed::<9>("target.rotation", &r.values)?;
            input.rotation = Some([[v[0], v[1], v[2]], [v[3], v[4], v[5]], [v[6], v[7], v[8]]]);
        }
        Some(pb::pose_input::Orientation::Quaternion(q)) => {
            input.quaternion = Some(QuaternionInput { w: q.w, x: q.x, y: q.y, z: q.z })
        }
        Some(pb::pose_input::Orientation::RotationVector(v)) => {
            input.rotation_vector = Some(fixed::<3>("target.rotation_vector", &v.values)?)
        }
        None => {}
    }
    let (position, rotation) = input.validate("target").map_err(|e| session_status(e.into()))?;
    Ok(MoveTarget::Pose { position, rotation })
}

/// The options a move message gives.
pub fn move_options(
    gains: Option<pb::Gains>,
    tolerance: Option<pb::Tolerance>,
    settle_timeout: Option<f64>,
) -> MoveOptions {
    let (g, t) = (gains.unwrap_or_default(), tolerance.unwrap_or_default());
    MoveOptions {
        kp: g.kp,
        ko: g.ko,
        damping: g.damping,
        position_tolerance: t.position,
        orientation_tolerance: t.orientation,
        joint_tolerance: t.joint,
        settle_timeout,
    }
}

/// The domain move of a `Move` call.
pub fn cartesian_move(r: &pb::MoveRequest) -> Result<MoveRequest, Status> {
    Ok(MoveRequest::new(
        pose_target(r.target.clone())?,
        r.duration,
        move_options(r.gains, r.tolerance, r.settle_timeout),
    ))
}

/// The domain move of a `JointMove` call.
pub fn joint_move(r: &pb::JointMoveRequest) -> Result<MoveRequest, Status> {
    Ok(MoveRequest::new(
        MoveTarget::Joints(Joints::from(fixed::<6>("joints", &r.joints)?)),
        r.duration,
        move_options(r.gains, r.tolerance, r.settle_timeout),
    ))
}

/// A servo command's target; an unknown frame is refused, not read as the base frame.
pub fn servo_target(command: &pb::ServoCommand) -> Result<ServoTarget, Status> {
    match &command.target {
        Some(pb::servo_command::Target::Twist(t)) => {
            let frame = match pb::Frame::try_from(t.frame) {
                Ok(pb::Frame::Base) => TwistFrame::Base,
                Ok(pb::Frame::Tool) => TwistFrame::Tool,
                Err(_) => {
                    return Err(invalid(
                        "twist.frame",
                        format!("unknown frame {}; use FRAME_BASE (0) or FRAME_TOOL (1)", t.frame),
                    ));
                }
            };
            Ok(ServoTarget::Twist {
                linear: Vector3::from(fixed::<3>("twist.linear", &t.linear)?),
                angular: Vector3::from(fixed::<3>("twist.angular", &t.angular)?),
                frame,
            })
        }
        Some(pb::servo_command::Target::JointVelocities(v)) => {
            Ok(ServoTarget::Joints(Joints::from(fixed::<6>("joint_velocities", &v.values)?)))
        }
        None => Err(invalid("target", "give a twist or joint_velocities")),
    }
}

/// A pose in every form.
pub fn pose(p: &EffectorPose) -> pb::Pose {
    let (position, rotation, [w, x, y, z], rotation_vector) = pose_forms(p);
    pb::Pose {
        position: position.to_vec(),
        rotation: rotation.iter().flatten().copied().collect(),
        quaternion: Some(pb::Quaternion { w, x, y, z }),
        rotation_vector: rotation_vector.to_vec(),
    }
}

/// A state sample of robot `robot`.
pub fn state(robot: &str, s: &StateSample) -> pb::State {
    pb::State {
        robot: robot.to_owned(),
        time: s.time,
        tick: s.tick,
        mode: s.mode.as_str().to_owned(),
        joints: s.joints.as_slice().to_vec(),
        joint_velocities: s.joint_velocities.as_slice().to_vec(),
        commanded_velocities: s.commanded_velocities.as_slice().to_vec(),
        commanded_joints: s.commanded_joints.as_slice().to_vec(),
        pose: Some(pose(&s.pose)),
        desired: s.desired.as_ref().map(pose),
        position_error: s.position_error,
        orientation_error: s.orientation_error,
        current_move: s
            .current_move
            .map(|(id, phase)| pb::CurrentMove { id, phase: phase.as_str().to_owned() }),
        loop_period: s.loop_period,
        fault: s.fault.as_deref().map(str::to_owned),
        clamped: s.clamped,
        backend_time: s.backend_time,
    }
}

/// A move's progress, from a sample taken while it runs.
pub fn progress(s: &StateSample, phase: crate::session::MovePhase) -> pb::Progress {
    pb::Progress {
        time: s.time,
        joints: s.joints.as_slice().to_vec(),
        joint_velocities: s.joint_velocities.as_slice().to_vec(),
        pose: Some(pose(&s.pose)),
        desired: s.desired.as_ref().map(pose),
        position_error: s.position_error,
        orientation_error: s.orientation_error,
        phase: phase.as_str().to_owned(),
    }
}

/// A move's record, of robot `robot`.
pub fn move_status(robot: &str, m: &MoveStatus) -> pb::MoveStatus {
    pb::MoveStatus {
        id: m.id,
        robot: robot.to_owned(),
        kind: m.kind.as_str().to_owned(),
        phase: m.phase.as_str().to_owned(),
        ended: m.phase.is_terminal(),
        duration: m.request.duration,
        accepted_at: m.accepted_at,
        started_at: m.started_at,
        ended_at: m.ended_at,
        final_position_error: m.final_position_error,
        final_orientation_error: m.final_orientation_error,
        final_joint_error: m.final_joint_error,
        reason: m.reason.clone(),
    }
}

/// A dry run and its verdict.
pub fn prediction(p: &Prediction, verdict: &Result<(), SessionError>, model: &RobotModel) -> pb::Prediction {
    let problem = verdict.as_ref().err().map(Problem::from_session);
    pb::Prediction {
        ok: verdict.is_ok(),
        code: problem.as_ref().map(|x| x.code.as_str().to_owned()),
        detail: problem.as_ref().map(|x| x.detail.clone()),
        duration: p.duration,
        dt: p.dt,
        ticks: p.ticks as u64,
        path: p
            .path
            .iter()
            .map(|pt| pb::PathPoint {
                t: pt.t,
                joints: pt.joints.to_vec(),
                joint_velocities: pt.joint_velocities.to_vec(),
                position: pt.position.to_vec(),
            })
            .collect(),
        peak_joint_speed: p.peak_joint_speed.to_vec(),
        speed_limit: p.speed_limit.to_vec(),
        speed_margin: p.speed_margin().to_vec(),
        position_margin: p.position_margin(model).to_vec(),
        min_singular_value: p.min_singular_value,
        arrival_time: p.arrival_time,
        final_position_error: p.final_position_error,
        final_orientation_error: p.final_orientation_error,
        final_joint_error: p.final_joint_error,
        shortest_duration: problem.as_ref().and_then(|x| x.shortest_duration),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_unknown_frame_is_refused_naming_the_field() {
        let command = pb::ServoCommand {
            robot_id: "ur10".into(),
            target: Some(pb::servo_command::Target::Twist(pb::Twist {
                linear: vec![0.0; 3],
                angular: vec![0.0; 3],
                frame: 7,
            })),
            deadman_ms: None,
        };
        let status = servo_target(&command).unwrap_err();
        assert_eq!(status.code(), tonic::Code::InvalidArgument);
        assert!(status.message().starts_with("twist.frame: unknown frame 7"), "{}", status.message());
    }

    #[test]
    fn absent_fields_take_the_same_defaults_as_http() {
        let grpc =
            joint_move(&pb::JointMoveRequest { joints: vec![0.0; 6], duration: 2.0, ..Default::default() })
                .unwrap();
        let http: crate::api::wire::JointMoveBody =
            serde_json::from_str(r#"{"joints": [0, 0, 0, 0, 0, 0], "duration": 2}"#).unwrap();
        assert_eq!(grpc, http.to_request());
    }
}
