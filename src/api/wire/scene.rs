//! The scene as JSON (HTTP, and `[[robot.object]]` in the TOML): objects in, objects and the
//! posed shapes of a check out (docs/http-api.md, "The scene").

use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::requests::PoseInput;
use super::views::matrix_rows;
use crate::collision::{
    Closest, CollisionWorld, Placement, Posed, Posture, Scene, SceneObject, Shape, ShapeKind,
};
use crate::session::SessionError;

/// One object as a client gives it: a `type` and its parameters, a `pose` in the base frame,
/// or `attached_to: "flange"` with its pose in the flange frame.
#[derive(Debug, Clone, Default, PartialEq, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"name": "fixture", "type": "box", "size": [0.2, 0.2, 0.3], "pose": {"position": [0.6, 0.0, 0.15]}}))]
pub struct ObjectInput {
    /// Unique in the scene: letters, digits, `_`, `-`, `.`.
    pub name: String,
    /// `box`, `sphere`, `cylinder`, `capsule` or `plane`.
    #[serde(rename = "type")]
    pub kind: String,
    /// Box: edge lengths along its x, y, z (m).
    #[schema(min_items = 3, max_items = 3)]
    pub size: Option<[f64; 3]>,
    /// Sphere, cylinder, capsule: radius (m).
    pub radius: Option<f64>,
    /// Cylinder: its length; capsule: the length between the caps' centres (m), along local z.
    pub length: Option<f64>,
    /// Plane: the normal out of the solid side (`n·x < offset` is solid).
    #[schema(min_items = 3, max_items = 3)]
    pub normal: Option<[f64; 3]>,
    /// Plane: the offset along the normal (m).
    pub offset: Option<f64>,
    /// Where its centre is: base frame, or the flange frame when attached. Default: the
    /// frame's origin.
    pub pose: Option<PoseInput>,
    /// `flange` to mount it on the arm.
    pub attached_to: Option<String>,
}

/// A whole scene as a client gives it (`PUT …/scene`).
#[derive(Debug, Clone, Default, PartialEq, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"objects": [{"name": "floor", "type": "plane", "normal": [0, 0, 1], "offset": 0}, {"name": "fixture", "type": "box", "size": [0.2, 0.2, 0.3], "pose": {"position": [0.6, 0.0, 0.15]}}], "padding": 0.01}))]
pub struct SceneInput {
    /// The objects; the floor is one of them only if listed.
    #[serde(default)]
    pub objects: Vec<ObjectInput>,
    /// The clearance every check keeps (m), 0.01 by default.
    pub padding: Option<f64>,
    /// Pairs (links or objects, by name) that may touch.
    #[serde(default)]
    pub allowed_collisions: Vec<[String; 2]>,
}

fn invalid(field: String, problem: impl Into<String>) -> SessionError {
    SessionError::invalid(field, problem)
}

impl ObjectInput {
    /// The object, its parameters checked against its type (the numbers are checked by
    /// [`Scene::new`]).
    pub fn to_object(&self, at: &str) -> Result<SceneObject, SessionError> {
        let given = [
            ("size", self.size.is_some()),
            ("radius", self.radius.is_some()),
            ("length", self.length.is_some()),
            ("normal", self.normal.is_some()),
            ("offset", self.offset.is_some()),
        ];
        let (shape, takes): (Shape, &[&str]) = match self.kind.as_str() {
            "box" => (Shape::Box { size: self.need(at, "size", self.size)? }, &["size"]),
            "sphere" => (Shape::Sphere { radius: self.need(at, "radius", self.radius)? }, &["radius"]),
            "cylinder" => (
                Shape::Cylinder {
                    radius: self.need(at, "radius", self.radius)?,
                    length: self.need(at, "length", self.length)?,
                },
                &["radius", "length"],
            ),
            "capsule" => (
                Shape::Capsule {
                    radius: self.need(at, "radius", self.radius)?,
                    length: self.need(at, "length", self.length)?,
                },
                &["radius", "length"],
            ),
            "plane" => (
                Shape::Plane {
                    normal: self.need(at, "normal", self.normal)?,
                    offset: self.offset.unwrap_or(0.0),
                },
                &["normal", "offset"],
            ),
            other => {
                return Err(invalid(
                    format!("{at}.type"),
                    format!("'{other}' is not a shape; give box, sphere, cylinder, capsule or plane"),
                ));
            }
        };
        if let Some((extra, _)) = given.iter().find(|(name, present)| *present && !takes.contains(name)) {
            return Err(invalid(
                format!("{at}.{extra}"),
                format!("a {} takes {}, not {extra}", self.kind, takes.join(" and ")),
            ));
        }
        let pose = match &self.pose {
            None => Isometry3::identity(),
            Some(pose) => {
                if matches!(shape, Shape::Plane { .. }) {
                    return Err(invalid(
                        format!("{at}.pose"),
                        "a plane is placed by its normal and offset, not a pose",
                    ));
                }
                let (position, rotation) = pose
                    .validate(&format!("{at}.pose"))
                    .map_err(|e| invalid(e.field.clone(), e.problem.clone()))?;
                let rotation = rotation.map(|r| UnitQuaternion::from_rotation_matrix(&r)).unwrap_or_default();
                Isometry3::from_parts(Translation3::from(position), rotation)
            }
        };
        let placement = match self.attached_to.as_deref() {
            None => Placement::World(pose),
            Some("flange") => Placement::Flange(pose),
            Some(other) => {
                return Err(invalid(
                    format!("{at}.attached_to"),
                    format!(
                        "'{other}' is not a mount; objects mount on the flange (\"flange\") or stay fixed (leave it out)"
                    ),
                ));
            }
        };
        Ok(SceneObject { name: self.name.clone(), shape, placement })
    }

