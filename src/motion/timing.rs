//! Time-optimal timing of a path under joint speed and acceleration limits, with bounded jerk
//! (docs/control-law.md, "Time-optimal timing").
//!
//! The path is known through its joint-space derivatives `q'(r)`, `q''(r)` on a grid of `r`
//! (exact for joint paths; from the closed-form IK of the Cartesian path otherwise, the grid
//! refined where the joints turn fast). With `x = ṙ²` and `u = r̈`, the limits are, at each grid
//! point and for each joint `j`, `|q'_j|·√x ≤ v_j` and `|q'_j·u + q''_j·x| ≤ a_j`: linear in
//! `(u, x)`, so the feasible `u` for a given `x` is an interval found in closed form. The
//! parameterisation is TOPP-RA's (Pham & Pham 2018): a backward pass computes, at each grid
//! point, the largest `x` from which the end can still be reached at rest (the controllable
//! set), and a forward pass takes the largest feasible `u` that stays inside it. Between grid
//! points `u` is constant, so `ṙ(t)` is piecewise linear and `r̈` piecewise constant.
//!
//! A bang-bang `r̈` has unbounded jerk. The profile is resampled in time and `ṙ(t)` is averaged
//! over a window `τ` (a box filter): `r̈` becomes continuous with `|d r̈/dt| ≤ 2·max|r̈|/τ`, and
//! the move lasts `τ` longer. The smoothed profile is then checked against the limits at every
//! sample and slowed uniformly by the smallest factor that keeps every joint within them, so
//! the planned joint motion never exceeds a limit.

use std::sync::Arc;

use super::path::{CartesianPath, JointPath};
use super::quintic::{QuinticScaling, Scaling};
use crate::kinematics::inverse::{inverse, wrap_to_pi};
use crate::kinematics::{EffectorPose, Joints};
use crate::model::{JointLimits, RobotModel};

/// Grid intervals per path segment before refinement.
pub const GRID_PER_SEGMENT: usize = 400;
/// Largest joint step (rad) between neighbouring grid points of a Cartesian path; larger steps
/// are halved (near a singularity the joints turn fast for a short stretch of the path).
pub const MAX_GRID_JOINT_STEP: f64 = 0.01;
/// How many times an interval may be halved.
const MAX_REFINEMENT: u32 = 14;
/// Time step of the resampled profile (s).
pub const PROFILE_STEP: f64 = 0.001;
/// Most samples a profile holds; a longer move takes a coarser step.
const MAX_PROFILE_SAMPLES: usize = 200_000;
/// The smoothing window, as a fraction of the time-optimal duration, and its bounds (s).
const SMOOTHING_FRACTION: f64 = 0.05;
const SMOOTHING_MIN: f64 = 0.01;
const SMOOTHING_MAX: f64 = 0.04;
/// Bisection steps when looking for the largest feasible `x`.
const BISECTION_STEPS: usize = 60;
/// Longest time-optimal duration (s); a path that would take longer passes through a
/// singularity the arm cannot cross at any speed.
pub const MAX_TIMED_DURATION: f64 = 600.0;

/// Why a path cannot be timed.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum TimingError {
    /// The IK has no solution at some point of the path.
    #[error("the path leaves the arm's reach at {fraction:.0} % of its length (waypoint {segment})")]
    Unreachable {
        /// Where along the path (0..100 %).
        fraction: f64,
        /// The waypoint being approached there.
        segment: usize,
    },
    /// The joints would have to move infinitely fast: the path crosses a singularity.
    #[error(
        "the path needs {duration:.1} s or more: near {fraction:.0} % of its length (waypoint {segment}) it crosses a singularity where the joints would have to turn without bound"
    )]
    Singular {
        /// Time found before giving up (s).
        duration: f64,
        /// Where along the path (0..100 %).
        fraction: f64,
        /// The waypoint being approached there.
        segment: usize,
    },
}

/// Joint-space derivatives of a path on a grid of `r`.
#[derive(Debug, Clone, PartialEq)]
pub struct PathSamples {
    r: Vec<f64>,
    q: Vec<Joints>,
    dq: Vec<Joints>,
    ddq: Vec<Joints>,
    segment: Vec<usize>,
    /// For a Cartesian path: the TCP's path length per unit `r` (`s'`, m) and its derivative
    /// (`s''`, m), for caps on the TCP's speed and acceleration along the path. Empty for joint
    /// paths.
    ds: Vec<f64>,
    dds: Vec<f64>,
    /// Grid points where the path is at rest: its corners without a blend, where it turns on
    /// the spot.
    rests: Vec<usize>,
}

/// The limits a timing respects: each joint's speed (rad/s) and acceleration (rad/s²) and, for
/// a Cartesian path, the TCP's speed (m/s) and acceleration (m/s²) along it (infinite when not
/// capped).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimingLimits {
    /// Per joint (rad/s).
    pub speed: [f64; 6],
    /// Per joint (rad/s²).
    pub acceleration: [f64; 6],
    /// Of the TCP along a Cartesian path (m/s).
    pub tool_speed: f64,
    /// Of the TCP along a Cartesian path, `d²s/dt²` (m/s²).
    pub tool_acceleration: f64,
}

