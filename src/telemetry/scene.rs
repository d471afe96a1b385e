//! `/urmotion/{robot}/scene` (`foxglove.SceneUpdate`): the arm drawn from its DH table and the
//! path of the latest move, for Foxglove's 3D panel. Each link is a line fixed in its joint
//! frame (frame-locked to `/tf`), from the frame's origin to the next one's: in modified DH
//! that offset does not depend on the joints (`kinematics::forward::link_offset`), so the
//! scene is sent once and the frames move it.

use nalgebra::Vector3;

use foxglove::messages::{
    Color, CubePrimitive, CylinderPrimitive, LinePrimitive, Point3, Pose, Quaternion, SceneEntity,
    SceneEntityDeletion, SceneUpdate, SpherePrimitive, line_primitive, scene_entity_deletion,
};

use super::channels::{encode_foxglove, frame};
use crate::kinematics::forward::{link_offset, tcp_offset};
use crate::kinematics::{EffectorPose, forward};
use crate::model::RobotModel;
use crate::session::MoveTarget;

const LINK_COLOR: Color = Color { r: 0.35, g: 0.55, b: 0.8, a: 1.0 };
const JOINT_COLOR: Color = Color { r: 0.2, g: 0.2, b: 0.25, a: 1.0 };
const PATH_COLOR: Color = Color { r: 1.0, g: 0.5, b: 0.05, a: 1.0 };
const OBJECT_COLOR: Color = Color { r: 0.55, g: 0.55, b: 0.5, a: 0.8 };
const ATTACHED_COLOR: Color = Color { r: 0.85, g: 0.65, b: 0.2, a: 0.9 };
/// How far a plane is drawn each way (m): a thin square.
const PLANE_EXTENT: f64 = 3.0;
/// Drawn link thickness and joint size (m): about a UR10's.
const LINK_THICKNESS: f64 = 0.06;
const JOINT_SIZE: f64 = 0.1;

fn identity() -> Option<Pose> {
    Some(Pose {
        position: Some(foxglove::messages::Vector3 { x: 0.0, y: 0.0, z: 0.0 }),
        orientation: Some(Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }),
    })
}

fn point(v: &Vector3<f64>) -> Point3 {
    Point3 { x: v.x, y: v.y, z: v.z }
}

fn line(points: Vec<Point3>, color: Color, thickness: f64) -> LinePrimitive {
    LinePrimitive {
        r#type: line_primitive::Type::LineStrip as i32,
        pose: identity(),
        thickness,
        scale_invariant: false,
        points,
        color: Some(color),
        ..LinePrimitive::default()
    }
}

/// The arm's links: entity `link{j}` in frame `{robot}/link{j}` (`base` for 0), a line to the
/// next frame's origin (the TCP after link 6) with the joint drawn at its start.
pub fn arm_scene(robot: &str, model: &RobotModel) -> Vec<u8> {
    let entities = (0..=6)
        .map(|j| {
            let offset = if j < 6 { link_offset(model, j) } else { tcp_offset(model) };
            let frame_id = if j == 0 { frame(robot, "base") } else { frame(robot, &format!("link{j}")) };
            SceneEntity {
                frame_id,
                id: format!("{robot}/link{j}"),
                frame_locked: true,
                lines: vec![line(vec![point(&Vector3::zeros()), point(&offset)], LINK_COLOR, LINK_THICKNESS)],
                spheres: if j == 0 {
                    Vec::new()
                } else {
                    vec![SpherePrimitive {
                        pose: identity(),
                        size: Some(foxglove::messages::Vector3 {
                            x: JOINT_SIZE,
                            y: JOINT_SIZE,
                            z: JOINT_SIZE,
                        }),
                        color: Some(JOINT_COLOR),
                    }]
                },
                ..SceneEntity::default()
            }
        })
        .collect();
    encode_foxglove(&SceneUpdate { deletions: Vec::new(), entities })
}

/// The TCP positions a move passes through, from `start`: its waypoints in order (for joint
/// moves, the TCP at each joint waypoint). Straight between them for Cartesian paths (blends
/// round the corners); a joint move's TCP curves between its points.
pub fn path_points(model: &RobotModel, start: &EffectorPose, target: &MoveTarget) -> Vec<Vector3<f64>> {
    let mut points = vec![start.position];
    match target {
        MoveTarget::Pose { position, .. } => points.push(*position),
        MoveTarget::Poses { waypoints, .. } => points.extend(waypoints.iter().map(|w| w.position)),
        MoveTarget::Joints(q) => points.push(forward(model, q).position),
        MoveTarget::JointWaypoints { waypoints, .. } => {
            points.extend(waypoints.iter().map(|q| forward(model, q).position));
        }
    }
    points
}

