//! The arm and its scene compiled for queries: every shape posed at given joints, and the
//! smallest clearance over every checked pair (docs/collision.md, "Which pairs").
//!
//! Shapes are indexed arm capsules first, then flange-mounted objects, then fixed ones. The
//! pairs checked: links that are not allowed to touch ([`ALLOWED_LINK_PAIRS`]); every moving
//! link against every fixed object (the base never moves, and the shoulder's capsule lies on
//! the base joint's axis, so neither moves relative to a fixed object and neither is checked
//! against them: an object overlapping them is how the arm is mounted); mounted objects against fixed ones and
//! against every link but `wrist_3`; minus the scene's allowed pairs.

use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};

use super::arm::{ALLOWED_LINK_PAIRS, ARM_CAPSULES, LINK_NAMES, LinkCapsule, link_capsules};
use super::scene::{Placement, Scene};
use super::shape::{Posed, Proximity, Shape, proximity};
use crate::kinematics::{Frames, Joints, forward::link_offset, forward_frames};
use crate::model::RobotModel;

/// What a shape is, for messages and the wire.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShapeKind {
    /// One of the arm's capsules.
    Link,
    /// Mounted on the flange.
    Attached,
    /// Fixed in the base frame.
    World,
}

impl ShapeKind {
    /// The wire name.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Link => "link",
            Self::Attached => "attached",
            Self::World => "world",
        }
    }
}

/// The closest checked pair at one configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Closest {
    /// Signed distance (m); `+∞` when nothing is checked.
    pub distance: f64,
    /// The pair, as indices into the world's shapes.
    pub pair: (usize, usize),
    /// The closest points, base frame (m).
    pub points: (Vector3<f64>, Vector3<f64>),
    /// The smallest distance of each class of pairs: `[against fixed objects, the arm and what
    /// it carries against itself]` (m; `+∞` for a class with no pair). A turn of the base moves
    /// no pair of the second class (the base and shoulder capsules lie on its axis).
    pub by_class: [f64; 2],
}

impl Closest {
    const NONE: Self = Self {
        distance: f64::INFINITY,
        pair: (0, 0),
        points: (Vector3::new(0.0, 0.0, 0.0), Vector3::new(0.0, 0.0, 0.0)),
        by_class: [f64::INFINITY; 2],
    };
}

/// The arm and a scene, ready to be checked.
#[derive(Debug, Clone)]
pub struct CollisionWorld {
    model: RobotModel,
    capsules: [LinkCapsule; ARM_CAPSULES],
    flange: Isometry3<f64>,
    /// Mounted objects: shape and pose in the flange frame.
    attached: Vec<(Shape, Isometry3<f64>)>,
    /// Fixed objects, posed once.
    fixed: Vec<Posed>,
    /// Names of shapes in index order.
    names: Vec<std::sync::Arc<str>>,
    kinds: Vec<ShapeKind>,
    /// The scene's shapes as given, in index order after the capsules.
    shapes: Vec<Shape>,
    pairs: Vec<(usize, usize)>,
    /// Each pair's class: 0 against a fixed object, 1 both moving with the arm.
    classes: Vec<usize>,
    padding: f64,
    /// `R_i`: how far any point moved by joint `i` can be from that joint's axis, whatever the
    /// other joints do (m): the motion bound's radii (sweep.rs).
    reach: [f64; 6],
}

/// Reused buffers of a query: the posed shapes.
#[derive(Debug, Clone)]
pub struct Posture {
    posed: Vec<Posed>,
    /// The pair closest last time, tried first (the broad phase prunes against it).
    hint: usize,
}

impl Posture {
    /// Buffers of no world yet (a placeholder while a sweep borrows the real ones).
    pub fn empty() -> Self {
        Self { posed: Vec::new(), hint: 0 }
    }
}

impl CollisionWorld {
    /// Compiles `scene` for `model` (with its calibration and TCP).
    pub fn new(model: &RobotModel, scene: &Scene) -> Self {
        Self::compile(model, scene, None)
    }

    /// Only the pairs of `scene` that involve one of the objects named in `watched`: what the
    /// loop watches for objects added during a move (the arm and every mounted object against
    /// them, and them against the rest).
    pub fn watching(model: &RobotModel, scene: &Scene, watched: &[String]) -> Self {
        Self::compile(model, scene, Some(watched))
    }