impl TimingLimits {
    /// The model's joint limits times `margin ∈ (0, 1]`, the TCP uncapped.
    pub fn of_joints(limits: &JointLimits, margin: f64) -> Self {
        Self {
            speed: std::array::from_fn(|j| limits.speed_max[j] * margin),
            acceleration: std::array::from_fn(|j| limits.acceleration_max[j] * margin),
            tool_speed: f64::INFINITY,
            tool_acceleration: f64::INFINITY,
        }
    }

    /// Also no joint faster than `speed` (rad/s) nor accelerating more than `acceleration`
    /// (rad/s²): on a joint line the leading joint (the one that moves farthest) reaches them,
    /// the others scaled to arrive with it, as UR's `movej`.
    pub fn with_joint_caps(mut self, speed: Option<f64>, acceleration: Option<f64>) -> Self {
        if let Some(v) = speed {
            self.speed = self.speed.map(|s| s.min(v));
        }
        if let Some(a) = acceleration {
            self.acceleration = self.acceleration.map(|s| s.min(a));
        }
        self
    }

    /// Also the TCP no faster than `speed` (m/s) nor accelerating more than `acceleration`
    /// (m/s²) along the path, as UR's `movel`.
    pub fn with_tool_caps(mut self, speed: Option<f64>, acceleration: Option<f64>) -> Self {
        self.tool_speed = speed.unwrap_or(self.tool_speed);
        self.tool_acceleration = acceleration.unwrap_or(self.tool_acceleration);
        self
    }
}

impl PathSamples {
    /// A joint path's exact derivatives on a grid of `GRID_PER_SEGMENT` per segment, plus its
    /// corners without a blend (at rest there; the derivative there is the outgoing one).
    pub fn of_joint_path(path: &JointPath, segments: usize) -> Self {
        let n = GRID_PER_SEGMENT * segments.max(1);
        let grid = with_rests((0..=n).map(|i| i as f64 / n as f64), &path.rests());
        let mut samples = Self::with_capacity(grid.len());
        for (r, rest) in grid {
            let p = path.sample(r);
            if rest {
                samples.rests.push(samples.r.len());
            }
            samples.r.push(r);
            samples.q.push(p.position);
            samples.dq.push(p.derivative);
            samples.ddq.push(p.second_derivative);
            samples.segment.push(p.segment);
        }
        samples
    }

    /// A Cartesian path's joints from the closed-form IK (nearest solution to the previous
    /// point, from `q0`), the grid halved where a joint steps more than [`MAX_GRID_JOINT_STEP`],
    /// derivatives by finite differences.
    pub fn of_cartesian_path(
        model: &RobotModel,
        path: &CartesianPath,
        q0: &Joints,
        segments: usize,
    ) -> Result<Self, TimingError> {
        let n = GRID_PER_SEGMENT * segments.max(1);
        let mut samples = Self::with_capacity(n + 1);
        samples.r.push(0.0);
        samples.q.push(*q0);
        samples.segment.push(0);
        for (r_b, rest) in with_rests((1..=n).map(|i| i as f64 / n as f64), &path.rests()) {
            let (r_a, q_a) = (samples.r[samples.r.len() - 1], samples.q[samples.q.len() - 1]);
            let q_b = ik_near(model, path, r_b, &q_a)?;
            samples.refine(model, path, (r_a, q_a), (r_b, q_b), 0)?;
            if rest {
                samples.rests.push(samples.r.len() - 1);
            }
        }
        // Differences within each stretch between rests: a kink is not smeared into its
        // neighbours' second derivatives.
        let mut bounds = vec![0];
        bounds.extend(samples.rests.iter().copied());
        bounds.push(samples.r.len() - 1);
        let (mut dq, mut ddq) =
            (vec![Joints::zeros(); samples.r.len()], vec![Joints::zeros(); samples.r.len()]);
        for w in bounds.windows(2) {
            let (d, dd) = differences(&samples.r[w[0]..=w[1]], &samples.q[w[0]..=w[1]]);
            dq[w[0]..=w[1]].copy_from_slice(&d);
            ddq[w[0]..=w[1]].copy_from_slice(&dd);
        }
        (samples.dq, samples.ddq) = (dq, ddq);
        samples.measure_tool_path(path);
        Ok(samples)
    }

    fn with_capacity(n: usize) -> Self {
        Self {
            r: Vec::with_capacity(n),
            q: Vec::with_capacity(n),
            dq: Vec::with_capacity(n),
            ddq: Vec::with_capacity(n),
            segment: Vec::with_capacity(n),
            ds: Vec::new(),
            dds: Vec::new(),
            rests: Vec::new(),
        }
    }