    fn need<T: Copy>(&self, at: &str, field: &str, value: Option<T>) -> Result<T, SessionError> {
        value.ok_or_else(|| invalid(format!("{at}.{field}"), format!("a {} needs {field}", self.kind)))
    }
}

impl SceneInput {
    /// The scene, every field checked.
    pub fn to_scene(&self) -> Result<Scene, SessionError> {
        let objects = self
            .objects
            .iter()
            .enumerate()
            .map(|(i, o)| o.to_object(&format!("objects[{i}]")))
            .collect::<Result<Vec<_>, _>>()?;
        let allowed = self.allowed_collisions.iter().map(|[a, b]| (a.clone(), b.clone())).collect();
        Ok(Scene::new(objects, self.padding.unwrap_or(crate::collision::DEFAULT_PADDING), allowed)?)
    }
}

/// A pose as the scene echoes it: position and 3×3 row-major rotation (what `pose` takes back).
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct ObjectPoseView {
    /// Position (m).
    pub position: [f64; 3],
    /// Rotation, rows.
    pub rotation: [[f64; 3]; 3],
}

impl ObjectPoseView {
    fn of(pose: &Isometry3<f64>) -> Self {
        Self {
            position: pose.translation.vector.into(),
            rotation: matrix_rows(&pose.rotation.to_rotation_matrix()),
        }
    }
}

/// One object as the scene holds it (what `PUT …/scene` takes back).
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct ObjectView {
    /// Its name.
    pub name: String,
    /// Its type.
    #[serde(rename = "type")]
    pub kind: &'static str,
    /// Box edges (m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub size: Option<[f64; 3]>,
    /// Radius (m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub radius: Option<f64>,
    /// Length (m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub length: Option<f64>,
    /// Plane normal (unit).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub normal: Option<[f64; 3]>,
    /// Plane offset (m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub offset: Option<f64>,
    /// Its pose (base frame, or flange frame when attached); not for planes.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pose: Option<ObjectPoseView>,
    /// `flange` when mounted.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub attached_to: Option<&'static str>,
}

impl ObjectView {
    /// The view of `object`.
    pub fn new(object: &SceneObject) -> Self {
        let (pose, attached_to) = match object.placement {
            Placement::World(p) => (p, None),
            Placement::Flange(p) => (p, Some("flange")),
        };
        let mut view = Self {
            name: object.name.clone(),
            kind: object.shape.type_name(),
            size: None,
            radius: None,
            length: None,
            normal: None,
            offset: None,
            pose: Some(ObjectPoseView::of(&pose)),
            attached_to,
        };
        match object.shape {
            Shape::Box { size } => view.size = Some(size),
            Shape::Sphere { radius } => view.radius = Some(radius),
            Shape::Cylinder { radius, length } | Shape::Capsule { radius, length } => {
                view.radius = Some(radius);
                view.length = Some(length);
            }
            Shape::Plane { normal, offset } => {
                view.normal = Some(normal);
                view.offset = Some(offset);
                view.pose = None;
            }
        }
        view
    }
}

/// The scene in force.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct SceneView {
    /// The objects.
    pub objects: Vec<ObjectView>,
    /// The clearance every check keeps (m).
    pub padding: f64,
    /// Pairs that may touch.
    pub allowed_collisions: Vec<[String; 2]>,
    /// Advanced by every change.
    pub generation: u64,
}

impl SceneView {
    /// The view of `scene` at `generation`.
    pub fn new(scene: &Scene, generation: u64) -> Self {
        Self {
            objects: scene.objects().iter().map(ObjectView::new).collect(),
            padding: scene.padding(),
            allowed_collisions: scene.allowed().iter().map(|(a, b)| [a.clone(), b.clone()]).collect(),
            generation,
        }
    }
}