    fn compile(model: &RobotModel, scene: &Scene, watched: Option<&[String]>) -> Self {
        let capsules = link_capsules(model);
        let flange = model.flange_in_frame6();
        let mut names: Vec<std::sync::Arc<str>> =
            capsules.iter().map(|c| std::sync::Arc::from(LINK_NAMES[c.link])).collect();
        let mut kinds = vec![ShapeKind::Link; ARM_CAPSULES];
        let mut attached = Vec::new();
        let mut fixed = Vec::new();
        let mut shapes = Vec::new();
        // Mounted first, then fixed: the index order.
        for object in scene.objects() {
            if let Placement::Flange(pose) = object.placement {
                attached.push((object.shape, pose));
                names.push(object.name.as_str().into());
                kinds.push(ShapeKind::Attached);
                shapes.push(object.shape);
            }
        }
        for object in scene.objects() {
            if let Placement::World(pose) = object.placement {
                fixed.push(Posed::place(&object.shape, &pose));
                names.push(object.name.as_str().into());
                kinds.push(ShapeKind::World);
                shapes.push(object.shape);
            }
        }
        let link_of = |i: usize| (i < ARM_CAPSULES).then(|| capsules[i].link);
        let mut pairs = Vec::new();
        let n = names.len();
        for i in 0..n {
            for j in (i + 1)..n {
                if scene.allows(&names[i], &names[j]) {
                    continue;
                }
                if let Some(watched) = watched {
                    let watches =
                        |k: usize| kinds[k] != ShapeKind::Link && watched.iter().any(|w| **w == *names[k]);
                    if !(watches(i) || watches(j)) {
                        continue;
                    }
                }
                let keep = match (kinds[i], kinds[j]) {
                    (ShapeKind::Link, ShapeKind::Link) => {
                        let (a, b) = (capsules[i].link, capsules[j].link);
                        a != b && !ALLOWED_LINK_PAIRS.contains(&(a.min(b), a.max(b)))
                    }
                    (ShapeKind::Link, ShapeKind::World) => link_of(i).is_some_and(|link| link >= 2),
                    (ShapeKind::Link, ShapeKind::Attached) => link_of(i) != Some(6),
                    (ShapeKind::Attached, ShapeKind::World) => true,
                    _ => false,
                };
                if keep {
                    pairs.push((i, j));
                }
            }
        }
        let reach = motion_radii(model, &capsules, &flange, &attached);
        let classes = pairs
            .iter()
            .map(|&(i, j)| usize::from(kinds[i] != ShapeKind::World && kinds[j] != ShapeKind::World))
            .collect();
        Self {
            classes,
            model: *model,
            capsules,
            flange,
            attached,
            fixed,
            names,
            kinds,
            shapes,
            pairs,
            padding: scene.padding(),
            reach,
        }
    }

    /// The same world holding a clearance of `padding` instead (m).
    pub fn with_padding(&self, padding: f64) -> Self {
        Self { padding, ..self.clone() }
    }

    /// The model it was compiled for.
    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    /// The clearance every check keeps (m).
    pub fn padding(&self) -> f64 {
        self.padding
    }

    /// The motion bound of travels `|Δq_i|` (rad) for each class of pairs (m): `Σ_i |Δq_i|·R_i`
    /// against fixed objects; the same without joint 1 for the arm against itself (the base
    /// joint turns every moving shape together, and the base and shoulder capsules lie on its
    /// axis, so it changes no distance between them).
    pub fn bounds(&self, travel: &Joints) -> [f64; 2] {
        let world: f64 = (0..6).map(|i| travel[i].abs() * self.reach[i]).sum();
        [world, world - travel[0].abs() * self.reach[0]]
    }

    /// The motion bound's radii `R_i` (m per rad).
    pub fn reach(&self) -> &[f64; 6] {
        &self.reach
    }

    /// Shape `i`'s name (a link's, or the object's).
    pub fn name(&self, i: usize) -> &str {
        &self.names[i]
    }

    /// The same, shared (a sample carries it without allocating).
    pub fn shared_name(&self, i: usize) -> std::sync::Arc<str> {
        self.names[i].clone()
    }

    /// Shape `i`'s kind.
    pub fn kind(&self, i: usize) -> ShapeKind {
        self.kinds[i]
    }