    /// `s'(r) = |p'(r)|` at each grid point from the path's own derivative, `s''` by the
    /// three-point difference on the grid.
    fn measure_tool_path(&mut self, path: &CartesianPath) {
        self.ds = self.r.iter().map(|&r| path.sample(r).d_position.norm()).collect();
        let n = self.r.len();
        self.dds = vec![0.0; n];
        for i in 1..n.saturating_sub(1) {
            let (h0, h1) = (self.r[i] - self.r[i - 1], self.r[i + 1] - self.r[i]);
            let (a, b, c) = (self.ds[i - 1], self.ds[i], self.ds[i + 1]);
            self.dds[i] = (c * (h0 * h0) - a * (h1 * h1) + b * (h1 * h1 - h0 * h0)) / (h0 * h1 * (h0 + h1));
        }
        if n >= 3 {
            self.dds[0] = self.dds[1];
            self.dds[n - 1] = self.dds[n - 2];
        }
    }

    /// `s'`, `s''` of the TCP's path length at grid point `i` (zero for a joint path).
    fn tool_at(&self, i: usize) -> (f64, f64) {
        (self.ds.get(i).copied().unwrap_or(0.0), self.dds.get(i).copied().unwrap_or(0.0))
    }

    /// `s'`, `s''` at `r`, interpolated linearly between grid points.
    fn tool_derivatives_at(&self, r: f64) -> (f64, f64) {
        if self.ds.is_empty() {
            return (0.0, 0.0);
        }
        let i = self.r.partition_point(|&x| x <= r).clamp(1, self.r.len() - 1);
        let (r0, r1) = (self.r[i - 1], self.r[i]);
        let w = if r1 > r0 { ((r - r0) / (r1 - r0)).clamp(0.0, 1.0) } else { 0.0 };
        (self.ds[i - 1] * (1.0 - w) + self.ds[i] * w, self.dds[i - 1] * (1.0 - w) + self.dds[i] * w)
    }

    /// Pushes the points after `a` up to `b`, halving the interval while a joint steps too far.
    fn refine(
        &mut self,
        model: &RobotModel,
        path: &CartesianPath,
        a: (f64, Joints),
        b: (f64, Joints),
        depth: u32,
    ) -> Result<(), TimingError> {
        if (b.1 - a.1).amax() > MAX_GRID_JOINT_STEP && depth < MAX_REFINEMENT {
            let mid_r = 0.5 * (a.0 + b.0);
            let mid = (mid_r, ik_near(model, path, mid_r, &a.1)?);
            self.refine(model, path, a, mid, depth + 1)?;
            // Continue from the midpoint actually pushed, so the branch follows the path.
            let last = (self.r[self.r.len() - 1], self.q[self.q.len() - 1]);
            let b = (b.0, unwrap_near(&b.1, &last.1));
            return self.refine(model, path, last, b, depth + 1);
        }
        self.r.push(b.0);
        self.q.push(b.1);
        self.segment.push(path.sample(b.0).segment);
        Ok(())
    }

    /// How many grid points.
    pub fn len(&self) -> usize {
        self.r.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.r.is_empty()
    }

    /// The grid's `r` values.
    pub fn grid(&self) -> &[f64] {
        &self.r
    }

    /// The joints at each grid point (rad).
    pub fn joints(&self) -> &[Joints] {
        &self.q
    }

    /// `q'`, `q''` at `r`, interpolated linearly between grid points.
    pub fn derivatives_at(&self, r: f64) -> (Joints, Joints) {
        let i = self.r.partition_point(|&x| x <= r).clamp(1, self.r.len() - 1);
        let (r0, r1) = (self.r[i - 1], self.r[i]);
        let w = if r1 > r0 { ((r - r0) / (r1 - r0)).clamp(0.0, 1.0) } else { 0.0 };
        let (dq1, ddq1) = self.arriving(i);
        (self.dq[i - 1] * (1.0 - w) + dq1 * w, self.ddq[i - 1] * (1.0 - w) + ddq1 * w)
    }

    /// `q'`, `q''` at grid point `i` as the interval before it sees them: at a rest (a corner
    /// without a blend, whose own derivative is the outgoing one) the incoming side's.
    fn arriving(&self, i: usize) -> (Joints, Joints) {
        if self.rests.binary_search(&i).is_ok() {
            (self.dq[i - 1], self.ddq[i - 1])
        } else {
            (self.dq[i], self.ddq[i])
        }
    }

    /// `q(r)`, cubic Hermite between grid points with the grid's `q'` (rad): continuous in
    /// `q'`, so a secant over one tick does not jump where it crosses a grid point.
    pub fn joints_at(&self, r: f64) -> Joints {
        let i = self.r.partition_point(|&x| x <= r).clamp(1, self.r.len() - 1);
        let (r0, r1) = (self.r[i - 1], self.r[i]);
        let h = r1 - r0;
        if h <= 0.0 {
            return self.q[i];
        }
        let w = ((r - r0) / h).clamp(0.0, 1.0);
        let (w2, w3) = (w * w, w * w * w);
        self.q[i - 1] * (2.0 * w3 - 3.0 * w2 + 1.0)
            + self.dq[i - 1] * ((w3 - 2.0 * w2 + w) * h)
            + self.q[i] * (-2.0 * w3 + 3.0 * w2)
            + self.arriving(i).0 * ((w3 - w2) * h)
    }

