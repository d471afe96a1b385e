//! Inverse kinematics of the UR arms in closed form, every solution of one TCP pose.
//!
//! The UR geometry (three parallel axes 2–4, shoulder offset `d4`, wrist offsets `d5`, `d6`)
//! gives up to eight solutions: two for the shoulder (`q1`), two for the wrist (`q5`), two for
//! the elbow (`q3`). The derivation, in UR's standard-DH terms, is in docs/control-law.md
//! ("Inverse kinematics"). On a calibrated model the closed form of the nominal geometry is the
//! starting point of a few Newton steps on the calibrated chain.
//!
//! Pure and allocation-free: the solutions come back in a fixed array.

use std::f64::consts::{FRAC_PI_2, PI};

use nalgebra::{Matrix3, Vector3, Vector6};

use super::{EffectorPose, Joints, forward, forward_and_jacobian};
use crate::model::RobotModel;

/// The most solutions one pose has.
pub const MAX_SOLUTIONS: usize = 8;

/// Below this `|sin q5|`, `|sin q3|` or distance from the shoulder singularity (m) a solution is
/// reported as at that singularity.
pub const SINGULAR_TOLERANCE: f64 = 1e-6;

/// Below this `|sin q5|` the wrist is taken as exactly singular: `q6` is free and is chosen
/// nearest the `near` joints (only `q4 + q6` is fixed by the pose).
const WRIST_DEGENERATE: f64 = 1e-9;

/// How close two solutions may be and still count as distinct (rad, every joint).
const DISTINCT: f64 = 1e-9;

/// Residual a calibrated solution is refined to (m and rad).
pub const REFINED_TOLERANCE: f64 = 1e-12;

/// Where the shoulder puts the wrist: on either side of the base.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shoulder {
    /// The branch of the home pose.
    Left,
    /// The other one, reaching over the base.
    Right,
}

/// Where the elbow sits relative to the line from shoulder to wrist.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Elbow {
    /// The branch of the home pose.
    Up,
    /// The mirror image.
    Down,
}

/// The sign of wrist 2.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wrist {
    /// The branch of the home pose (`sin q5 < 0` on the real-robot table).
    NotFlipped,
    /// `q5` on the other side of zero.
    Flipped,
}

/// The branch of an IK solution.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Configuration {
    /// Shoulder branch.
    pub shoulder: Shoulder,
    /// Elbow branch.
    pub elbow: Elbow,
    /// Wrist branch.
    pub wrist: Wrist,
}

impl Shoulder {
    /// `left`, `right`.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Left => "left",
            Self::Right => "right",
        }
    }
}

impl Elbow {
    /// `up`, `down`.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Up => "up",
            Self::Down => "down",
        }
    }
}

impl Wrist {
    /// `not_flipped`, `flipped`.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::NotFlipped => "not_flipped",
            Self::Flipped => "flipped",
        }
    }
}

impl Configuration {
    /// Every branch, in the order of its three names.
    pub const ALL: [Self; 8] = {
        let mut all = [Self { shoulder: Shoulder::Left, elbow: Elbow::Up, wrist: Wrist::NotFlipped }; 8];
        let mut i = 0;
        while i < 8 {
            all[i] = Self {
                shoulder: if i & 4 == 0 { Shoulder::Left } else { Shoulder::Right },
                elbow: if i & 2 == 0 { Elbow::Up } else { Elbow::Down },
                wrist: if i & 1 == 0 { Wrist::NotFlipped } else { Wrist::Flipped },
            };
            i += 1;
        }
        all
    };

    /// The branch of these three names (`left`, `up`, `not_flipped`, …), if they are names.
    pub fn named(shoulder: &str, elbow: &str, wrist: &str) -> Option<Self> {
        Self::ALL
            .into_iter()
            .find(|c| (c.shoulder.as_str(), c.elbow.as_str(), c.wrist.as_str()) == (shoulder, elbow, wrist))
    }
}

impl std::fmt::Display for Configuration {
    /// `shoulder left, elbow up, wrist not_flipped`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "shoulder {}, elbow {}, wrist {}",
            self.shoulder.as_str(),
            self.elbow.as_str(),
            self.wrist.as_str()
        )
    }
}

