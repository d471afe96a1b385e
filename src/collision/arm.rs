//! The arm's own collision shapes: one capsule per link housing and tube, in the model's
//! modified-DH link frames, so they follow the calibration (the frames come from the model's
//! table) and every joint (docs/collision.md, "The arm").
//!
//! The layout follows MuJoCo Menagerie's UR5e and UR10e collision capsules
//! (`universal_robots_ur5e/ur5e.xml` @ 1b428b0, `universal_robots_ur10e/ur10e.xml` @ 443fa4e):
//! the shoulder housing about the base axis; on the upper arm, the shoulder joint's housing
//! along its axis and the tube in the plane `shoulder_offset` from the base axis; on the
//! forearm, the elbow housing between the two planes and the tube in the plane
//! `elbow_offset`; each wrist's housing along its own axis. The offsets are those of
//! Universal Robots' ROS 2 description (`config/<model>/physical_parameters.yaml` @ 2221ec0,
//! applied along the joint axis as `urdf/ur_macro.xacro` does); the radii are Menagerie's for
//! the UR5e and UR10e, used for the CB3 arm of the same size (UR5, UR10) and for the UR16e
//! (whose base, shoulder and wrists are the UR10e's meshes). The UR3 and UR3e radii are
//! estimated from the data sheets' outline (base Ø128 mm, wrists Ø64 mm) and should be
//! replaced by measured ones.

use nalgebra::Vector3;

use crate::model::RobotModel;

/// The arm's links, as the scene and the messages name them. Link `k` (1–6) moves with frame
/// `k`; the base (0) never moves.
pub const LINK_NAMES: [&str; 7] =
    ["base", "shoulder", "upper_arm", "forearm", "wrist_1", "wrist_2", "wrist_3"];

/// Link pairs never checked against each other. Adjacent links touch at their joint by
/// construction; the others are what the UR MoveIt configuration marks "Never"
/// (`ur_moveit_config/srdf/ur_macro.srdf.xacro`, Universal_Robots_ROS2_Driver @ 696e1a7:
/// `tool0`–`wrist_1`, `tool0`–`wrist_2`, `wrist_1`–`wrist_3`): the wrist's geometry keeps them
/// apart whatever the joints do; and `base`–`upper_arm` (ROS-Industrial's
/// `ur5e_moveit_config/config/ur5e.srdf` @ c234aca: the shoulder joint's housing sits on the
/// base's top, and the shoulder joint's range keeps the tube off it). Everything else is checked (the wrist folded into the base,
/// the forearm into the shoulder). Flange-mounted objects are not checked against `wrist_3`,
/// the link they are mounted on.
pub const ALLOWED_LINK_PAIRS: [(usize, usize); 8] =
    [(0, 1), (0, 2), (1, 2), (2, 3), (3, 4), (4, 5), (5, 6), (4, 6)];

/// Per-model dimensions the capsules need beyond the DH table (m).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Housings {
    /// Axial position of the upper arm's tube from the base axis (`shoulder_offset`).
    shoulder_offset: f64,
    /// Axial position of the forearm's tube (`elbow_offset`).
    elbow_offset: f64,
    /// Radii: base, shoulder, shoulder joint housing, upper-arm tube, elbow housing, forearm
    /// tube, wrist 1, wrist 2, wrist 3.
    radii: [f64; 9],
}

const UR10E_RADII: [f64; 9] = [0.075, 0.078, 0.078, 0.06, 0.058, 0.043, 0.05, 0.046, 0.046];
const UR5E_RADII: [f64; 9] = [0.06, 0.06, 0.06, 0.05, 0.055, 0.038, 0.04, 0.04, 0.04];
const UR3_RADII: [f64; 9] = [0.064, 0.045, 0.045, 0.04, 0.04, 0.032, 0.032, 0.032, 0.032];

fn housings(model: &RobotModel) -> Housings {
    let family = model.name().trim_end_matches("-coppeliasim");
    let (shoulder_offset, elbow_offset, radii) = match family {
        "ur3" => (0.1198, 0.0275, UR3_RADII),
        "ur5" => (0.13585, 0.0165, UR5E_RADII),
        "ur10" => (0.220941, 0.049042, UR10E_RADII),
        "ur3e" => (0.120, 0.027, UR3_RADII),
        "ur5e" => (0.138, 0.007, UR5E_RADII),
        "ur16e" => (0.176, 0.040, UR10E_RADII),
        // ur10e, and any model added later until it has its own row.
        _ => (0.1762, 0.0393, UR10E_RADII),
    };
    Housings { shoulder_offset, elbow_offset, radii }
}

/// One capsule of the arm, in its link's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkCapsule {
    /// Link index into [`LINK_NAMES`] (0: base frame, k: modified-DH frame k).
    pub link: usize,
    /// Segment ends in the link frame (m).
    pub a: Vector3<f64>,
    /// The other end (m).
    pub b: Vector3<f64>,
    /// Radius (m).
    pub radius: f64,
}

/// Most capsules an arm has.
pub const ARM_CAPSULES: usize = 9;

/// The arm's capsules for `model`, in link frames.
pub fn link_capsules(model: &RobotModel) -> [LinkCapsule; ARM_CAPSULES] {
    let g = model.spec().geometry;
    let h = housings(model);
    let r = h.radii;
    let capsule = |link, a: [f64; 3], b: [f64; 3], radius| LinkCapsule {
        link,
        a: Vector3::from(a),
        b: Vector3::from(b),
        radius,
    };
    // Frames 2–4 sit `d4` along the (parallel) joint axes from the base axis, so a plane at
    // axial position `s` is `z = s − d4` in them (docs/collision.md, "The arm").
    let upper_plane = h.shoulder_offset - g.d4;
    let forearm_plane = h.elbow_offset - g.d4;
    [
        // Base: the column up to the shoulder housing (frame 0).
        capsule(0, [0.0, 0.0, 0.0], [0.0, 0.0, g.d1 - r[1]], r[0]),
        // Shoulder: the housing about the base axis at the shoulder's height (frame 1).
        capsule(1, [0.0, 0.0, -0.4 * r[1]], [0.0, 0.0, 0.4 * r[1]], r[1]),
        // Upper arm: the shoulder joint's housing along its axis, then the tube (frame 2).
        capsule(2, [0.0, 0.0, 0.25 * h.shoulder_offset - g.d4], [0.0, 0.0, upper_plane + 0.4 * r[2]], r[2]),
        capsule(2, [0.0, 0.0, upper_plane], [g.a2, 0.0, upper_plane], r[3]),
        // Forearm: the elbow housing between the two planes, then the tube (frame 3).
        capsule(3, [0.0, 0.0, forearm_plane], [0.0, 0.0, upper_plane], r[4]),
        capsule(3, [0.0, 0.0, forearm_plane], [g.a3, 0.0, forearm_plane], r[5]),
        // Wrist 1: from the forearm's plane to its centre (frame 4).
        capsule(4, [0.0, 0.0, forearm_plane], [0.0, 0.0, 0.0], r[6]),
        // Wrist 2: along its axis from wrist 1's centre to wrist 3's axis (frame 5).
        capsule(5, [0.0, 0.0, -g.d5], [0.0, 0.0, 0.0], r[7]),
        // Wrist 3: its housing to the flange face (frame 6).
        capsule(6, [0.0, 0.0, 0.0], [0.0, 0.0, g.d6 - r[8]], r[8]),
    ]
}
