//! The scene of one robot: named objects fixed in the base frame or mounted on the flange, the
//! clearance every check keeps (`padding`) and the pairs that may touch. Data only; checked
//! when built, so a scene that exists is valid (docs/collision.md, "The scene").

use nalgebra::{Isometry3, Vector3};

use super::arm::LINK_NAMES;
use super::shape::Shape;

/// The clearance every check keeps unless the scene says otherwise (m).
pub const DEFAULT_PADDING: f64 = 0.01;
/// Most objects a scene holds: the control loop checks every one each tick (docs/collision.md,
/// "In the loop"), so the number bounds its work.
pub const MAX_OBJECTS: usize = 64;
/// Most objects mounted on the flange (each is checked against every link and fixed object).
pub const MAX_MOUNTED: usize = 8;
/// Longest object name (bytes).
pub const MAX_NAME: usize = 64;
/// Largest size, radius or length an object may have (m): a cell, not a planet.
pub const MAX_EXTENT: f64 = 100.0;

/// Where an object is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Placement {
    /// Fixed, at this pose in the base frame.
    World(Isometry3<f64>),
    /// Mounted on the flange (a gripper, a grasped part), at this pose in the flange frame.
    Flange(Isometry3<f64>),
}

/// One object of the scene.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneObject {
    /// Unique within the scene.
    pub name: String,
    /// Its shape.
    pub shape: Shape,
    /// Where it is.
    pub placement: Placement,
}

/// A field of a scene that is wrong, and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field}: {problem}")]
pub struct SceneError {
    /// Path of the field (`objects[2].size`).
    pub field: String,
    /// What is wrong and what would be right.
    pub problem: String,
}

fn error(field: impl Into<String>, problem: impl Into<String>) -> SceneError {
    SceneError { field: field.into(), problem: problem.into() }
}

/// A checked scene.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    objects: Vec<SceneObject>,
    padding: f64,
    allowed: Vec<(String, String)>,
}

impl Default for Scene {
    /// The mounting surface: the plane `z = 0` of the base frame, named `floor`.
    fn default() -> Self {
        Self {
            objects: vec![SceneObject {
                name: "floor".to_owned(),
                shape: Shape::Plane { normal: [0.0, 0.0, 1.0], offset: 0.0 },
                placement: Placement::World(Isometry3::identity()),
            }],
            padding: DEFAULT_PADDING,
            allowed: Vec::new(),
        }
    }
}

impl Scene {
    /// A scene of `objects`, checked: names unique and not a link's, sizes positive and finite,
    /// planes with a non-zero normal (kept unit) and not mounted, `padding` finite and not
    /// negative, every allowed pair naming a link or an object.
    pub fn new(
        objects: Vec<SceneObject>,
        padding: f64,
        allowed: Vec<(String, String)>,
    ) -> Result<Self, SceneError> {
        if !(padding.is_finite() && (0.0..=1.0).contains(&padding)) {
            return Err(error(
                "padding",
                format!("{padding} is not a clearance in metres; give a value in [0, 1], 0.01 by default"),
            ));
        }
        if objects.len() > MAX_OBJECTS {
            return Err(error(
                "objects",
                format!("{} objects; a scene holds at most {MAX_OBJECTS}", objects.len()),
            ));
        }
        let mut checked = Vec::with_capacity(objects.len());
        for (i, object) in objects.into_iter().enumerate() {
            let object = check_object(object, &format!("objects[{i}]"))?;
            if checked.iter().any(|o: &SceneObject| o.name == object.name) {
                return Err(error(
                    format!("objects[{i}].name"),
                    format!("'{}' is taken by another object; names are unique", object.name),
                ));
            }
            checked.push(object);
        }
        let mounted = checked.iter().filter(|o| matches!(o.placement, Placement::Flange(_))).count();
        if mounted > MAX_MOUNTED {
            return Err(error(
                "objects",
                format!("{mounted} objects are mounted on the flange; at most {MAX_MOUNTED}"),
            ));
        }
        let scene = Self { objects: checked, padding, allowed: Vec::new() };
        let mut pairs = Vec::with_capacity(allowed.len());
        for (i, (a, b)) in allowed.into_iter().enumerate() {
            for (k, name) in [&a, &b].into_iter().enumerate() {
                if !scene.names(name) {
                    return Err(error(
                        format!("allowed_collisions[{i}][{k}]"),
                        format!(
                            "'{name}' is neither a link ({}) nor an object of the scene",
                            LINK_NAMES.join(", ")
                        ),
                    ));
                }
            }
            pairs.push((a, b));
        }
        Ok(Self { allowed: pairs, ..scene })
    }