    /// Shape `i`'s link, for the arm's capsules.
    pub fn link(&self, i: usize) -> Option<&'static str> {
        (i < ARM_CAPSULES).then(|| LINK_NAMES[self.capsules[i].link])
    }

    /// A pair as a message names it: `wrist_3 and box 'fixture'`.
    pub fn describe(&self, pair: (usize, usize)) -> String {
        let one = |i: usize| match self.kinds[i] {
            ShapeKind::Link => self.names[i].to_string(),
            ShapeKind::Attached => {
                format!("mounted {} '{}'", self.shapes[i - ARM_CAPSULES].type_name(), self.names[i])
            }
            ShapeKind::World => format!("{} '{}'", self.shapes[i - ARM_CAPSULES].type_name(), self.names[i]),
        };
        format!("{} and {}", one(pair.0), one(pair.1))
    }

    /// Fresh buffers for queries on this world.
    pub fn posture(&self) -> Posture {
        Posture { posed: Vec::with_capacity(self.names.len()), hint: 0 }
    }

    /// Poses every shape at joints `q` into `posture` (no allocation once sized).
    pub fn pose(&self, q: &Joints, posture: &mut Posture) {
        let frames = forward_frames(&self.model, q);
        self.pose_frames(&frames, posture);
    }

    fn pose_frames(&self, frames: &Frames, posture: &mut Posture) {
        posture.posed.clear();
        for c in &self.capsules {
            let (r, o) = if c.link == 0 {
                (Matrix3::identity(), Vector3::zeros())
            } else {
                (frames.rotations[c.link - 1], frames.origins[c.link - 1])
            };
            posture.posed.push(Posed::capsule(o + r * c.a, o + r * c.b, c.radius));
        }
        if !self.attached.is_empty() {
            let frame6 = Isometry3::from_parts(
                Translation3::from(frames.origins[5]),
                UnitQuaternion::from_matrix(&frames.rotations[5]),
            );
            let flange = frame6 * self.flange;
            for (shape, pose) in &self.attached {
                posture.posed.push(Posed::place(shape, &(flange * pose)));
            }
        }
        posture.posed.extend_from_slice(&self.fixed);
    }

    /// The closest checked pair of the shapes in `posture` (posed by [`pose`](Self::pose)):
    /// exact, with the pairs whose bounding balls are already farther than the best so far
    /// skipped.
    pub fn closest(&self, posture: &mut Posture) -> Closest {
        let posed = &posture.posed;
        let mut best = Closest::NONE;
        // Pruned against the best of its own class, so each class's minimum is exact too.
        let measure = |k: usize, best: &mut Closest| {
            let (i, j) = self.pairs[k];
            let class = self.classes[k];
            if posed[i].distance_lower_bound(&posed[j]) >= best.by_class[class] {
                return false;
            }
            let Proximity { distance, point_a, point_b } = proximity(&posed[i], &posed[j]);
            if distance < best.by_class[class] {
                best.by_class[class] = distance;
            }
            if distance < best.distance {
                best.distance = distance;
                best.pair = (i, j);
                best.points = (point_a, point_b);
                return true;
            }
            false
        };
        let hint = posture.hint.min(self.pairs.len().saturating_sub(1));
        if !self.pairs.is_empty() {
            measure(hint, &mut best);
        }
        let mut closest_index = hint;
        for k in 0..self.pairs.len() {
            if k != hint && measure(k, &mut best) {
                closest_index = k;
            }
        }
        posture.hint = closest_index;
        best
    }

    /// Poses and measures at `q`.
    pub fn check(&self, q: &Joints, posture: &mut Posture) -> Closest {
        self.pose(q, posture);
        self.closest(posture)
    }

    /// Every shape at the posture's joints, for the wire: index order.
    pub fn posed<'p>(&self, posture: &'p Posture) -> &'p [Posed] {
        &posture.posed
    }

    /// The scene's shape behind index `i` (not an arm capsule).
    pub fn object_shape(&self, i: usize) -> Option<&Shape> {
        i.checked_sub(ARM_CAPSULES).and_then(|k| self.shapes.get(k))
    }
}

/// `R_i` for each joint: the chain's lengths from joint `i`'s origin out to each link beyond
/// it, plus that link's farthest shape point from its own origin; the largest over the links
/// (docs/collision.md, "The continuous check").
fn motion_radii(
    model: &RobotModel,
    capsules: &[LinkCapsule; ARM_CAPSULES],
    flange: &Isometry3<f64>,
    attached: &[(Shape, Isometry3<f64>)],
) -> [f64; 6] {
    // Farthest point of each link's shapes from its frame's origin.
    let mut extent = [0.0f64; 7];
    for c in capsules {
        extent[c.link] = extent[c.link].max(c.a.norm().max(c.b.norm()) + c.radius);
    }
    for (shape, pose) in attached {
        let centre = flange.transform_point(&nalgebra::Point3::from(pose.translation.vector)).coords;
        extent[6] = extent[6].max(centre.norm() + shape.bounding_radius());
    }
    // |o_{k+1} − o_k| for frames k = 1..5 (fixed lengths of the chain).
    let length: [f64; 7] =
        std::array::from_fn(|k| if (1..6).contains(&k) { link_offset(model, k).norm() } else { 0.0 });
    std::array::from_fn(|i| {
        // Joint i (0-based) turns frames i+1..6.
        let mut best = 0.0f64;
        let mut along = 0.0;
        for k in (i + 1)..=6 {
            if k > i + 1 {
                along += length[k - 1];
            }
            best = best.max(along + extent[k]);
        }
        best
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_model_at_home_is_clear_of_itself_and_the_floor() {
        for name in crate::model::known_model_names() {
            let model = RobotModel::named(name).expect("known");
            let world = CollisionWorld::new(&model, &Scene::default());
            let mut posture = world.posture();
            let closest = world.check(&Joints::from(model.home()), &mut posture);
            assert!(
                closest.distance > world.padding(),
                "{name} at home: {} {:.4} m",
                world.describe(closest.pair),
                closest.distance
            );
        }
    }

    #[test]
    fn the_wrist_folded_into_the_base_is_a_self_collision() {
        // The pose: the flange 74 mm from the base axis, 50 mm up.
        let model = RobotModel::named("ur10e").expect("known");
        let world = CollisionWorld::new(&model, &Scene::empty());
        let q = Joints::from([1.843, 0.131, 2.812, 0.199, 2.87, -1.571]);
        let closest = world.check(&q, &mut world.posture());
        assert!(closest.distance < 0.0, "{} {}", world.describe(closest.pair), closest.distance);
    }
}