/// A singularity a solution sits on (within [`SINGULAR_TOLERANCE`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Singularity {
    /// `q5 ≈ 0`: axes 4 and 6 align; only `q4 + q6` is fixed, `q6` was chosen nearest `near`.
    Wrist,
    /// The wrist centre lies in the plane of axes 1 and 2: both shoulder branches meet.
    Shoulder,
    /// The arm is stretched or folded (`q3 ≈ 0` or `π`): both elbow branches meet.
    Elbow,
}

impl Singularity {
    /// `wrist`, `shoulder`, `elbow`.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Wrist => "wrist",
            Self::Shoulder => "shoulder",
            Self::Elbow => "elbow",
        }
    }
}

/// One solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkSolution {
    /// Joint positions, each in (−π, π] (rad).
    pub joints: Joints,
    /// Its branch.
    pub configuration: Configuration,
    /// The singularity it sits on, if any.
    pub singularity: Option<Singularity>,
}

/// Every distinct solution of one pose, in a fixed array.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkSolutions {
    items: [IkSolution; MAX_SOLUTIONS],
    len: usize,
}

impl IkSolutions {
    const EMPTY: IkSolution = IkSolution {
        joints: Joints::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
        configuration: Configuration { shoulder: Shoulder::Left, elbow: Elbow::Up, wrist: Wrist::NotFlipped },
        singularity: None,
    };

    fn new() -> Self {
        Self { items: [Self::EMPTY; MAX_SOLUTIONS], len: 0 }
    }

    /// The solutions.
    pub fn as_slice(&self) -> &[IkSolution] {
        &self.items[..self.len]
    }

    /// How many there are.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    fn push_distinct(&mut self, solution: IkSolution) {
        // Both are in (−π, π]: equal joints differ by about 0 or, across the seam, 2π.
        let same = |a: f64, b: f64| {
            let d = (a - b).abs();
            d < DISTINCT || (d - 2.0 * PI).abs() < DISTINCT
        };
        let duplicate = self.as_slice().iter().any(|s| (0..6).all(|i| same(s.joints[i], solution.joints[i])));
        if !duplicate && self.len < MAX_SOLUTIONS {
            self.items[self.len] = solution;
            self.len += 1;
        }
    }

    /// Orders the solutions by joint distance to `near` (nearest first, each joint's
    /// difference taken the short way round).
    pub fn sort_by_distance(&mut self, near: &Joints) {
        // Insertion sort of (distance, index) pairs: eight at most, computed once each.
        let mut keys = [(0.0, 0usize); MAX_SOLUTIONS];
        for (i, s) in self.as_slice().iter().enumerate() {
            keys[i] = (distance(&s.joints, near), i);
            let mut j = i;
            while j > 0 && keys[j - 1].0 > keys[j].0 {
                keys.swap(j - 1, j);
                j -= 1;
            }
        }
        let items = self.items;
        for (item, (_, i)) in self.items.iter_mut().zip(&keys[..self.len]) {
            *item = items[*i];
        }
    }
}

/// The joint-space distance from `a` to `b`, each joint's difference wrapped to (−π, π].
pub fn distance(a: &Joints, b: &Joints) -> f64 {
    const TURN: f64 = 2.0 * PI;
    let short = |d: f64| d - TURN * (d / TURN).round();
    (0..6).map(|i| short(a[i] - b[i]).powi(2)).sum::<f64>().sqrt()
}

/// Why a pose has no solution.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IkError {
    /// Not a rigid pose (NaN, infinity).
    #[error("the pose holds a non-finite number")]
    NotFinite,
    /// The wrist centre is closer to the base axis than the shoulder offset allows.
    #[error(
        "too close to the base axis: the wrist centre is {distance:.4} m from it, and the shoulder offset keeps it at least {offset:.4} m away"
    )]
    NearBaseAxis {
        /// Its distance from the base axis (m).
        distance: f64,
        /// `|d4|` (m).
        offset: f64,
    },
    /// Beyond what the upper arm and forearm reach.
    #[error(
        "out of reach: the wrist needs {needed:.4} m between shoulder and elbow-to-wrist, the arm spans {min:.4} m to {max:.4} m"
    )]
    OutOfReach {
        /// The distance the arm would have to span (m).
        needed: f64,
        /// `| |a2| − |a3| |` (m).
        min: f64,
        /// `|a2| + |a3|` (m).
        max: f64,
    },
    /// A calibrated model's refinement did not converge from any closed-form start.
    #[error("no solution on the calibrated geometry converged to {tolerance:e} from the nominal closed form")]
    NotConverged {
        /// The residual asked for.
        tolerance: f64,
    },
}