    /// No objects at all (not even the floor).
    pub fn empty() -> Self {
        Self { objects: Vec::new(), padding: DEFAULT_PADDING, allowed: Vec::new() }
    }

    fn names(&self, name: &str) -> bool {
        LINK_NAMES.contains(&name) || self.objects.iter().any(|o| o.name == name)
    }

    /// The objects, in order.
    pub fn objects(&self) -> &[SceneObject] {
        &self.objects
    }

    /// The clearance every check keeps (m).
    pub fn padding(&self) -> f64 {
        self.padding
    }

    /// The pairs that may touch.
    pub fn allowed(&self) -> &[(String, String)] {
        &self.allowed
    }

    /// Whether `a` and `b` may touch.
    pub fn allows(&self, a: &str, b: &str) -> bool {
        self.allowed.iter().any(|(x, y)| (x == a && y == b) || (x == b && y == a))
    }

    /// This scene with `object` added; a name already there is refused.
    pub fn with_object(&self, object: SceneObject) -> Result<Self, SceneError> {
        let mut objects = self.objects.clone();
        objects.push(object);
        let field_index = objects.len() - 1;
        Self::new(objects, self.padding, self.allowed.clone()).map_err(|e| SceneError {
            field: e.field.replace(&format!("objects[{field_index}]"), "object"),
            ..e
        })
    }

    /// This scene without the object `name`, and its allowed pairs; `None` if it has none so
    /// named.
    pub fn without_object(&self, name: &str) -> Option<Self> {
        let index = self.objects.iter().position(|o| o.name == name)?;
        let mut objects = self.objects.clone();
        objects.remove(index);
        let allowed = self.allowed.iter().filter(|(a, b)| a != name && b != name).cloned().collect();
        Some(Self { objects, padding: self.padding, allowed })
    }
}

fn positive(value: f64, field: String) -> Result<(), SceneError> {
    if value.is_finite() && value > 0.0 && value <= MAX_EXTENT {
        Ok(())
    } else {
        Err(error(field, format!("{value} is not a positive length in metres (at most {MAX_EXTENT})")))
    }
}

