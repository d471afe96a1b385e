//! Every UR model against an independent standard-DH computation of its published table.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::f64::consts::PI;

use proptest::prelude::*;
use urmotion::kinematics::{Joints, forward};
use urmotion::model::{MODELS, RobotModel};

/// UR's standard-DH table (d, a per joint), written out from the data sheets, not taken
/// from the catalog, so that a typo in either shows up.
const PUBLISHED: &[(&str, [f64; 6], [f64; 6])] = &[
    ("ur3", [0.1519, 0.0, 0.0, 0.11235, 0.08535, 0.0819], [0.0, -0.24365, -0.21325, 0.0, 0.0, 0.0]),
    ("ur5", [0.089159, 0.0, 0.0, 0.10915, 0.09465, 0.0823], [0.0, -0.425, -0.39225, 0.0, 0.0, 0.0]),
    ("ur10", [0.1273, 0.0, 0.0, 0.163941, 0.1157, 0.0922], [0.0, -0.612, -0.5723, 0.0, 0.0, 0.0]),
    ("ur3e", [0.15185, 0.0, 0.0, 0.13105, 0.08535, 0.0921], [0.0, -0.24355, -0.2132, 0.0, 0.0, 0.0]),
    ("ur5e", [0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996], [0.0, -0.425, -0.3922, 0.0, 0.0, 0.0]),
    ("ur10e", [0.1807, 0.0, 0.0, 0.17415, 0.11985, 0.11655], [0.0, -0.6127, -0.57155, 0.0, 0.0, 0.0]),
    ("ur16e", [0.1807, 0.0, 0.0, 0.17415, 0.11985, 0.11655], [0.0, -0.4784, -0.36, 0.0, 0.0, 0.0]),
];

#[test]
fn every_real_robot_model_is_published() {
    for spec in MODELS.iter().filter(|s| s.theta_offset == [0.0; 6]) {
        assert!(
            PUBLISHED.iter().any(|(name, ..)| *name == spec.name),
            "{} has no published table here",
            spec.name
        );
    }
    assert_eq!(PUBLISHED.len(), 7);
}

#[test]
fn rtde_md_sanity_values_for_the_ur10() {
    // docs/protocols.md, RTDE §11: tool flange at q = 0 and at the home pose.
    let model = RobotModel::ur10();
    let at_zero = forward(&model, &Joints::zeros());
    assert!((at_zero.position - nalgebra::Vector3::new(-1.1843, -0.256141, 0.0116)).norm() < 1e-12);
    let home = forward(&model, &Joints::from(model.home()));
    assert!((home.position - nalgebra::Vector3::new(-0.688, -0.163941, 0.6471)).norm() < 1e-12);
    assert!((home.rotation.angle() - PI).abs() < 1e-9, "the home flange is a rotation by π");
}

proptest! {
    #[test]
    fn modified_dh_matches_standard_dh(q in prop::array::uniform6(-2.0 * PI..2.0 * PI)) {
        for (name, d, a) in PUBLISHED {
            let model = RobotModel::named(name).unwrap();
            let pose = forward(&model, &Joints::from(q));
            let t = common::standard_dh_frames(d, a, &q)[6];
            let position = t.fixed_view::<3, 1>(0, 3);
            let rotation = t.fixed_view::<3, 3>(0, 0);
            prop_assert!((pose.position - position).norm() < 1e-12, "{name}: {} vs {}", pose.position, position);
            prop_assert!((pose.rotation.matrix() - rotation).norm() < 1e-12, "{name}");
        }
    }
}