/// `x` wrapped to (−π, π].
pub fn wrap_to_pi(x: f64) -> f64 {
    const TURN: f64 = 2.0 * PI;
    // The closed form's angles are within a few turns: subtract them (exact, no `fmod`).
    if x.abs() < 4.0 * TURN {
        let mut y = x;
        while y > PI {
            y -= TURN;
        }
        while y <= -PI {
            y += TURN;
        }
        return y;
    }
    let y = x.rem_euclid(TURN);
    if y > PI { y - TURN } else { y }
}

/// A rigid transform as a rotation matrix and a translation: cheaper to compose and invert
/// than nalgebra's quaternion-based `Isometry3` in the closed form's few products.
#[derive(Debug, Clone, Copy)]
struct Rigid {
    r: Matrix3<f64>,
    p: Vector3<f64>,
}

impl Rigid {
    fn then(&self, other: &Self) -> Self {
        Self { r: self.r * other.r, p: self.p + self.r * other.p }
    }

    fn inverse(&self) -> Self {
        let rt = self.r.transpose();
        Self { r: rt, p: -(rt * self.p) }
    }
}

/// UR's standard-DH link transform `Rz(θ)·Tz(d)·Tx(a)·Rx(α)`, from `(sin α, cos α)`.
fn link(theta: f64, d: f64, a: f64, (s_alpha, c_alpha): (f64, f64)) -> Rigid {
    let (s, c) = theta.sin_cos();
    Rigid {
        r: Matrix3::new(c, -s * c_alpha, s * s_alpha, s, c * c_alpha, -c * s_alpha, 0.0, s_alpha, c_alpha),
        p: Vector3::new(a * c, a * s, d),
    }
}

/// `(sin α, cos α)` of UR's twists `π/2`, `−π/2` and `0`.
const ALPHA_POS: (f64, f64) = (1.0, 0.0);
const ALPHA_NEG: (f64, f64) = (-1.0, 0.0);
const ALPHA_ZERO: (f64, f64) = (0.0, 1.0);

/// The flange pose for a TCP pose: `T0F = T0T·T_tool⁻¹`.
fn flange_target(model: &RobotModel, tcp: &EffectorPose) -> Rigid {
    let target = Rigid { r: tcp.rotation.into_inner(), p: tcp.position };
    if model.tool().is_flange() {
        return target;
    }
    let (p, r) = model.tool_in_flange();
    target.then(&Rigid { r: *r, p: *p }.inverse())
}

/// Every solution of `pose` (the TCP's, in the base frame), ordered nearest `near` first when
/// given. On a calibrated model each closed-form solution of the nominal geometry is refined
/// on the calibrated chain to [`REFINED_TOLERANCE`].
pub fn inverse(
    model: &RobotModel,
    pose: &EffectorPose,
    near: Option<&Joints>,
) -> Result<IkSolutions, IkError> {
    let finite = pose.position.iter().chain(pose.rotation.matrix().iter()).all(|v| v.is_finite());
    if !finite {
        return Err(IkError::NotFinite);
    }
    // Beyond the sum of the links (and the tool) nothing reaches; this also keeps huge inputs
    // from turning into NaN joints. A centimetre of slack for a calibrated geometry.
    let reach = model.reach() + 0.01;
    let from_shoulder = (pose.position - Vector3::new(0.0, 0.0, model.spec().geometry.d1)).norm();
    if from_shoulder.is_nan() || from_shoulder > reach {
        return Err(IkError::OutOfReach { needed: from_shoulder, min: 0.0, max: reach });
    }
    let mut closed = closed_form(model, &flange_target(model, pose), near)?;
    if !model.is_nominal() {
        let mut refined = IkSolutions::new();
        for s in closed.as_slice() {
            if let Some(q) = refine(model, pose, &s.joints) {
                refined.push_distinct(IkSolution { joints: q, ..*s });
            }
        }
        if refined.is_empty() {
            return Err(IkError::NotConverged { tolerance: REFINED_TOLERANCE });
        }
        closed = refined;
    }
    if let Some(near) = near {
        closed.sort_by_distance(near);
    }
    Ok(closed)
}