fn check_object(mut object: SceneObject, at: &str) -> Result<SceneObject, SceneError> {
    let name = object.name.trim();
    if name.is_empty()
        || name.len() > MAX_NAME
        || !name.chars().all(|c| c.is_ascii_alphanumeric() || "_-.".contains(c))
    {
        return Err(error(
            format!("{at}.name"),
            format!("'{}' is not a name: 1 to {MAX_NAME} letters, digits, '_', '-' or '.'", object.name),
        ));
    }
    if LINK_NAMES.contains(&name) {
        return Err(error(format!("{at}.name"), format!("'{name}' is a link of the arm; pick another name")));
    }
    match &mut object.shape {
        Shape::Sphere { radius } => positive(*radius, format!("{at}.radius"))?,
        Shape::Capsule { radius, length } | Shape::Cylinder { radius, length } => {
            positive(*radius, format!("{at}.radius"))?;
            positive(*length, format!("{at}.length"))?;
        }
        Shape::Box { size } => {
            for (k, s) in size.iter().enumerate() {
                positive(*s, format!("{at}.size[{k}]"))?;
            }
        }
        Shape::Plane { normal, offset } => {
            let n = Vector3::from(*normal);
            let norm = n.norm();
            if !(norm.is_finite() && norm > 1e-9) {
                return Err(error(
                    format!("{at}.normal"),
                    format!("{normal:?} is not a direction; give a non-zero normal, e.g. [0, 0, 1]"),
                ));
            }
            if !(offset.is_finite() && offset.abs() <= MAX_EXTENT) {
                return Err(error(
                    format!("{at}.offset"),
                    format!("{offset} is not an offset in metres (at most {MAX_EXTENT} either way)"),
                ));
            }
            // Kept unit: `offset` is then a distance. A normal given with a length scales the
            // offset with it, as `n·x < offset` reads.
            *offset /= norm;
            *normal = (n / norm).into();
            if matches!(object.placement, Placement::Flange(_)) {
                return Err(error(
                    format!("{at}.attached_to"),
                    "a plane cannot be mounted on the flange; mount a box instead",
                ));
            }
        }
    }
    let pose = match object.placement {
        Placement::World(p) | Placement::Flange(p) => p,
    };
    let t = pose.translation.vector;
    if !(t.iter().all(|x| x.is_finite() && x.abs() <= MAX_EXTENT)
        && pose.rotation.coords.iter().all(|x| x.is_finite()))
    {
        return Err(error(
            format!("{at}.pose"),
            format!("the position {:?} is not finite or beyond {MAX_EXTENT} m", t.as_slice()),
        ));
    }
    object.name = name.to_owned();
    Ok(object)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sphere(name: &str, radius: f64) -> SceneObject {
        SceneObject {
            name: name.into(),
            shape: Shape::Sphere { radius },
            placement: Placement::World(Isometry3::translation(0.5, 0.0, 0.5)),
        }
    }

    #[test]
    fn bad_scenes_are_refused_naming_the_field() {
        type Case = (Vec<SceneObject>, f64, Vec<(String, String)>, &'static str);
        let cases: [Case; 6] = [
            (vec![sphere("a", 0.0)], 0.01, vec![], "objects[0].radius"),
            (vec![sphere("a", f64::NAN)], 0.01, vec![], "objects[0].radius"),
            (vec![sphere("a", 0.1), sphere("a", 0.1)], 0.01, vec![], "objects[1].name"),
            (vec![sphere("", 0.1)], 0.01, vec![], "objects[0].name"),
            (vec![sphere("a", 0.1)], -0.01, vec![], "padding"),
            (vec![sphere("a", 0.1)], 0.01, vec![("a".into(), "nothing".into())], "allowed_collisions[0][1]"),
        ];
        for (objects, padding, allowed, field) in cases {
            let e = Scene::new(objects, padding, allowed).expect_err(field);
            assert_eq!(e.field, field, "{e}");
        }
        let plane = SceneObject {
            name: "wall".into(),
            shape: Shape::Plane { normal: [0.0, 0.0, 0.0], offset: 0.0 },
            placement: Placement::World(Isometry3::identity()),
        };
        assert_eq!(
            Scene::new(vec![plane], 0.01, vec![]).expect_err("zero normal").field,
            "objects[0].normal"
        );
    }

    #[test]
    fn a_plane_normal_is_kept_unit_with_its_offset_scaled() {
        let plane = SceneObject {
            name: "wall".into(),
            shape: Shape::Plane { normal: [2.0, 0.0, 0.0], offset: 1.0 },
            placement: Placement::World(Isometry3::identity()),
        };
        let scene = Scene::new(vec![plane], 0.01, vec![]).expect("valid");
        assert_eq!(scene.objects()[0].shape, Shape::Plane { normal: [1.0, 0.0, 0.0], offset: 0.5 });
    }

    #[test]
    fn removing_an_object_drops_its_allowed_pairs() {
        let scene =
            Scene::new(vec![sphere("a", 0.1)], 0.01, vec![("a".into(), "wrist_3".into())]).expect("valid");
        assert!(scene.allows("wrist_3", "a"));
        let without = scene.without_object("a").expect("has a");
        assert!(without.objects().is_empty() && without.allowed().is_empty());
        assert!(scene.without_object("b").is_none());
    }
}
