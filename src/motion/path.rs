//! Geometric paths, parameterised by `r ∈ [0, 1]`, apart from their timing (docs/control-law.md,
//! "Paths and timing").
//!
//! A move is a path `x(r)` and a time law `r(t)`. The seed's single straight line is
//! [`CartesianLine`]: `x = x_i + r·(x_f − x_i)`, `R = R_i·rot(u, r·θ)` (§3.1), so with the
//! quintic `r(t)` it is the seed's trajectory exactly. A path through waypoints is a chain of
//! such lines whose corners are rounded within a blend radius by a quadratic Bézier (position)
//! and its spherical counterpart (orientation, de Casteljau with slerps): the tangent is
//! continuous, so the arm passes the corner without stopping. Joint paths are the same in
//! joint space.
//!
//! The path parameter advances with a segment's length, `L = max(|Δx|, ρ·θ)` with
//! `ρ = ROTATION_LENGTH`, so a pure rotation is a segment too.

use std::sync::Arc;

use nalgebra::{Rotation3, UnitQuaternion, Vector3};

use super::axis_angle::AxisAngle;
use crate::kinematics::{EffectorPose, Joints};

/// Metres of path length per radian of rotation, for segments that turn more than they move.
pub const ROTATION_LENGTH: f64 = 0.1;

/// Most waypoints a path may have.
pub const MAX_WAYPOINTS: usize = 64;

/// Step (in units of the blend parameter) of the central difference that gives a blend's
/// angular rate.
const BLEND_RATE_STEP: f64 = 1e-6;

/// A point of a Cartesian path with its derivatives along `r`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathPose {
    /// `x(r)` (m).
    pub position: Vector3<f64>,
    /// `R(r)`.
    pub rotation: Rotation3<f64>,
    /// `dx/dr` (m).
    pub d_position: Vector3<f64>,
    /// The angular rate per unit `r`, base frame (rad): `ω = d_rotation·ṙ`.
    pub d_rotation: Vector3<f64>,
    /// Index of the waypoint being approached (0 for a single line).
    pub segment: usize,
}

/// The seed's straight line: position along `Δx`, orientation about one fixed axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CartesianLine {
    start: EffectorPose,
    target: EffectorPose,
    displacement: Vector3<f64>,
    rotation: AxisAngle,
}

impl CartesianLine {
    /// From `start` to `target`.
    pub fn new(start: EffectorPose, target: EffectorPose) -> Self {
        Self {
            start,
            target,
            displacement: target.position - start.position,
            rotation: AxisAngle::between(&start.rotation, &target.rotation),
        }
    }

    /// `max(|Δx|, ρ·θ)` (m).
    pub fn length(&self) -> f64 {
        self.displacement.norm().max(ROTATION_LENGTH * self.rotation.angle)
    }

    /// The axis-angle `(u, θ)` of `R_iᵀ·R_f`.
    pub fn rotation(&self) -> &AxisAngle {
        &self.rotation
    }

    /// The pose at `σ ∈ [0, 1]` and its derivatives along `σ`.
    pub fn at(&self, sigma: f64) -> PathPose {
        let r_init = self.start.rotation.matrix();
        PathPose {
            position: self.start.position + self.displacement * sigma,
            rotation: Rotation3::from_matrix_unchecked(r_init * self.rotation.scaled_rotation(sigma)),
            d_position: self.displacement,
            d_rotation: r_init * (self.rotation.axis.into_inner() * self.rotation.angle),
            segment: 0,
        }
    }
}

/// A chain of lines through waypoints, corners rounded within their blend radii.
#[derive(Debug, Clone, PartialEq)]
pub struct BlendedCartesianPath {
    lines: Vec<CartesianLine>,
    /// Path length at the start of each line (m), and the total last.
    starts: Vec<f64>,
    /// Blend half-length at each interior waypoint (`blends[i]` rounds the corner between lines
    /// `i` and `i + 1`), at most half of either line (m).
    blends: Vec<f64>,
}

impl BlendedCartesianPath {
    /// Through `poses` (start first, target last), rounding each interior corner within
    /// `blend_radius` (m) of its waypoint. Every line must have a length (checked by the
    /// session's validator).
    pub fn new(poses: &[EffectorPose], blend_radius: f64) -> Self {
        let lines: Vec<CartesianLine> = poses.windows(2).map(|w| CartesianLine::new(w[0], w[1])).collect();
        let mut starts = Vec::with_capacity(lines.len() + 1);
        let mut total = 0.0;
        for line in &lines {
            starts.push(total);
            total += line.length();
        }
        starts.push(total);
        let blends = lines
            .windows(2)
            .map(|w| blend_radius.min(0.5 * w[0].length()).min(0.5 * w[1].length()).max(0.0))
            .collect();
        Self { lines, starts, blends }
    }