/// The closed form on the model's nominal geometry, for the flange pose `t06`.
fn closed_form(model: &RobotModel, t06: &Rigid, near: Option<&Joints>) -> Result<IkSolutions, IkError> {
    let g = model.spec().geometry;
    let offset = model.spec().theta_offset;
    let (d1, a2, a3, d4, d5, d6) = (g.d1, g.a2, g.a3, g.d4, g.d5, g.d6);
    let (x6, y6, z6) = (t06.r.column(0), t06.r.column(1), t06.r.column(2));
    let p6 = t06.p;
    // The wrist centre (origin of frame 5): d6 back along the tool axis.
    let p5 = p6 - z6 * d6;
    let r = p5.x.hypot(p5.y);
    if r < d4.abs() {
        return Err(IkError::NearBaseAxis { distance: r, offset: d4.abs() });
    }
    // p5·z1 = d4 with z1 = (sin q1, −cos q1, 0): q1 = ψ + π/2 ± φ.
    let psi = p5.y.atan2(p5.x);
    let phi = ((r - d4) * (r + d4)).max(0.0).sqrt().atan2(d4);
    let shoulder_singular = (r - d4.abs()) < SINGULAR_TOLERANCE;
    let near_real = near.map(|q| Joints::from_fn(|i, _| q[i] + offset[i]));
    let mut solutions = IkSolutions::new();
    let mut out_of_reach = None;
    for shoulder_sign in [1.0, -1.0] {
        let q1 = psi + FRAC_PI_2 + shoulder_sign * phi;
        let (s1, c1) = q1.sin_cos();
        let z1 = Vector3::new(s1, -c1, 0.0);
        // T06 seen from frame 1.
        let t16 = link(q1, d1, 0.0, ALPHA_POS).inverse().then(t06);
        // z1 in frame 6 is (sin q5 cos q6, −sin q5 sin q6, cos q5).
        let (zx, zy, zz) = (x6.dot(&z1), y6.dot(&z1), z6.dot(&z1));
        let s5_abs = zx.hypot(zy);
        // The two wrist branches: q5 of opposite signs, q6 half a turn apart.
        let degenerate = s5_abs < WRIST_DEGENERATE;
        let (q5_pos, q6_pos) = if degenerate {
            (0.0_f64.atan2(zz), near_real.map_or(0.0, |q| q[5]))
        } else {
            (s5_abs.atan2(zz), (-zy).atan2(zx))
        };
        for wrist_sign in [1.0, -1.0] {
            let (q5, q6) = match (degenerate, wrist_sign > 0.0) {
                (true, _) | (false, true) => (q5_pos, q6_pos),
                (false, false) => (-q5_pos, q6_pos + PI),
            };
            let t46 = link(q5, d5, 0.0, ALPHA_NEG).then(&link(q6, d6, 0.0, ALPHA_ZERO));
            let t14 = t16.then(&t46.inverse());
            let p14 = t14.p;
            let span2 = p14.x * p14.x + p14.y * p14.y;
            let c3 = (span2 - a2 * a2 - a3 * a3) / (2.0 * a2 * a3);
            if c3.abs() > 1.0 + 1e-12 {
                out_of_reach = Some(IkError::OutOfReach {
                    needed: span2.sqrt(),
                    min: (a2.abs() - a3.abs()).abs(),
                    max: a2.abs() + a3.abs(),
                });
                continue;
            }
            let c3 = c3.clamp(-1.0, 1.0);
            let s3_abs = (1.0 - c3 * c3).max(0.0).sqrt();
            let q234 = t14.r[(1, 0)].atan2(t14.r[(0, 0)]);
            // The two elbow branches mirror q3 and the angle it adds at the shoulder.
            let (q3_pos, beta_pos) = (s3_abs.atan2(c3), (a3 * s3_abs).atan2(a2 + a3 * c3));
            let gamma = p14.y.atan2(p14.x);
            for elbow_sign in [1.0, -1.0] {
                let q3 = elbow_sign * q3_pos;
                let q2 = gamma - elbow_sign * beta_pos;
                let q4 = q234 - q2 - q3;
                let theta = [q1, q2, q3, q4, q5, q6];
                if !theta.iter().all(|v| v.is_finite()) {
                    continue;
                }
                let joints = Joints::from_fn(|i, _| wrap_to_pi(theta[i] - offset[i]));
                let singularity = if s5_abs < SINGULAR_TOLERANCE {
                    Some(Singularity::Wrist)
                } else if shoulder_singular {
                    Some(Singularity::Shoulder)
                } else if s3_abs < SINGULAR_TOLERANCE {
                    Some(Singularity::Elbow)
                } else {
                    None
                };
                let configuration = Configuration {
                    shoulder: if shoulder_sign > 0.0 { Shoulder::Left } else { Shoulder::Right },
                    // Mirrored through the base with the shoulder, so "up" stays up.
                    elbow: if elbow_sign * shoulder_sign > 0.0 { Elbow::Up } else { Elbow::Down },
                    wrist: if (wrist_sign < 0.0) == (shoulder_sign > 0.0) {
                        Wrist::NotFlipped
                    } else {
                        Wrist::Flipped
                    },
                };
                solutions.push_distinct(IkSolution { joints, configuration, singularity });
            }
        }
    }
    if solutions.is_empty() {
        return Err(out_of_reach.unwrap_or(IkError::OutOfReach {
            needed: f64::NAN,
            min: (a2.abs() - a3.abs()).abs(),
            max: a2.abs() + a3.abs(),
        }));
    }
    Ok(solutions)
}