/// `POST …/scene/check`: joints to check (the arm's own when absent).
#[derive(Debug, Clone, Default, PartialEq, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"joints": [0.0, -1.57, 1.57, -1.57, -1.57, 0.0]}))]
pub struct CheckInput {
    /// Joint positions (rad); the arm's current ones when absent.
    #[schema(min_items = 6, max_items = 6)]
    pub joints: Option<[f64; 6]>,
}

/// The closest pair.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct ClosestView {
    /// One shape's name.
    pub a: String,
    /// The other's.
    pub b: String,
    /// Their closest points, base frame (m).
    pub points: [[f64; 3]; 2],
}

/// One shape at the checked joints, base frame.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct ShapeView {
    /// Its name (the link's, for the arm's capsules).
    pub name: String,
    /// `link`, `attached` or `world`.
    pub kind: &'static str,
    /// The link it belongs to, for link shapes.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub link: Option<&'static str>,
    /// `capsule`, `sphere`, `box`, `cylinder` or `plane`.
    #[serde(rename = "type")]
    pub shape: &'static str,
    /// Capsule: one end of its segment.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub a: Option<[f64; 3]>,
    /// Capsule: the other end.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub b: Option<[f64; 3]>,
    /// Sphere: its centre.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub center: Option<[f64; 3]>,
    /// Capsule, sphere, cylinder: radius (m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub radius: Option<f64>,
    /// Box: edges (m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub size: Option<[f64; 3]>,
    /// Cylinder: length (m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub length: Option<f64>,
    /// Box, cylinder: centre (m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub position: Option<[f64; 3]>,
    /// Box, cylinder: rotation, row-major (a cylinder's axis is its z column).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rotation: Option<[[f64; 3]; 3]>,
    /// Plane: unit normal.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub normal: Option<[f64; 3]>,
    /// Plane: offset (m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub offset: Option<f64>,
}

/// What `POST …/scene/check` answers.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct CheckView {
    /// Whether some checked pair is closer than `padding`.
    pub in_collision: bool,
    /// The smallest distance between any checked pair (m; ≤ 0 when they touch).
    pub clearance: Option<f64>,
    /// The scene's padding (m).
    pub padding: f64,
    /// The pair closest, when anything is checked.
    pub closest: Option<ClosestView>,
    /// The joints checked (rad).
    pub joints: [f64; 6],
    /// Every shape at those joints.
    pub shapes: Vec<ShapeView>,
}

impl CheckView {
    /// The answer of a check at `joints`.
    pub fn new(world: &CollisionWorld, posture: &Posture, closest: &Closest, joints: [f64; 6]) -> Self {
        let checked = closest.distance.is_finite();
        // −∞: a pair that could not be measured counts as touching.
        let in_collision = closest.distance < world.padding();
        let shapes =
            world.posed(posture).iter().enumerate().map(|(i, posed)| shape_view(world, i, posed)).collect();
        Self {
            in_collision,
            clearance: checked.then_some(closest.distance),
            padding: world.padding(),
            closest: checked.then(|| ClosestView {
                a: world.name(closest.pair.0).to_owned(),
                b: world.name(closest.pair.1).to_owned(),
                points: [closest.points.0.into(), closest.points.1.into()],
            }),
            joints,
            shapes,
        }
    }
}

fn shape_view(world: &CollisionWorld, i: usize, posed: &Posed) -> ShapeView {
    let kind = world.kind(i);
    let mut view = ShapeView {
        name: world.name(i).to_owned(),
        kind: kind.as_str(),
        link: world.link(i),
        shape: "capsule",
        a: None,
        b: None,
        center: None,
        radius: None,
        size: None,
        length: None,
        position: None,
        rotation: None,
        normal: None,
        offset: None,
    };
    let is_sphere = kind != ShapeKind::Link && matches!(world.object_shape(i), Some(Shape::Sphere { .. }));
    match *posed {
        Posed::Swept { a, radius, .. } if is_sphere => {
            view.shape = "sphere";
            view.center = Some(a.into());
            view.radius = Some(radius);
        }
        Posed::Swept { a, b, radius } => {
            view.a = Some(a.into());
            view.b = Some(b.into());
            view.radius = Some(radius);
        }
        Posed::HalfSpace { normal, offset } => {
            view.shape = "plane";
            view.normal = Some(normal.into());
            view.offset = Some(offset);
        }
        Posed::Box { pose, half } => {
            view.shape = "box";
            view.size = Some((half * 2.0).into());
            view.position = Some(pose.translation.vector.into());
            view.rotation = Some(matrix_rows(&pose.rotation.to_rotation_matrix()));
        }
        Posed::Cylinder { pose, radius, half_length } => {
            view.shape = "cylinder";
            view.radius = Some(radius);
            view.length = Some(2.0 * half_length);
            view.position = Some(pose.translation.vector.into());
            view.rotation = Some(matrix_rows(&pose.rotation.to_rotation_matrix()));
        }
    }
    view
}
