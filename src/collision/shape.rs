//! Shapes as data and the one pair query, `proximity(a, b)`: the signed distance between two
//! posed shapes and the closest points (docs/collision.md, "Geometry").
//!
//! Units: metres. A shape's own axis is its local z (capsule, cylinder), centred on its pose.
//! Capsules, spheres and planes, the arm's shapes and the common obstacles, take closed forms
//! (parry's segment–segment closest points for capsule pairs); every other pair goes to
//! parry's `contact`, whose signed distance is negative inside.

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use parry3d_f64::math::{Pose, Rotation, Vector};
use parry3d_f64::query::details::closest_points_segment_segment_with_locations_nD;
use parry3d_f64::shape::{Ball, Capsule, Cuboid, Cylinder, HalfSpace, SegmentPointLocation};

/// A shape in its own frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// A ball of `radius` about the origin.
    Sphere {
        /// Radius (m).
        radius: f64,
    },
    /// The points within `radius` of the segment `z ∈ [−length/2, length/2]`.
    Capsule {
        /// Radius (m).
        radius: f64,
        /// Length of the segment between the caps' centres (m).
        length: f64,
    },
    /// A box with edges `size` along x, y, z.
    Box {
        /// Edge lengths (m).
        size: [f64; 3],
    },
    /// A solid cylinder along z, `length` long.
    Cylinder {
        /// Radius (m).
        radius: f64,
        /// Length (m).
        length: f64,
    },
    /// The half-space `n·x < offset` of the base frame (its pose is ignored).
    Plane {
        /// Unit normal, pointing out of the solid.
        normal: [f64; 3],
        /// Offset along the normal (m).
        offset: f64,
    },
}

impl Shape {
    /// The type's name on the wire and in messages.
    pub fn type_name(&self) -> &'static str {
        match self {
            Self::Sphere { .. } => "sphere",
            Self::Capsule { .. } => "capsule",
            Self::Box { .. } => "box",
            Self::Cylinder { .. } => "cylinder",
            Self::Plane { .. } => "plane",
        }
    }

    /// Radius of the smallest ball about the shape's origin that holds it (infinite for a
    /// plane): the motion bound and the broad phase use it.
    pub fn bounding_radius(&self) -> f64 {
        match *self {
            Self::Sphere { radius } => radius,
            Self::Capsule { radius, length } => radius + length / 2.0,
            Self::Box { size } => 0.5 * (size[0] * size[0] + size[1] * size[1] + size[2] * size[2]).sqrt(),
            Self::Cylinder { radius, length } => (radius * radius + length * length / 4.0).sqrt(),
            Self::Plane { .. } => f64::INFINITY,
        }
    }
}

/// A shape placed in the base frame, in the form the pair query takes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Posed {
    /// Segment `a`–`b` swept by `radius` (a capsule; a sphere when `a == b`).
    Swept {
        /// One end of the segment (m).
        a: Vector3<f64>,
        /// The other end (m).
        b: Vector3<f64>,
        /// Radius (m).
        radius: f64,
    },
    /// The half-space `n·x < offset`.
    HalfSpace {
        /// Unit normal.
        normal: Vector3<f64>,
        /// Offset (m).
        offset: f64,
    },
    /// A box at `pose`, half-extents `half`.
    Box {
        /// Where it is.
        pose: Isometry3<f64>,
        /// Half its edges (m).
        half: Vector3<f64>,
    },
    /// A cylinder along `pose`'s z.
    Cylinder {
        /// Where it is.
        pose: Isometry3<f64>,
        /// Radius (m).
        radius: f64,
        /// Half its length (m).
        half_length: f64,
    },
}