    /// Total length (m).
    pub fn length(&self) -> f64 {
        self.starts.last().copied().unwrap_or(0.0)
    }

    /// The `r` of each interior waypoint without a blend: the path turns there on the spot,
    /// so a timing must bring it to rest there.
    pub fn rests(&self) -> Vec<f64> {
        rests(&self.starts, &self.blends)
    }

    /// The pose at `r ∈ [0, 1]`.
    pub fn sample(&self, r: f64) -> PathPose {
        let total = self.length();
        let s = r.clamp(0.0, 1.0) * total;
        let k = self.line_at(s);
        // A rounded corner: between lines k−1 and k, or k and k+1.
        for corner in [k.wrapping_sub(1), k] {
            if let Some(&b) = self.blends.get(corner) {
                let at = self.starts[corner + 1];
                if b > 0.0 && (s - at).abs() < b {
                    let mut pose = self.blend(corner, (s - (at - b)) / (2.0 * b));
                    pose.d_position *= total / (2.0 * b);
                    pose.d_rotation *= total / (2.0 * b);
                    pose.segment = if s < at { corner } else { corner + 1 };
                    return pose;
                }
            }
        }
        let line = &self.lines[k];
        let length = line.length();
        // A segment of no length (a waypoint where the arm already is) is a point: at rest.
        if length <= 0.0 {
            let mut pose = line.at(0.0);
            (pose.d_position, pose.d_rotation, pose.segment) = (Vector3::zeros(), Vector3::zeros(), k);
            return pose;
        }
        let mut pose = line.at(((s - self.starts[k]) / length).clamp(0.0, 1.0));
        pose.d_position *= total / length;
        pose.d_rotation *= total / length;
        pose.segment = k;
        pose
    }

    fn line_at(&self, s: f64) -> usize {
        let last = self.lines.len() - 1;
        (0..last).find(|&k| s < self.starts[k + 1]).unwrap_or(last)
    }

    /// The blend of corner `i` at `λ ∈ [0, 1]`, derivatives along `λ`.
    fn blend(&self, i: usize, lambda: f64) -> PathPose {
        let b = self.blends[i];
        let (before, after) = (&self.lines[i], &self.lines[i + 1]);
        let a = before.at(1.0 - b / before.length());
        let c = after.at(b / after.length());
        let corner = after.at(0.0);
        let l = lambda.clamp(0.0, 1.0);
        let position =
            a.position * (1.0 - l).powi(2) + corner.position * (2.0 * l * (1.0 - l)) + c.position * (l * l);
        let d_position =
            (corner.position - a.position) * (2.0 * (1.0 - l)) + (c.position - corner.position) * (2.0 * l);
        let quaternions =
            [a.rotation, corner.rotation, c.rotation].map(|r| UnitQuaternion::from_rotation_matrix(&r));
        let at = |l: f64| -> UnitQuaternion<f64> {
            let first = quaternions[0].slerp(&quaternions[1], l);
            let second = quaternions[1].slerp(&quaternions[2], l);
            first.slerp(&second, l)
        };
        let (lo, hi) = ((l - BLEND_RATE_STEP).max(0.0), (l + BLEND_RATE_STEP).min(1.0));
        let d_rotation = (at(hi) * at(lo).inverse()).scaled_axis() / (hi - lo);
        PathPose { position, rotation: at(l).to_rotation_matrix(), d_position, d_rotation, segment: i }
    }
}

/// A Cartesian path: the seed's line, or a chain through waypoints.
// The line is kept inline: the seed's move allocates nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum CartesianPath {
    /// One straight line.
    Line(CartesianLine),
    /// Several, through waypoints.
    Blended(Arc<BlendedCartesianPath>),
}

/// The `r` of the interior waypoints whose blend is 0, from the lines' start lengths.
fn rests(starts: &[f64], blends: &[f64]) -> Vec<f64> {
    let total = starts.last().copied().unwrap_or(0.0);
    if total <= 0.0 {
        return Vec::new();
    }
    blends.iter().enumerate().filter(|(_, b)| **b <= 0.0).map(|(i, _)| starts[i + 1] / total).collect()
}

impl CartesianPath {
    /// The `r` of each interior waypoint without a blend (none for a line).
    pub fn rests(&self) -> Vec<f64> {
        match self {
            Self::Line(_) => Vec::new(),
            Self::Blended(path) => path.rests(),
        }
    }