/// Entity `path` in `{robot}/base`: the planned path of the latest move.
pub fn path_scene(robot: &str, points: &[Vector3<f64>]) -> Vec<u8> {
    let entity = SceneEntity {
        frame_id: frame(robot, "base"),
        id: format!("{robot}/path"),
        lines: vec![line(points.iter().map(point).collect(), PATH_COLOR, 0.01)],
        ..SceneEntity::default()
    };
    encode_foxglove(&SceneUpdate { deletions: Vec::new(), entities: vec![entity] })
}

fn pose_of(iso: &nalgebra::Isometry3<f64>) -> Option<Pose> {
    let q = iso.rotation.quaternion();
    let t = iso.translation.vector;
    Some(Pose {
        position: Some(foxglove::messages::Vector3 { x: t.x, y: t.y, z: t.z }),
        orientation: Some(Quaternion { x: q.i, y: q.j, z: q.k, w: q.w }),
    })
}

fn size(x: f64, y: f64, z: f64) -> Option<foxglove::messages::Vector3> {
    Some(foxglove::messages::Vector3 { x, y, z })
}

/// The scene's objects (docs/collision.md): entity `{robot}/object/{name}` each, in
/// `{robot}/base` for fixed ones and frame-locked to `{robot}/link6` (placed through the
/// flange) for mounted ones; the objects in `gone` are deleted.
pub fn objects_scene(
    robot: &str,
    model: &RobotModel,
    scene: &crate::collision::Scene,
    gone: &[String],
) -> Vec<u8> {
    use crate::collision::{Placement, Shape};
    let entities = scene
        .objects()
        .iter()
        .map(|object| {
            let (frame_id, pose, color) = match object.placement {
                Placement::World(p) => (frame(robot, "base"), p, OBJECT_COLOR),
                Placement::Flange(p) => (frame(robot, "link6"), model.flange_in_frame6() * p, ATTACHED_COLOR),
            };
            let mut entity = SceneEntity {
                frame_id,
                id: format!("{robot}/object/{}", object.name),
                frame_locked: matches!(object.placement, Placement::Flange(_)),
                ..SceneEntity::default()
            };
            let color = Some(color);
            match object.shape {
                Shape::Box { size: s } => entity.cubes.push(CubePrimitive {
                    pose: pose_of(&pose),
                    size: size(s[0], s[1], s[2]),
                    color,
                }),
                Shape::Sphere { radius } => entity.spheres.push(SpherePrimitive {
                    pose: pose_of(&pose),
                    size: size(2.0 * radius, 2.0 * radius, 2.0 * radius),
                    color,
                }),
                Shape::Cylinder { radius, length } => entity.cylinders.push(CylinderPrimitive {
                    pose: pose_of(&pose),
                    size: size(2.0 * radius, 2.0 * radius, length),
                    bottom_scale: 1.0,
                    top_scale: 1.0,
                    color,
                }),
                Shape::Capsule { radius, length } => {
                    entity.cylinders.push(CylinderPrimitive {
                        pose: pose_of(&pose),
                        size: size(2.0 * radius, 2.0 * radius, length),
                        bottom_scale: 1.0,
                        top_scale: 1.0,
                        color,
                    });
                    for end in [-0.5, 0.5] {
                        let at = pose * nalgebra::Translation3::new(0.0, 0.0, end * length);
                        entity.spheres.push(SpherePrimitive {
                            pose: pose_of(&at),
                            size: size(2.0 * radius, 2.0 * radius, 2.0 * radius),
                            color,
                        });
                    }
                }
                Shape::Plane { normal, offset } => {
                    // A thin square on the plane, its solid side below it.
                    let n = nalgebra::Vector3::from(normal);
                    let rotation = nalgebra::UnitQuaternion::rotation_between(&nalgebra::Vector3::z(), &n)
                        .unwrap_or_else(|| {
                            nalgebra::UnitQuaternion::from_axis_angle(
                                &nalgebra::Vector3::x_axis(),
                                std::f64::consts::PI,
                            )
                        });
                    let at = nalgebra::Isometry3::from_parts(
                        nalgebra::Translation3::from(n * offset - n * 0.0005),
                        rotation,
                    );
                    entity.cubes.push(CubePrimitive {
                        pose: pose_of(&at),
                        size: size(2.0 * PLANE_EXTENT, 2.0 * PLANE_EXTENT, 0.001),
                        color,
                    });
                }
            }
            entity
        })
        .collect();
    let deletions = gone
        .iter()
        .map(|name| SceneEntityDeletion {
            timestamp: None,
            r#type: scene_entity_deletion::Type::MatchingId as i32,
            id: format!("{robot}/object/{name}"),
        })
        .collect();
    encode_foxglove(&SceneUpdate { deletions, entities })
}