impl Posed {
    /// `shape` placed at `pose` (base frame).
    pub fn place(shape: &Shape, pose: &Isometry3<f64>) -> Self {
        match *shape {
            Shape::Sphere { radius } => {
                let c = pose.translation.vector;
                Self::Swept { a: c, b: c, radius }
            }
            Shape::Capsule { radius, length } => {
                let axis = pose.rotation * Vector3::z() * (length / 2.0);
                let c = pose.translation.vector;
                Self::Swept { a: c - axis, b: c + axis, radius }
            }
            Shape::Box { size } => Self::Box { pose: *pose, half: Vector3::from(size) / 2.0 },
            Shape::Cylinder { radius, length } => {
                Self::Cylinder { pose: *pose, radius, half_length: length / 2.0 }
            }
            Shape::Plane { normal, offset } => Self::HalfSpace { normal: Vector3::from(normal), offset },
        }
    }

    /// A capsule from `a` to `b` of `radius` (the arm's links).
    pub fn capsule(a: Vector3<f64>, b: Vector3<f64>, radius: f64) -> Self {
        Self::Swept { a, b, radius }
    }

    /// A ball that holds the shape: centre and radius (infinite for a half-space).
    pub fn bounding_ball(&self) -> (Vector3<f64>, f64) {
        match *self {
            Self::Swept { a, b, radius } => ((a + b) / 2.0, radius + (b - a).norm() / 2.0),
            Self::HalfSpace { .. } => (Vector3::zeros(), f64::INFINITY),
            Self::Box { pose, half } => (pose.translation.vector, half.norm()),
            Self::Cylinder { pose, radius, half_length } => {
                (pose.translation.vector, (radius * radius + half_length * half_length).sqrt())
            }
        }
    }

    /// A lower bound of the distance to `other`, from the bounding balls (and the plane).
    pub fn distance_lower_bound(&self, other: &Self) -> f64 {
        match (self, other) {
            (Self::HalfSpace { normal, offset }, shape) | (shape, Self::HalfSpace { normal, offset }) => {
                let (c, r) = shape.bounding_ball();
                if r.is_infinite() { f64::NEG_INFINITY } else { normal.dot(&c) - offset - r }
            }
            _ => {
                let ((c1, r1), (c2, r2)) = (self.bounding_ball(), other.bounding_ball());
                (c1 - c2).norm() - r1 - r2
            }
        }
    }
}

/// How close two shapes are.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Proximity {
    /// Signed distance (m): negative when they overlap, by the depth.
    pub distance: f64,
    /// The closest point of the first shape (base frame).
    pub point_a: Vector3<f64>,
    /// The closest point of the second.
    pub point_b: Vector3<f64>,
}

impl Proximity {
    /// The same answer with the shapes swapped.
    fn swapped(self) -> Self {
        Self { distance: self.distance, point_a: self.point_b, point_b: self.point_a }
    }
}

/// Signed distance and closest points of two posed shapes.
pub fn proximity(a: &Posed, b: &Posed) -> Proximity {
    match (a, b) {
        (Posed::Swept { a: a0, b: a1, radius: ra }, Posed::Swept { a: b0, b: b1, radius: rb }) => {
            swept_swept(a0, a1, *ra, b0, b1, *rb)
        }
        (Posed::Swept { a: s0, b: s1, radius }, Posed::HalfSpace { normal, offset }) => {
            swept_half_space(s0, s1, *radius, normal, *offset)
        }
        (Posed::HalfSpace { normal, offset }, Posed::Swept { a: s0, b: s1, radius }) => {
            swept_half_space(s0, s1, *radius, normal, *offset).swapped()
        }
        (Posed::HalfSpace { .. }, Posed::HalfSpace { .. }) => {
            // Two half-spaces meet unless parallel and facing away; the scene never pairs them.
            Proximity { distance: f64::NEG_INFINITY, point_a: Vector3::zeros(), point_b: Vector3::zeros() }
        }
        _ => general(a, b),
    }
}

/// Capsule–capsule: parry's segment–segment closest points, less the radii.
fn swept_swept(
    a0: &Vector3<f64>,
    a1: &Vector3<f64>,
    ra: f64,
    b0: &Vector3<f64>,
    b1: &Vector3<f64>,
    rb: f64,
) -> Proximity {
    let (la, lb) = closest_points_segment_segment_with_locations_nD(
        (&to_parry(a0), &to_parry(a1)),
        (&to_parry(b0), &to_parry(b1)),
    );
    let pa = at(a0, a1, la);
    let pb = at(b0, b1, lb);
    let between = pb - pa;
    let centre_distance = between.norm();
    let direction = if centre_distance > 1e-12 { between / centre_distance } else { Vector3::z() };
    Proximity {
        distance: centre_distance - ra - rb,
        point_a: pa + direction * ra,
        point_b: pb - direction * rb,
    }
}