/// The TCP pose error of `q` against `target`: position (m) and rotation vector (rad), base
/// frame, as the geometric Jacobian's rows.
fn pose_error(model: &RobotModel, target: &EffectorPose, q: &Joints) -> Vector6<f64> {
    let pose = forward(model, q);
    let e_p = target.position - pose.position;
    // `vee(R − Rᵀ)/2 = sin θ·axis` of the rotation left: exact to rounding near zero, where
    // the angle from `acos` of the trace is not.
    let r = (target.rotation * pose.rotation.inverse()).into_inner();
    let e_o = Vector3::new(r[(2, 1)] - r[(1, 2)], r[(0, 2)] - r[(2, 0)], r[(1, 0)] - r[(0, 1)]) * 0.5;
    Vector6::new(e_p.x, e_p.y, e_p.z, e_o.x, e_o.y, e_o.z)
}

/// Newton steps on the model's own chain from `q0` until the residual is under
/// [`REFINED_TOLERANCE`]; `None` if it does not get there.
pub fn refine(model: &RobotModel, target: &EffectorPose, q0: &Joints) -> Option<Joints> {
    let mut q = *q0;
    for _ in 0..12 {
        let e = pose_error(model, target, &q);
        let (e_p, e_o) = (e.fixed_rows::<3>(0).norm(), e.fixed_rows::<3>(3).norm());
        if e_p <= REFINED_TOLERANCE && e_o <= REFINED_TOLERANCE {
            return Some(q.map(wrap_to_pi));
        }
        let (_, j) = forward_and_jacobian(model, &q);
        let step = j.lu().solve(&e)?;
        q += step;
    }
    None
}

