//! Arbitrary bytes as move-request bodies, through the same parsing and validation the HTTP
//! API runs before anything moves: no panic, and whatever is accepted is finite and in range.
#![no_main]

use libfuzzer_sys::fuzz_target;
use urmotion::api::extract::parse_json;
use urmotion::api::wire::{JointMoveBody, MoveBody};
use urmotion::model::RobotModel;
use urmotion::session::validate_request;

fuzz_target!(|data: &[u8]| {
    let model = RobotModel::ur10();
    if let Ok(body) = parse_json::<MoveBody>(data) {
        if let Ok(request) = body.to_request() {
            if validate_request(&model, &request).is_ok() {
                assert!(request.duration.is_finite() && request.duration > 0.0);
            }
        }
    }
    if let Ok(body) = parse_json::<JointMoveBody>(data) {
        let request = body.to_request();
        if validate_request(&model, &request).is_ok() {
            assert!(request.duration.is_finite() && request.duration > 0.0);
        }
    }
});