fn at(a: &Vector3<f64>, b: &Vector3<f64>, location: SegmentPointLocation) -> Vector3<f64> {
    match location {
        SegmentPointLocation::OnVertex(0) => *a,
        SegmentPointLocation::OnVertex(_) => *b,
        SegmentPointLocation::OnEdge([wa, wb]) => a * wa + b * wb,
    }
}

/// Capsule–half-space: the segment's end deeper along the normal decides.
fn swept_half_space(
    s0: &Vector3<f64>,
    s1: &Vector3<f64>,
    radius: f64,
    normal: &Vector3<f64>,
    offset: f64,
) -> Proximity {
    let (h0, h1) = (normal.dot(s0) - offset, normal.dot(s1) - offset);
    let (p, h) = if h0 <= h1 { (s0, h0) } else { (s1, h1) };
    let point_a = p - normal * radius;
    Proximity { distance: h - radius, point_a, point_b: p - normal * h }
}

/// Every other pair: parry's contact query (GJK/EPA, or its dedicated paths), signed.
fn general(a: &Posed, b: &Posed) -> Proximity {
    let (pose_a, shape_a) = to_parry_shape(a);
    let (pose_b, shape_b) = to_parry_shape(b);
    match parry3d_f64::query::contact(&pose_a, shape_a.as_ref(), &pose_b, shape_b.as_ref(), f64::MAX) {
        Ok(Some(contact)) => Proximity {
            distance: contact.dist,
            point_a: from_parry(&contact.point1),
            point_b: from_parry(&contact.point2),
        },
        // Every pair of these shapes is supported; an unsupported one is taken as touching,
        // which refuses rather than lets through.
        _ => Proximity { distance: f64::NEG_INFINITY, point_a: Vector3::zeros(), point_b: Vector3::zeros() },
    }
}

/// A parry shape in a box: the general path allocates nothing per call for these small types
/// other than the box; only the pairs without a closed form take it.
enum ParryShape {
    Ball(Ball),
    Capsule(Capsule),
    Cuboid(Cuboid),
    Cylinder(Cylinder),
    HalfSpace(HalfSpace),
}

impl ParryShape {
    fn as_ref(&self) -> &dyn parry3d_f64::shape::Shape {
        match self {
            Self::Ball(s) => s,
            Self::Capsule(s) => s,
            Self::Cuboid(s) => s,
            Self::Cylinder(s) => s,
            Self::HalfSpace(s) => s,
        }
    }
}

fn to_parry_shape(shape: &Posed) -> (Pose, ParryShape) {
    match *shape {
        Posed::Swept { a, b, radius } => {
            if (b - a).norm() < 1e-12 {
                (Pose::from_translation(to_parry(&a)), ParryShape::Ball(Ball::new(radius)))
            } else {
                (Pose::identity(), ParryShape::Capsule(Capsule::new(to_parry(&a), to_parry(&b), radius)))
            }
        }
        Posed::HalfSpace { normal, offset } => (
            Pose::from_translation(to_parry(&(normal * offset))),
            ParryShape::HalfSpace(HalfSpace::new(to_parry(&normal))),
        ),
        Posed::Box { pose, half } => (to_parry_pose(&pose), ParryShape::Cuboid(Cuboid::new(to_parry(&half)))),
        Posed::Cylinder { pose, radius, half_length } => {
            // parry's cylinder stands along its y axis; ours along z: turn it a quarter about x.
            let turn = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2);
            let pose = Isometry3::from_parts(pose.translation, pose.rotation * turn);
            (to_parry_pose(&pose), ParryShape::Cylinder(Cylinder::new(half_length, radius)))
        }
    }
}