/// The branch a joint configuration is on (what [`inverse`] labels its solutions with): the
/// label of the solution nearest `q` of its own flange pose; `None` if the closed form finds
/// none (it always does for a pose the arm is in).
pub fn configuration_of(model: &RobotModel, q: &Joints) -> Option<Configuration> {
    let pose = forward(&model.with_tool(crate::model::Tool::FLANGE), q);
    let all = closed_form(model, &Rigid { r: pose.rotation.into_inner(), p: pose.position }, Some(q)).ok()?;
    all.as_slice()
        .iter()
        .min_by(|a, b| distance(&a.joints, q).total_cmp(&distance(&b.joints, q)))
        .map(|s| s.configuration)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Calibration, CalibrationSource, MODELS, StandardDh, Tool};

    fn residual(model: &RobotModel, target: &EffectorPose, q: &Joints) -> (f64, f64) {
        let e = pose_error(model, target, q);
        (e.fixed_rows::<3>(0).norm(), e.fixed_rows::<3>(3).norm())
    }

    fn random_joints(seed: &mut u64) -> Joints {
        Joints::from_fn(|_, _| {
            *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((*seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2.0 * PI
        })
    }

    #[test]
    fn every_solution_of_random_poses_reaches_the_pose_on_every_model() {
        let mut seed = 7;
        for spec in MODELS {
            let model = RobotModel::new(*spec);
            for _ in 0..500 {
                let q = random_joints(&mut seed);
                let pose = forward(&model, &q);
                let all = inverse(&model, &pose, Some(&q)).unwrap();
                assert!(!all.is_empty());
                for s in all.as_slice() {
                    let (ep, eo) = residual(&model, &pose, &s.joints);
                    assert!(
                        ep < 1e-10 && eo < 1e-10,
                        "{} q={q:?} sol={:?}: {ep:e} {eo:e}",
                        spec.name,
                        s.joints
                    );
                    assert!(s.joints.iter().all(|v| *v > -PI && *v <= PI));
                }
                // The joints the pose came from are among the solutions, nearest first.
                let q_wrapped = q.map(wrap_to_pi);
                assert!(distance(&all.as_slice()[0].joints, &q_wrapped) < 1e-7, "{} {q:?}", spec.name);
            }
        }
    }

    #[test]
    fn a_generic_pose_has_eight_solutions_each_on_its_own_branch() {
        let model = RobotModel::ur10();
        let q = Joints::new(0.3, -1.2, 1.4, -1.7, -1.3, 0.4);
        let all = inverse(&model, &forward(&model, &q), None).unwrap();
        assert_eq!(all.len(), 8);
        let distinct: std::collections::HashSet<_> = all
            .as_slice()
            .iter()
            .map(|s| {
                (s.configuration.shoulder as u8, s.configuration.elbow as u8, s.configuration.wrist as u8)
            })
            .collect();
        assert_eq!(distinct.len(), 8);
    }

    #[test]
    fn home_is_shoulder_left_elbow_up_wrist_not_flipped() {
        for name in ["ur10", "ur5e", "ur10-coppeliasim"] {
            let model = RobotModel::named(name).unwrap();
            let home = Joints::from(model.home());
            assert_eq!(
                configuration_of(&model, &home),
                Some(Configuration { shoulder: Shoulder::Left, elbow: Elbow::Up, wrist: Wrist::NotFlipped }),
                "{name}"
            );
        }
    }

    #[test]
    fn the_wrist_singularity_is_reported_and_q6_follows_near() {
        let model = RobotModel::ur10();
        let q = Joints::new(0.2, -1.0, 1.2, -1.5, 0.0, 0.7);
        let pose = forward(&model, &q);
        let near = Joints::new(0.2, -1.0, 1.2, -1.5, 0.0, 2.0);
        let all = inverse(&model, &pose, Some(&near)).unwrap();
        let first = all.as_slice()[0];
        assert_eq!(first.singularity, Some(Singularity::Wrist));
        assert!((first.joints[5] - 2.0).abs() < 1e-12, "q6 is the free joint, chosen as near's");
        let (ep, eo) = residual(&model, &pose, &first.joints);
        assert!(ep < 1e-10 && eo < 1e-10, "{ep:e} {eo:e}");
        // On the singular shoulder branch both wrist branches are one: 2 + 4 solutions.
        let singular = all.as_slice().iter().filter(|s| s.singularity == Some(Singularity::Wrist)).count();
        assert_eq!((singular, all.len()), (2, 6));
    }

    #[test]
    fn a_calibrated_model_is_the_controllers_standard_dh_chain_exactly() {
        let nominal = RobotModel::named("ur10e").unwrap();
        let mut dh = StandardDh::nominal(nominal.spec().geometry);
        dh.theta = [2e-4, -1e-4, 5e-5, 3e-4, -2e-4, 1e-4];
        dh.a = dh.a.map(|a| a + 1e-4);
        dh.d = dh.d.map(|d| d - 2e-4);
        dh.alpha = std::array::from_fn(|i| dh.alpha[i] + 1e-4 * (i as f64 - 2.5));
        let calibration = Calibration { source: CalibrationSource::Controller, dh, checksum: [0; 6] };
        let model = nominal.with_calibration(calibration);
        let mut seed = 3;
        for _ in 0..100 {
            let q = random_joints(&mut seed);
            // UR's own product: Π Rz(q_i + θ_i)·Tz(d_i)·Tx(a_i)·Rx(α_i).
            let identity = Rigid { r: Matrix3::identity(), p: Vector3::zeros() };
            let chain = (0..6).fold(identity, |t, i| {
                t.then(&link(q[i] + dh.theta[i], dh.d[i], dh.a[i], dh.alpha[i].sin_cos()))
            });
            let pose = forward(&model, &q);
            assert!((pose.position - chain.p).norm() < 1e-14);
            assert!((pose.rotation.matrix() - chain.r).norm() < 1e-14);
        }
        // And the calibration moves the TCP by millimetres: it is not a rounding matter.
        let q = Joints::from(nominal.home());
        let gap = (forward(&model, &q).position - forward(&nominal, &q).position).norm();
        assert!(gap > 5e-4, "{gap}");
    }

    #[test]
    fn the_shoulder_singularity_is_reported_and_still_exact() {
        // The wrist centre in the plane of axes 1 and 2: a2·c2 + a3·c23 + d5·s234 = 0.
        let model = RobotModel::ur10();
        let g = model.spec().geometry;
        let (q2, q23) = (-FRAC_PI_2, 1.4_f64);
        let q234 = (-(g.a2 * q2.cos() + g.a3 * q23.cos()) / g.d5).asin();
        let q = Joints::new(0.3, q2, q23 - q2, q234 - q23, -1.1, 0.2);
        let pose = forward(&model, &q);
        let all = inverse(&model, &pose, Some(&q)).unwrap();
        assert!(all.as_slice().iter().any(|s| s.singularity == Some(Singularity::Shoulder)), "{all:?}");
        for s in all.as_slice() {
            let (ep, eo) = residual(&model, &pose, &s.joints);
            assert!(ep < 1e-10 && eo < 1e-10, "{:?}: {ep:e} {eo:e}", s.joints);
        }
    }

    #[test]
    fn unreachable_poses_say_why() {
        let model = RobotModel::ur10();
        let mut pose = forward(&model, &Joints::from(model.home()));
        pose.position = Vector3::new(3.0, 0.0, 0.5);
        assert!(matches!(inverse(&model, &pose, None), Err(IkError::OutOfReach { .. })));
        // The wrist centre on the base axis, where the shoulder offset cannot put it.
        pose.position = Vector3::new(0.0, 0.0, 0.8) + pose.rotation * Vector3::new(0.0, 0.0, 0.0922);
        let e = inverse(&model, &pose, None).unwrap_err();
        assert!(matches!(e, IkError::NearBaseAxis { .. }), "{e}");
        assert!(e.to_string().contains("too close to the base axis"));
    }

    #[test]
    fn a_tool_and_a_calibration_are_honoured() {
        let nominal = RobotModel::named("ur5e").unwrap();
        let tool = Tool::new([0.01, -0.02, 0.15, 0.1, 0.2, -0.3]).unwrap();
        let mut dh = StandardDh::nominal(nominal.spec().geometry);
        dh.theta = [1e-4, -2e-4, 3e-4, 1e-4, -1e-4, 2e-4];
        dh.a[1] += 3e-4;
        dh.a[2] -= 2e-4;
        dh.d[3] += 1e-4;
        dh.alpha[1] += 1e-4;
        dh.alpha[2] -= 2e-4;
        let calibration = Calibration { source: CalibrationSource::File, dh, checksum: dh.checksums() };
        for model in [nominal.with_tool(tool), nominal.with_tool(tool).with_calibration(calibration)] {
            let mut seed = 11;
            for _ in 0..200 {
                let q = random_joints(&mut seed);
                let pose = forward(&model, &q);
                let all = inverse(&model, &pose, Some(&q)).unwrap();
                let tolerance = if model.is_nominal() { 1e-10 } else { REFINED_TOLERANCE };
                for s in all.as_slice() {
                    let (ep, eo) = residual(&model, &pose, &s.joints);
                    assert!(ep <= tolerance && eo <= tolerance, "{ep:e} {eo:e}");
                }
            }
        }
    }
}