    fn segment_at(&self, r: f64) -> usize {
        let i = self.r.partition_point(|&x| x <= r).min(self.r.len() - 1);
        self.segment[i]
    }
}

/// `grid` (increasing, in [0, 1]) with the `rests` (r values) added, each point flagged when
/// it is a rest; a rest within 1e-9 of a grid point replaces it.
fn with_rests(grid: impl Iterator<Item = f64>, rests: &[f64]) -> Vec<(f64, bool)> {
    let mut points: Vec<(f64, bool)> = grid.map(|r| (r, false)).collect();
    for &rest in rests {
        match points.iter().position(|&(r, _)| r >= rest - 1e-9) {
            Some(i) if (points[i].0 - rest).abs() <= 1e-9 => points[i] = (rest, true),
            Some(i) => points.insert(i, (rest, true)),
            None => points.push((rest, true)),
        }
    }
    points
}

/// Second-order differences of `q` on the (non-uniform) grid `r` (the three-point formulas,
/// exact for quadratics); at the ends the slope of the quadratic through the first (last)
/// three points.
fn differences(r: &[f64], q: &[Joints]) -> (Vec<Joints>, Vec<Joints>) {
    let n = r.len();
    let mut dq = vec![Joints::zeros(); n];
    let mut ddq = vec![Joints::zeros(); n];
    if n < 3 {
        if n == 2 {
            let slope = (q[1] - q[0]) / (r[1] - r[0]);
            dq = vec![slope; 2];
        }
        return (dq, ddq);
    }
    for i in 1..n - 1 {
        let (h0, h1) = (r[i] - r[i - 1], r[i + 1] - r[i]);
        let (a, b, c) = (q[i - 1], q[i], q[i + 1]);
        dq[i] = (c * (h0 * h0) - a * (h1 * h1) + b * (h1 * h1 - h0 * h0)) / (h0 * h1 * (h0 + h1));
        ddq[i] = ((c - b) / h1 - (b - a) / h0) * (2.0 / (h0 + h1));
    }
    let m = n - 1;
    dq[0] = dq[1] - ddq[1] * (r[1] - r[0]);
    ddq[0] = ddq[1];
    dq[m] = dq[m - 1] + ddq[m - 1] * (r[m] - r[m - 1]);
    ddq[m] = ddq[m - 1];
    (dq, ddq)
}

fn unwrap_near(q: &Joints, near: &Joints) -> Joints {
    Joints::from_fn(|i, _| near[i] + wrap_to_pi(q[i] - near[i]))
}

fn ik_near(model: &RobotModel, path: &CartesianPath, r: f64, near: &Joints) -> Result<Joints, TimingError> {
    let p = path.sample(r);
    let pose = EffectorPose { position: p.position, rotation: p.rotation };
    let unreachable = TimingError::Unreachable { fraction: 100.0 * r, segment: p.segment };
    let solutions = inverse(model, &pose, Some(near)).map_err(|_| unreachable)?;
    let first = solutions.as_slice().first().ok_or(unreachable)?;
    Ok(unwrap_near(&first.joints, near))
}

/// The interval of `u` that keeps every joint's acceleration, and the TCP's along the path,
/// within `limits` at grid point `i` and `x = ṙ²`, or `None`.
fn acceleration_bounds(samples: &PathSamples, i: usize, x: f64, limits: &TimingLimits) -> Option<(f64, f64)> {
    let (dq, ddq) = (&samples.dq[i], &samples.ddq[i]);
    let (ds, dds) = samples.tool_at(i);
    let terms =
        (0..6).map(|j| (dq[j], ddq[j], limits.acceleration[j])).chain([(ds, dds, limits.tool_acceleration)]);
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    for (d, dd, a) in terms {
        if d.abs() < 1e-12 {
            if dd.abs() * x > a {
                return None;
            }
            continue;
        }
        let (l, h) = ((-a - dd * x) / d, (a - dd * x) / d);
        let (l, h) = if d > 0.0 { (l, h) } else { (h, l) };
        lo = lo.max(l);
        hi = hi.min(h);
    }
    (lo <= hi).then_some((lo, hi))
}