fn to_parry(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x, v.y, v.z)
}

fn from_parry(v: &Vector) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

fn to_parry_pose(pose: &Isometry3<f64>) -> Pose {
    let q = pose.rotation.quaternion();
    Pose::from_parts(to_parry(&pose.translation.vector), Rotation::from_xyzw(q.i, q.j, q.k, q.w))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn iso(x: f64, y: f64, z: f64) -> Isometry3<f64> {
        Isometry3::translation(x, y, z)
    }

    #[test]
    fn capsules_side_by_side_are_their_gap_apart() {
        let a = Posed::place(&Shape::Capsule { radius: 0.1, length: 1.0 }, &iso(0.0, 0.0, 0.0));
        let b = Posed::place(&Shape::Capsule { radius: 0.05, length: 1.0 }, &iso(0.5, 0.0, 0.2));
        let p = proximity(&a, &b);
        assert!((p.distance - 0.35).abs() < 1e-12, "{p:?}");
        assert!((p.point_a.x - 0.1).abs() < 1e-12 && (p.point_b.x - 0.45).abs() < 1e-12);
    }

    #[test]
    fn a_capsule_into_a_plane_is_negative_by_its_depth() {
        let floor = Posed::place(&Shape::Plane { normal: [0.0, 0.0, 1.0], offset: 0.0 }, &iso(0.0, 0.0, 0.0));
        let c = Posed::capsule(Vector3::new(0.0, 0.0, 0.03), Vector3::new(1.0, 0.0, 0.5), 0.05);
        let p = proximity(&c, &floor);
        assert!((p.distance + 0.02).abs() < 1e-12, "{p:?}");
        assert!((proximity(&floor, &c).distance - p.distance).abs() < 1e-15);
    }

    #[test]
    fn a_capsule_over_a_box_and_a_cylinder_is_measured_by_parry() {
        let capsule = Posed::capsule(Vector3::new(-1.0, 0.0, 0.5), Vector3::new(1.0, 0.0, 0.5), 0.05);
        let table = Posed::place(&Shape::Box { size: [1.0, 1.0, 0.2] }, &iso(0.0, 0.0, 0.1));
        assert!((proximity(&capsule, &table).distance - 0.25).abs() < 1e-6);
        // A post of radius 0.1 along z, its top at 0.3: the capsule passes 0.15 above it.
        let post = Posed::place(&Shape::Cylinder { radius: 0.1, length: 0.6 }, &iso(0.0, 0.0, 0.0));
        assert!((proximity(&capsule, &post).distance - 0.15).abs() < 1e-6);
        // Lying along x instead (turned about y), the post's side is 0.1 below its axis.
        let lying = Isometry3::from_parts(
            nalgebra::Translation3::new(0.0, 0.0, 0.0),
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::FRAC_PI_2),
        );
        let post = Posed::place(&Shape::Cylinder { radius: 0.1, length: 0.6 }, &lying);
        assert!((proximity(&capsule, &post).distance - 0.35).abs() < 1e-6);
        // Sunk 0.1 into the box: negative.
        let sunk = Posed::capsule(Vector3::new(-1.0, 0.0, 0.15), Vector3::new(1.0, 0.0, 0.15), 0.05);
        assert!((proximity(&sunk, &table).distance + 0.1).abs() < 1e-6);
    }

    #[test]
    fn the_lower_bound_never_exceeds_the_distance() {
        let capsule = Posed::capsule(Vector3::new(-1.0, 0.0, 0.5), Vector3::new(1.0, 0.0, 0.5), 0.05);
        let table = Posed::place(&Shape::Box { size: [1.0, 1.0, 0.2] }, &iso(0.3, 0.2, 0.1));
        let floor = Posed::place(&Shape::Plane { normal: [0.0, 0.0, 1.0], offset: 0.0 }, &iso(0.0, 0.0, 0.0));
        for (a, b) in [(&capsule, &table), (&capsule, &floor), (&table, &floor)] {
            assert!(a.distance_lower_bound(b) <= proximity(a, b).distance + 1e-6);
        }
    }
}