    /// The pose at `r ∈ [0, 1]`.
    pub fn sample(&self, r: f64) -> PathPose {
        match self {
            Self::Line(line) => line.at(r.clamp(0.0, 1.0)),
            Self::Blended(path) => path.sample(r),
        }
    }

    /// Where it starts.
    pub fn start(&self) -> EffectorPose {
        match self {
            Self::Line(line) => line.start,
            Self::Blended(path) => path.lines[0].start,
        }
    }

    /// Where it ends.
    pub fn target(&self) -> EffectorPose {
        match self {
            Self::Line(line) => line.target,
            Self::Blended(path) => path.lines[path.lines.len() - 1].target,
        }
    }
}

/// A point of a joint path with its derivatives along `r`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointPathPoint {
    /// `q(r)` (rad).
    pub position: Joints,
    /// `dq/dr` (rad).
    pub derivative: Joints,
    /// `d²q/dr²` (rad).
    pub second_derivative: Joints,
    /// Index of the waypoint being approached.
    pub segment: usize,
}

/// A chain of straight lines in joint space, corners rounded within a blend radius (rad, the
/// Euclidean norm of the joint vector).
#[derive(Debug, Clone, PartialEq)]
pub struct JointPath {
    points: Vec<Joints>,
    starts: Vec<f64>,
    blends: Vec<f64>,
}

impl JointPath {
    /// Through `points` (start first, target last). A single line has two points.
    pub fn new(points: &[Joints], blend_radius: f64) -> Self {
        let lengths: Vec<f64> = points.windows(2).map(|w| (w[1] - w[0]).norm()).collect();
        let mut starts = Vec::with_capacity(lengths.len() + 1);
        let mut total = 0.0;
        for length in &lengths {
            starts.push(total);
            total += length;
        }
        starts.push(total);
        let blends =
            lengths.windows(2).map(|w| blend_radius.min(0.5 * w[0]).min(0.5 * w[1]).max(0.0)).collect();
        Self { points: points.to_vec(), starts, blends }
    }

    /// Where it starts.
    pub fn start(&self) -> &Joints {
        &self.points[0]
    }

    /// Where it ends.
    pub fn target(&self) -> &Joints {
        &self.points[self.points.len() - 1]
    }

    /// Total length (rad).
    pub fn length(&self) -> f64 {
        self.starts.last().copied().unwrap_or(0.0)
    }

    /// The `r` of each interior waypoint without a blend (at rest there).
    pub fn rests(&self) -> Vec<f64> {
        rests(&self.starts, &self.blends)
    }

    /// The joints at `r ∈ [0, 1]`. A path of zero length stays at its start.
    pub fn sample(&self, r: f64) -> JointPathPoint {
        let total = self.length();
        let lines = self.points.len() - 1;
        if total <= 0.0 || lines == 0 {
            return JointPathPoint {
                position: self.points[0],
                derivative: Joints::zeros(),
                second_derivative: Joints::zeros(),
                segment: 0,
            };
        }
        let s = r.clamp(0.0, 1.0) * total;
        let k = (0..lines - 1).find(|&k| s < self.starts[k + 1]).unwrap_or(lines - 1);
        for corner in [k.wrapping_sub(1), k] {
            if let Some(&b) = self.blends.get(corner) {
                let at = self.starts[corner + 1];
                if b > 0.0 && (s - at).abs() < b {
                    return self.blend(corner, (s - (at - b)) / (2.0 * b), total, s < at);
                }
            }
        }
        let delta = self.points[k + 1] - self.points[k];
        let length = self.starts[k + 1] - self.starts[k];
        if length <= 0.0 {
            return JointPathPoint {
                position: self.points[k],
                derivative: Joints::zeros(),
                second_derivative: Joints::zeros(),
                segment: k,
            };
        }
        let sigma = ((s - self.starts[k]) / length).clamp(0.0, 1.0);
        JointPathPoint {
            position: self.points[k] + delta * sigma,
            derivative: delta * (total / length),
            second_derivative: Joints::zeros(),
            segment: k,
        }
    }