/// The largest `x ∈ [0, top]` for which `feasible` holds, knowing it holds at 0 and that the
/// set where it holds is an interval from 0.
fn largest_feasible(top: f64, feasible: impl Fn(f64) -> bool) -> f64 {
    if feasible(top) {
        return top;
    }
    let (mut lo, mut hi) = (0.0, top);
    for _ in 0..BISECTION_STEPS {
        let mid = 0.5 * (lo + hi);
        if feasible(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

/// A time law sampled at a fixed step: `r`, `ṙ`, `r̈` at `t = k·step`.
#[derive(Debug, Clone, PartialEq)]
pub struct TimingProfile {
    step: f64,
    samples: Vec<[f64; 3]>,
    /// The time-optimal duration before smoothing and slowing (s), for reports.
    optimal: f64,
}

impl TimingProfile {
    /// `t_f` (s).
    pub fn duration(&self) -> f64 {
        self.step * (self.samples.len() - 1) as f64
    }

    /// The unsmoothed time-optimal duration (s): TOPP-RA's answer on the same grid.
    pub fn optimal_duration(&self) -> f64 {
        self.optimal
    }

    /// `r, ṙ, r̈` at `t`: cubic Hermite in `r` between samples (matching `ṙ` at both), linear in
    /// `ṙ` and `r̈`; at rest before the start and after the end.
    pub fn sample(&self, t: f64) -> Scaling {
        let last = self.samples.len() - 1;
        if t <= 0.0 {
            return Scaling { r: 0.0, r_dot: 0.0, r_ddot: 0.0 };
        }
        if t >= self.duration() {
            return Scaling { r: 1.0, r_dot: 0.0, r_ddot: 0.0 };
        }
        let k = (t / self.step).min(last as f64);
        let i = (k as usize).min(last - 1);
        let w = k - i as f64;
        let ([r0, v0, a0], [r1, v1, a1]) = (self.samples[i], self.samples[i + 1]);
        let h = self.step;
        let (w2, w3) = (w * w, w * w * w);
        let r = (2.0 * w3 - 3.0 * w2 + 1.0) * r0
            + (w3 - 2.0 * w2 + w) * h * v0
            + (-2.0 * w3 + 3.0 * w2) * r1
            + (w3 - w2) * h * v1;
        Scaling { r, r_dot: v0 + (v1 - v0) * w, r_ddot: a0 + (a1 - a0) * w }
    }

    /// Every sample, `[r, ṙ, r̈]`, `step` apart.
    pub fn samples(&self) -> (&[[f64; 3]], f64) {
        (&self.samples, self.step)
    }
}

/// What the time-optimal timing of a path found.
#[derive(Debug, Clone, PartialEq)]
pub struct TimedPath {
    /// The smoothed profile at full speed.
    pub profile: TimingProfile,
    /// Largest joint jerk of the planned motion (rad/s³), at full speed.
    pub peak_jerk: f64,
}

/// The time-optimal, jerk-bounded timing of `samples` under `limits`' speed and acceleration
/// limits, each multiplied by `margin ∈ (0, 1]`.
pub fn time_optimal(
    samples: &PathSamples,
    limits: &JointLimits,
    margin: f64,
) -> Result<TimedPath, TimingError> {
    time_optimal_within(samples, &TimingLimits::of_joints(limits, margin))
}

/// The time-optimal, jerk-bounded timing of `samples` under `limits` (joints and TCP).
pub fn time_optimal_within(samples: &PathSamples, limits: &TimingLimits) -> Result<TimedPath, TimingError> {
    let n = samples.len();
    // The largest x each grid point allows on its own: speed, then acceleration feasibility.
    let mut x_max: Vec<f64> = (0..n)
        .map(|i| {
            let dq = &samples.dq[i];
            let (ds, _) = samples.tool_at(i);
            let speed = (0..6)
                .map(|j| (dq[j].abs(), limits.speed[j]))
                .chain([(ds, limits.tool_speed)])
                .filter(|&(d, _)| d > 1e-12)
                .map(|(d, v)| (v / d).powi(2))
                .fold(1e12, f64::min);
            largest_feasible(speed, |x| acceleration_bounds(samples, i, x, limits).is_some())
        })
        .collect();
    // A corner without a blend is passed at rest.
    for &i in &samples.rests {
        x_max[i] = 0.0;
    }
    // Smoothing lets the speed overshoot a narrow dip (near a singularity) and the path's
    // curvature adds to the accelerations: the smallest uniform slow-down that keeps every
    // sample within the limits removes both. (Lowering the caps only where a limit breaks and
    // timing again was tried: the backward pass spreads a lowered cap far, and the moves came
    // out longer.)
    let (profile, step, optimal) = parameterize(samples, limits, &x_max)?;
    let (speeds, accelerations) = limit_ratios(samples, &profile, step, limits);
    let worst = speeds.iter().chain(accelerations.iter()).copied().fold(1.0, f64::max);
    let slow = TimingProfile { step, samples: profile, optimal }.stretched(worst);
    let peak_jerk = peak_jerk(samples, &slow);
    Ok(TimedPath { profile: slow, peak_jerk })
}

/// `max |q̇_j|/v_j` and `max √(|q̈_j|/a_j)` at each sample (the factors by which time must
/// stretch there), by differences of the joints the arm will be sent (the interpolated path at
/// each sample), so nothing between grid points escapes; the TCP's `ṡ` and `s̈` along the path
/// likewise, from the profile.
fn limit_ratios(
    samples: &PathSamples,
    profile: &[[f64; 3]],
    step: f64,
    limits: &TimingLimits,
) -> (Vec<f64>, Vec<f64>) {
    let (v, a) = (&limits.speed, &limits.acceleration);
    let joints: Vec<Joints> = profile.iter().map(|s| samples.joints_at(s[0])).collect();
    let mut speeds = vec![0.0; joints.len()];
    let mut accelerations = vec![0.0; joints.len()];
    for k in 1..joints.len() {
        let speed = (joints[k] - joints[k - 1]) / step;
        speeds[k] = (0..6).map(|j| speed[j].abs() / v[j]).fold(0.0, f64::max);
        if k + 1 < joints.len() {
            let accel = (joints[k + 1] - joints[k] * 2.0 + joints[k - 1]) / (step * step);
            accelerations[k] = (0..6).map(|j| (accel[j].abs() / a[j]).sqrt()).fold(0.0, f64::max);
        }
    }
    if !samples.ds.is_empty() {
        for (k, &[r, r_dot, r_ddot]) in profile.iter().enumerate() {
            let (ds, dds) = samples.tool_derivatives_at(r);
            speeds[k] = speeds[k].max(ds * r_dot / limits.tool_speed);
            let along = (ds * r_ddot + dds * r_dot * r_dot).abs();
            accelerations[k] = accelerations[k].max((along / limits.tool_acceleration).sqrt());
        }
    }
    (speeds, accelerations)
}

/// TOPP-RA's passes under the caps `x_max`, resampled in time and smoothed: the profile, its
/// step (s) and the unsmoothed duration (s).
fn parameterize(
    samples: &PathSamples,
    limits: &TimingLimits,
    x_max: &[f64],
) -> Result<(Vec<[f64; 3]>, f64, f64), TimingError> {
    let n = samples.len();
    // Backward pass: the largest x from which the end is still reached at rest.
    let mut reachable = vec![0.0; n];
    for i in (0..n - 1).rev() {
        let delta = samples.r[i + 1] - samples.r[i];
        let next = reachable[i + 1];
        reachable[i] = largest_feasible(x_max[i], |x| {
            acceleration_bounds(samples, i, x, limits).is_some_and(|(lo, _)| x + 2.0 * delta * lo <= next)
        });
    }
    // Forward pass: from rest, the largest feasible acceleration that stays controllable.
    let mut x = vec![0.0; n];
    let mut u = vec![0.0; n];
    for i in 0..n - 1 {
        let delta = samples.r[i + 1] - samples.r[i];
        let (lo, hi) = acceleration_bounds(samples, i, x[i], limits).unwrap_or((0.0, 0.0));
        let ui = hi.min((reachable[i + 1] - x[i]) / (2.0 * delta)).max(lo);
        x[i + 1] = (x[i] + 2.0 * delta * ui).clamp(0.0, reachable[i + 1]);
        u[i] = (x[i + 1] - x[i]) / (2.0 * delta);
    }
    // Times of the grid points.
    let mut t = vec![0.0; n];
    for i in 0..n - 1 {
        let delta = samples.r[i + 1] - samples.r[i];
        let speed = x[i].sqrt() + x[i + 1].sqrt();
        let dt = if speed > 0.0 { 2.0 * delta / speed } else { f64::INFINITY };
        t[i + 1] = t[i] + dt;
        if !t[i + 1].is_finite() || t[i + 1] > MAX_TIMED_DURATION {
            return Err(TimingError::Singular {
                duration: t[i].min(MAX_TIMED_DURATION),
                fraction: 100.0 * samples.r[i],
                segment: samples.segment_at(samples.r[i]),
            });
        }
    }
    let optimal = t[n - 1];
    let step = PROFILE_STEP.max(optimal / MAX_PROFILE_SAMPLES as f64);
    // ṙ at every step: linear within each grid interval (constant u).
    let count = (optimal / step).ceil() as usize + 1;
    let mut rate = Vec::with_capacity(count);
    let mut i = 0;
    for k in 0..count {
        let tk = k as f64 * step;
        while i + 1 < n - 1 && t[i + 1] <= tk {
            i += 1;
        }
        rate.push((x[i].sqrt() + u[i] * (tk - t[i])).clamp(0.0, f64::INFINITY));
    }
    rate.push(0.0);
    // Box filter of ṙ over the window (zero before and after): continuous r̈, bounded jerk.
    // Each stretch between rests (a corner without a blend, where the path turns on the spot)
    // is smoothed on its own, so the arm is at rest at the corner instead of passing it at the
    // filter's residual speed, which the kink would turn into a joint-velocity step.
    let window = (SMOOTHING_FRACTION * optimal).clamp(SMOOTHING_MIN, SMOOTHING_MAX);
    let m = ((window / step).round() as usize).max(1);
    let mut cuts: Vec<(usize, f64)> = Vec::with_capacity(samples.rests.len() + 1);
    for &i in &samples.rests {
        let k = ((t[i] / step).round() as usize).min(rate.len() - 1);
        if k > cuts.last().map_or(0, |c| c.0) {
            cuts.push((k, samples.r[i]));
        }
    }
    cuts.push((rate.len(), 1.0));
    let mut profile: Vec<[f64; 3]> = Vec::with_capacity(rate.len() + cuts.len() * m);
    let (mut k0, mut r0) = (0, 0.0);
    for (k1, r1) in cuts {
        profile.extend(smoothed_stretch(&rate[k0..k1], m, step, (r0, r1)));
        (k0, r0) = (k1, r1);
    }
    Ok((profile, step, optimal))
}

/// `[r, ṙ, r̈]` of one stretch of the profile from `r0` to `r1` at rest at both ends: `rate`
/// (its `ṙ` every `step`) box-filtered over `m` samples and integrated, scaled so that `r`
/// ends at `r1` exactly.
fn smoothed_stretch(rate: &[f64], m: usize, step: f64, (r0, r1): (f64, f64)) -> Vec<[f64; 3]> {
    let total = rate.len() + m;
    let mut smoothed = Vec::with_capacity(total);
    let mut sum = 0.0;
    for k in 0..total {
        sum += rate.get(k).copied().unwrap_or(0.0);
        if k >= m {
            sum -= rate[k - m];
        }
        smoothed.push(sum / m as f64);
    }
    let mut r = Vec::with_capacity(total);
    let mut acc = 0.0;
    r.push(0.0);
    for k in 1..total {
        acc += 0.5 * (smoothed[k - 1] + smoothed[k]) * step;
        r.push(acc);
    }
    let scale = (r1 - r0) / acc.max(f64::MIN_POSITIVE);
    let mut profile: Vec<[f64; 3]> = (0..total)
        .map(|k| {
            let (prev, next) = (smoothed[k.saturating_sub(1)], smoothed[(k + 1).min(total - 1)]);
            let span = if k == 0 || k + 1 == total { step } else { 2.0 * step };
            [r0 + r[k] * scale, smoothed[k] * scale, (next - prev) / span * scale]
        })
        .collect();
    if let Some(first) = profile.first_mut() {
        *first = [r0, 0.0, first[2]];
    }
    if let Some(last) = profile.last_mut() {
        *last = [r1, 0.0, last[2]];
    }
    profile
}

/// Largest joint jerk (rad/s³) along a timed path, by differences of the joint accelerations.
fn peak_jerk(samples: &PathSamples, profile: &TimingProfile) -> f64 {
    let mut previous: Option<Joints> = None;
    let mut peak: f64 = 0.0;
    for &[rk, vk, ak] in &profile.samples {
        let (dq, ddq) = samples.derivatives_at(rk);
        let acceleration = dq * ak + ddq * (vk * vk);
        if let Some(p) = previous {
            peak = peak.max((acceleration - p).amax() / profile.step);
        }
        previous = Some(acceleration);
    }
    peak
}

impl TimingProfile {
    /// The same profile `factor ≥ 1` times slower: `ṙ/k`, `r̈/k²`.
    pub fn stretched(&self, factor: f64) -> Self {
        if factor == 1.0 {
            return self.clone();
        }
        let samples = self.samples.iter().map(|&[r, v, a]| [r, v / factor, a / (factor * factor)]).collect();
        Self { step: self.step * factor, samples, optimal: self.optimal }
    }
}

/// How `r` advances with time along a move.
#[derive(Debug, Clone, PartialEq)]
pub enum TimeLaw {
    /// The seed's quintic over a given duration.
    Quintic(QuinticScaling),
    /// A time-optimal profile.
    Profile(Arc<TimingProfile>),
}

impl TimeLaw {
    /// `t_f` (s).
    pub fn duration(&self) -> f64 {
        match self {
            Self::Quintic(q) => q.duration(),
            Self::Profile(p) => p.duration(),
        }
    }

    /// `r, ṙ, r̈` at `t` (s).
    pub fn sample(&self, t: f64) -> Scaling {
        match self {
            Self::Quintic(q) => q.sample(t),
            Self::Profile(p) => p.sample(t),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::RobotModel;

    fn joint_line(delta: Joints) -> PathSamples {
        PathSamples::of_joint_path(&JointPath::new(&[Joints::zeros(), delta], 0.0), 1)
    }

    #[test]
    fn a_joint_line_is_a_smoothed_trapezoid_within_the_limits() {
        let limits = *RobotModel::ur10().limits();
        let delta = Joints::new(2.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        let timed = time_optimal(&joint_line(delta), &limits, 1.0).unwrap();
        // Trapezoid: accelerate at a to v, cruise, decelerate. v = 2.094 rad/s, a = 5 rad/s².
        let (v, a) = (limits.speed_max[0], limits.acceleration_max[0]);
        let trapezoid = 2.0 / v + v / a;
        let p = &timed.profile;
        assert!((p.optimal_duration() - trapezoid).abs() < 0.01, "{} vs {trapezoid}", p.optimal_duration());
        assert!(p.duration() >= trapezoid && p.duration() <= trapezoid + 0.06, "{}", p.duration());
        let (samples, step) = p.samples();
        let mut previous_accel = 0.0;
        for s in samples {
            assert!(s[1] * 2.0 <= v * (1.0 + 1e-9), "speed {}", s[1] * 2.0);
            assert!((s[2] * 2.0).abs() <= a * (1.0 + 1e-9), "acceleration {}", s[2] * 2.0);
            let jerk = (s[2] * 2.0 - previous_accel) / step;
            assert!(jerk.abs() <= 2.0 * a / 0.05 * 1.01, "jerk {jerk}");
            previous_accel = s[2] * 2.0;
        }
        assert_eq!(p.sample(p.duration() + 1.0).r, 1.0);
        let half = p.sample(p.duration() * 0.5).r;
        assert!((half - 0.5).abs() < 3e-3, "symmetric: r = {half} half-way");
    }

    #[test]
    fn a_short_joint_move_never_reaches_full_speed() {
        let limits = *RobotModel::ur10().limits();
        let timed = time_optimal(&joint_line(Joints::repeat(0.01)), &limits, 1.0).unwrap();
        // Triangle: 2·√(d/a).
        let triangle = 2.0 * (0.01f64 / 5.0).sqrt();
        assert!((timed.profile.optimal_duration() - triangle).abs() < 2e-3);
    }

    #[test]
    fn the_cartesian_samples_follow_the_arm_from_its_joints() {
        let model = RobotModel::ur10();
        let q0 = Joints::new(-0.6, -1.4, 1.6, -1.8, -0.9, 0.4);
        let start = crate::kinematics::forward(&model, &q0);
        let target =
            EffectorPose { position: start.position + nalgebra::Vector3::new(0.1, 0.1, -0.1), ..start };
        let path = CartesianPath::Line(super::super::path::CartesianLine::new(start, target));
        let samples = PathSamples::of_cartesian_path(&model, &path, &q0, 1).unwrap();
        assert_eq!(samples.joints()[0], q0);
        for (i, q) in samples.joints().iter().enumerate() {
            let p = crate::kinematics::forward(&model, q);
            assert!((p.position - path.sample(samples.grid()[i]).position).norm() < 1e-9);
        }
        let timed = time_optimal(&samples, model.limits(), 1.0).unwrap();
        assert!(timed.profile.duration() > 0.2 && timed.profile.duration() < 2.0);
    }

    #[test]
    fn a_corner_without_a_blend_is_timed_as_two_moves_from_rest_to_rest() {
        let limits = *RobotModel::ur10().limits();
        let (a, b) = (Joints::new(0.5, -0.3, 0.2, 0.0, 0.0, 0.0), Joints::new(0.5, 0.3, 0.6, 0.4, 0.0, 0.0));
        let path = JointPath::new(&[Joints::zeros(), a, b], 0.0);
        let samples = PathSamples::of_joint_path(&path, 2);
        let timed = time_optimal(&samples, &limits, 1.0).unwrap();
        let first = time_optimal(&joint_line(a), &limits, 1.0).unwrap().profile.duration();
        let second = time_optimal(&joint_line(b - a), &limits, 1.0).unwrap().profile.duration();
        let d = timed.profile.duration();
        // Before, the kink was invisible to the grid and the whole profile was slowed ~20x.
        assert!((d - (first + second)).abs() < 0.05 * (first + second), "{d} s vs {first} + {second} s");
        // At rest at the corner.
        let corner = path.rests()[0];
        let (profile, _) = timed.profile.samples();
        let at = profile.iter().find(|s| s[0] >= corner - 1e-12).unwrap();
        assert!(at[1].abs() < 1e-9 && (at[0] - corner).abs() < 1e-9, "{at:?}");
    }

    #[test]
    fn a_cartesian_corner_without_a_blend_comes_to_rest_and_keeps_the_limits() {
        let model = RobotModel::ur10();
        let q0 = Joints::new(-0.6, -1.4, 1.6, -1.8, -0.9, 0.4);
        let start = crate::kinematics::forward(&model, &q0);
        let at =
            |d: [f64; 3]| EffectorPose { position: start.position + nalgebra::Vector3::from(d), ..start };
        let poses = [start, at([0.0, 0.15, 0.0]), at([0.1, 0.15, 0.0])];
        let path =
            CartesianPath::Blended(Arc::new(super::super::path::BlendedCartesianPath::new(&poses, 0.0)));
        let samples = PathSamples::of_cartesian_path(&model, &path, &q0, 2).unwrap();
        let corner = path.rests()[0];
        assert!(samples.rests.len() == 1 && (samples.grid()[samples.rests[0]] - corner).abs() < 1e-12);
        let timed = time_optimal(&samples, model.limits(), 1.0).unwrap();
        let (profile, _) = timed.profile.samples();
        let there = profile.iter().find(|s| s[0] >= corner - 1e-12).unwrap();
        assert!(there[1].abs() < 1e-9, "{there:?}");
        // The joints the arm will be sent stay within the speed and acceleration limits, also
        // through the kink.
        let (_, step) = timed.profile.samples();
        let limits = model.limits();
        let q: Vec<Joints> = profile.iter().map(|s| samples.joints_at(s[0])).collect();
        for k in 1..q.len() - 1 {
            let speed = (q[k] - q[k - 1]) / step;
            let accel = (q[k + 1] - q[k] * 2.0 + q[k - 1]) / (step * step);
            for j in 0..6 {
                assert!(speed[j].abs() <= limits.speed_max[j] * (1.0 + 1e-6), "speed {speed} at {k}");
                assert!(
                    accel[j].abs() <= limits.acceleration_max[j] * (1.0 + 1e-6),
                    "acceleration {accel} at {k}"
                );
            }
        }
        // Two 0.15/0.1 m lines from rest to rest: well under the seconds the kink cost before.
        assert!(timed.profile.duration() < 1.6, "{}", timed.profile.duration());
    }
}
