//! Arbitrary bytes as move-request bodies, through the same parsing, goal resolution (relative
//! and tool-frame targets, the IK of a joint move to a pose) and validation the HTTP API runs
//! before anything moves: no panic, and whatever is accepted is finite and in range.
#![no_main]

use libfuzzer_sys::fuzz_target;
use urmotion::api::extract::parse_json;
use urmotion::api::wire::{JointMoveBody, MoveBody};
use urmotion::kinematics::Joints;
use urmotion::model::RobotModel;
use urmotion::session::goal::resolve;
use urmotion::session::{MoveRequest, MoveTarget, validate_request};

fn check(model: &RobotModel, request: &MoveRequest) {
    if validate_request(model, request).is_ok() {
        assert!(request.duration.is_finite() && request.duration > 0.0);
        match request.target {
            MoveTarget::Pose { position, .. } => assert!(position.iter().all(|v| v.is_finite())),
            MoveTarget::Joints(q) => assert!(q.iter().all(|v| v.is_finite())),
        }
    }
}

fuzz_target!(|data: &[u8]| {
    let model = RobotModel::ur10();
    let here = Joints::from(model.home());
    if let Ok(body) = parse_json::<MoveBody>(data) {
        if let Ok(target) = body.goal().and_then(|goal| resolve(&model, &goal, &here)) {
            check(&model, &body.to_request(target));
        }
    }
    if let Ok(body) = parse_json::<JointMoveBody>(data) {
        if let Ok(target) = body.goal().and_then(|goal| resolve(&model, &goal, &here)) {
            check(&model, &body.to_request(target));
        }
    }
});