    fn blend(&self, i: usize, lambda: f64, total: f64, before_corner: bool) -> JointPathPoint {
        let b = self.blends[i];
        let corner = self.points[i + 1];
        let into = (corner - self.points[i]).normalize();
        let out = (self.points[i + 2] - corner).normalize();
        let (a, c) = (corner - into * b, corner + out * b);
        let l = lambda.clamp(0.0, 1.0);
        let rate = total / (2.0 * b);
        JointPathPoint {
            position: a * (1.0 - l).powi(2) + corner * (2.0 * l * (1.0 - l)) + c * (l * l),
            derivative: ((corner - a) * (2.0 * (1.0 - l)) + (c - corner) * (2.0 * l)) * rate,
            second_derivative: (a - corner * 2.0 + c) * (2.0 * rate * rate),
            segment: if before_corner { i } else { i + 1 },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(x: f64, y: f64, z: f64, angle: f64) -> EffectorPose {
        EffectorPose {
            position: Vector3::new(x, y, z),
            rotation: Rotation3::from_axis_angle(&Vector3::z_axis(), angle),
        }
    }

    #[test]
    fn a_line_is_the_seeds_interpolation() {
        let (a, b) = (pose(0.1, 0.2, 0.3, 0.0), pose(0.4, 0.2, 0.0, 1.0));
        let line = CartesianPath::Line(CartesianLine::new(a, b));
        let mid = line.sample(0.5);
        assert!((mid.position - Vector3::new(0.25, 0.2, 0.15)).norm() < 1e-15);
        assert!((mid.rotation.angle() - 0.5).abs() < 1e-12);
        assert!((mid.d_rotation - Vector3::new(0.0, 0.0, 1.0)).norm() < 1e-12);
        assert_eq!(line.sample(1.0).position, b.position);
    }

    #[test]
    fn a_blended_corner_is_tangent_continuous_and_passes_within_the_radius() {
        let poses = [pose(0.0, 0.0, 0.0, 0.0), pose(0.2, 0.0, 0.0, 0.3), pose(0.2, 0.2, 0.0, 0.6)];
        let path = BlendedCartesianPath::new(&poses, 0.05);
        assert!((path.length() - 0.4).abs() < 1e-12);
        // Closest approach to the corner waypoint.
        let closest = (0..=4000)
            .map(|i| (path.sample(f64::from(i) / 4000.0).position - poses[1].position).norm())
            .fold(f64::INFINITY, f64::min);
        assert!(closest <= 0.05, "passes {closest} m from the waypoint");
        assert!(closest > 0.0, "the corner is rounded");
        // The tangent and the angular rate are continuous across the blend's ends and the path.
        let h = 1e-7;
        for i in 1..2000 {
            let r = f64::from(i) / 2000.0;
            let (p, q) = (path.sample(r - h), path.sample(r + h));
            assert!((p.d_position - q.d_position).norm() < 1e-3, "tangent jumps at r = {r}");
            assert!((p.d_rotation - q.d_rotation).norm() < 1e-3, "rate jumps at r = {r}");
            // Position and orientation derivatives agree with finite differences.
            let fd = (q.position - p.position) / (2.0 * h);
            assert!((fd - path.sample(r).d_position).norm() < 1e-5, "d_position at r = {r}");
        }
        assert_eq!(path.sample(0.1).segment, 0);
        assert_eq!(path.sample(0.9).segment, 1);
        assert_eq!(path.sample(1.0).position, poses[2].position);
    }

    #[test]
    fn a_waypoint_where_the_path_already_is_adds_nothing_and_no_nan() {
        let here = pose(0.1, 0.2, 0.3, 0.0);
        let path = BlendedCartesianPath::new(&[here, here, pose(0.3, 0.2, 0.3, 0.0)], 0.05);
        for i in 0..=100 {
            let p = path.sample(f64::from(i) / 100.0);
            assert!(p.position.iter().chain(p.d_position.iter()).all(|v| v.is_finite()), "r = {i}%: {p:?}");
        }
        assert!((path.sample(0.5).position.x - 0.2).abs() < 1e-12);
        // Nothing but points: the path stays put.
        let still = BlendedCartesianPath::new(&[here, here], 0.0);
        assert_eq!(still.sample(0.5).position, here.position);
        assert_eq!(still.sample(0.5).d_position, Vector3::zeros());
    }

    #[test]
    fn a_joint_path_has_exact_derivatives() {
        let points = [
            Joints::zeros(),
            Joints::new(1.0, 0.0, 0.0, 0.0, 0.0, 0.0),
            Joints::new(1.0, 1.0, 0.0, 0.0, 0.0, 0.0),
        ];
        let path = JointPath::new(&points, 0.2);
        let h = 1e-6;
        for i in 0..1000 {
            // Between grid points, never on a blend's edge (where d²q/dr² jumps).
            let r = (f64::from(i) + 0.5) / 1000.0;
            let (p, q, m) = (path.sample(r - h), path.sample(r + h), path.sample(r));
            assert!(((q.position - p.position) / (2.0 * h) - m.derivative).norm() < 1e-6);
            assert!(
                ((q.derivative - p.derivative) / (2.0 * h) - m.second_derivative).norm()
                    < 1e-3 * (1.0 + m.second_derivative.norm())
            );
        }
        assert_eq!(path.sample(1.0).position, points[2]);
    }
}
