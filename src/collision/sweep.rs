//! The continuous check of a joint path (docs/collision.md, "The continuous check").
//!
//! Along a straight joint step `Δq` no point of the arm moves by more than
//! `B(Δq) = Σ_i |Δq_i|·R_i` ([`CollisionWorld::reach`]), and no checked pair's distance
//! changes by more than that (for a link pair, only the joints between them move one relative
//! to the other). So from a configuration whose clearance is `d`, the path is certified clear
//! of `threshold` for as long as the accumulated `B` stays below `d − threshold`; there the
//! sweep checks again. Far from everything it checks rarely, near something often, and no
//! spacing can skip a thin object (Schwarzer, Saha and Latombe, IEEE T-RO 2005).
//!
//! The threshold is `padding`, or, for a path that starts closer than that, the starting
//! clearance less [`START_ALLOWANCE`]: a move may leave a contact, not go deeper into one.

use nalgebra::Vector3;

use super::world::{Closest, CollisionWorld, Posture};
use crate::kinematics::Joints;

/// `a ≤ b`, false when either is NaN: what certifies must be a comparison that NaN fails.
pub fn at_most(a: f64, b: f64) -> bool {
    a <= b
}

/// Below this slack (m) the sweep stops certifying and reports a hit: a path that runs within
/// 0.1 mm of the threshold is taken as touching it (a finite number of checks cannot prove it
/// clear).
pub const CERTIFY_TOLERANCE: f64 = 1e-4;
/// How much closer than its start a path that starts inside the padding may come (m).
pub const START_ALLOWANCE: f64 = 2.0 * CERTIFY_TOLERANCE;

/// Where the path comes closer than the threshold.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// The closest pair there.
    pub closest: Closest,
    /// Time into the path (s), by the caller's clock.
    pub time: f64,
    /// The joints there.
    pub joints: Joints,
    /// The threshold it crossed (m).
    pub threshold: f64,
    /// Whether the path started inside the padding.
    pub started_inside: bool,
}

/// The smallest clearance found along the path, where and when.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepReport {
    /// The closest pair and its distance at the closest checked configuration.
    pub closest: Closest,
    /// When (s).
    pub time: f64,
    /// The clearance at the start (m).
    pub start: Closest,
    /// Configurations checked.
    pub checks: usize,
}

/// A path being checked, one segment at a time. The two classes of pairs (against fixed
/// objects; the arm against itself) keep their own slack and bound
/// ([`CollisionWorld::bounds`]).
#[derive(Debug)]
pub struct Sweep<'w> {
    world: &'w CollisionWorld,
    posture: Posture,
    /// Per class: the padding, or for a class that starts inside it its start less the allowance.
    thresholds: [f64; 2],
    started_inside: bool,
    last: Joints,
    last_time: f64,
    /// `d − threshold` per class at the last check.
    slack: [f64; 2],
    /// The bound accumulated per class since the last check.
    used: [f64; 2],
    report: SweepReport,
    /// Most configurations it may check; past them the path counts as not certified.
    budget: usize,
}

impl<'w> Sweep<'w> {
    /// Starts at `q0` at time `t0`; checks it.
    pub fn start(world: &'w CollisionWorld, q0: &Joints, t0: f64) -> Self {
        Self::start_in(world, world.posture(), q0, t0)
    }

    /// [`start`](Self::start) with buffers of the caller's (the control loop allocates nothing
    /// per tick); [`into_posture`](Self::into_posture) gives them back.
    pub fn start_in(world: &'w CollisionWorld, mut posture: Posture, q0: &Joints, t0: f64) -> Self {
        let start = world.check(q0, &mut posture);
        let padding = world.padding();
        // A distance of −∞ (a pair the query could not measure) is a hit at the first step,
        // never a threshold of its own.
        let inside = |d: f64| d.is_finite() && d < padding + CERTIFY_TOLERANCE;
        let thresholds = start.by_class.map(|d| if inside(d) { d - START_ALLOWANCE } else { padding });
        Self {
            world,
            posture,
            thresholds,
            started_inside: start.by_class.iter().any(|d| inside(*d)),
            last: *q0,
            last_time: t0,
            slack: [start.by_class[0] - thresholds[0], start.by_class[1] - thresholds[1]],
            used: [0.0; 2],
            report: SweepReport { closest: start, time: t0, start, checks: 1 },
            budget: usize::MAX,
        }
    }

    /// At most `checks` configurations: a path that needs more is reported as a hit where the
    /// budget ran out (not certified, which is what a caller with a deadline must assume).
    pub fn with_budget(mut self, checks: usize) -> Self {
        self.budget = checks;
        self
    }

    /// The buffers, for the next sweep.
    pub fn into_posture(self) -> Posture {
        self.posture
    }

    fn certified(&self, remaining: &[f64; 2]) -> bool {
        (0..2).all(|c| at_most(self.used[c] + remaining[c], self.slack[c]))
    }

    /// Extends the path straight to `q` at time `t`: checked wherever the bound runs out.
    // The hit is returned by value: the control loop sweeps every tick and must not allocate.
    #[allow(clippy::result_large_err)]
    pub fn to(&mut self, q: &Joints, t: f64) -> Result<(), Hit> {
        let (mut from, mut from_time) = (self.last, self.last_time);
        self.last = *q;
        self.last_time = t;
        let mut remaining = self.world.bounds(&(q - from));
        // Non-finite joints cannot be certified.
        if !remaining.iter().all(|r| r.is_finite()) {
            return Err(self.hit(q, t));
        }
        // Written so that a NaN slack is never certified.
        while !self.certified(&remaining) {
            // Advance to where the first class's bound runs out, and check there.
            let s = (0..2)
                .filter(|&c| remaining[c] > 0.0)
                .map(|c| (self.slack[c] - self.used[c]) / remaining[c])
                .fold(1.0f64, f64::min)
                .clamp(0.0, 1.0);
            let s = if s.is_finite() { s } else { 0.0 };
            let at = from + (q - from) * s;
            let at_time = from_time + (t - from_time) * s;
            let closest = self.world.check(&at, &mut self.posture);
            self.report.checks += 1;
            if closest.distance < self.report.closest.distance {
                self.report.closest = closest;
                self.report.time = at_time;
            }
            self.slack = [closest.by_class[0] - self.thresholds[0], closest.by_class[1] - self.thresholds[1]];
            self.used = [0.0; 2];
            let clear = self.slack.iter().all(|&slack| at_most(CERTIFY_TOLERANCE, slack));
            if !clear || self.report.checks >= self.budget {
                return Err(Hit {
                    closest,
                    time: at_time,
                    joints: at,
                    threshold: self.threshold(),
                    started_inside: self.started_inside,
                });
            }
            remaining = remaining.map(|r| r * (1.0 - s));
            from = at;
            from_time = at_time;
        }
        for (used, r) in self.used.iter_mut().zip(remaining) {
            *used += r;
        }
        Ok(())
    }

    fn hit(&mut self, q: &Joints, t: f64) -> Hit {
        Hit {
            closest: Closest {
                distance: f64::NEG_INFINITY,
                pair: (0, 0),
                points: (Vector3::zeros(), Vector3::zeros()),
                by_class: [f64::NEG_INFINITY; 2],
            },
            time: t,
            joints: *q,
            threshold: self.threshold(),
            started_inside: self.started_inside,
        }
    }

    /// What it found so far.
    pub fn report(&self) -> SweepReport {
        self.report
    }

    /// The lowest threshold the path is held to (m).
    pub fn threshold(&self) -> f64 {
        self.thresholds[0].min(self.thresholds[1])
    }
}

/// Checks the straight joint segment `a → b` (a planner's edge): `Ok` with the report if it
/// stays clear of the threshold.
#[allow(clippy::result_large_err)]
pub fn check_segment(world: &CollisionWorld, a: &Joints, b: &Joints) -> Result<SweepReport, Hit> {
    let mut sweep = Sweep::start(world, a, 0.0);
    if sweep.started_inside {
        return Err(Hit {
            closest: sweep.report.start,
            time: 0.0,
            joints: *a,
            threshold: world.padding(),
            started_inside: true,
        });
    }
    sweep.to(b, 1.0)?;
    Ok(sweep.report())
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::collision::{Placement, Scene, SceneObject, Shape};
    use crate::model::RobotModel;
    use nalgebra::Isometry3;

    /// A box across the way of wrist 2 as the base turns through `q_mid`, `thickness` along
    /// the direction it moves, centred on it (or `shift` metres up from it).
    pub(crate) fn across_the_wrist(model: &RobotModel, q_mid: &Joints, size: [f64; 3], shift: f64) -> Scene {
        let p = crate::kinematics::forward_frames(model, q_mid).origins[4];
        let radial = nalgebra::Vector3::new(p.x, p.y, 0.0).normalize();
        let tangent = nalgebra::Vector3::z().cross(&radial);
        let rotation = nalgebra::Rotation3::from_basis_unchecked(&[radial, tangent, nalgebra::Vector3::z()]);
        let pose = Isometry3::from_parts(
            nalgebra::Translation3::new(p.x, p.y, p.z + shift),
            nalgebra::UnitQuaternion::from_rotation_matrix(&rotation),
        );
        Scene::new(
            vec![SceneObject {
                name: "plate".into(),
                shape: Shape::Box { size },
                placement: Placement::World(pose),
            }],
            0.01,
            vec![],
        )
        .expect("valid")
    }

    #[test]
    fn a_thin_plate_between_two_clear_configurations_is_found() {
        let model = RobotModel::named("ur10e").expect("known");
        // The arm out to one side of a 3 mm plate, then turned to the other: both ends are
        // clear, the plate sits between them, and a fixed step of 1 rad would jump over it.
        let a = Joints::from([-0.5, -1.2, 1.2, -1.57, -1.57, 0.0]);
        let b = Joints::from([0.5, -1.2, 1.2, -1.57, -1.57, 0.0]);
        let mid = Joints::from([0.0, -1.2, 1.2, -1.57, -1.57, 0.0]);
        let world = CollisionWorld::new(&model, &across_the_wrist(&model, &mid, [0.1, 0.003, 0.1], 0.0));
        let mut posture = world.posture();
        let at_a = world.check(&a, &mut posture);
        assert!(at_a.distance > 0.02, "{} {}", world.describe(at_a.pair), at_a.distance);
        assert!(world.check(&b, &mut posture).distance > 0.02);
        let hit = check_segment(&world, &a, &b).expect_err("the plate is in the way");
        assert_eq!(world.name(hit.closest.pair.1), "plate");
        // Without the plate in the way (moved far off), the same segment is certified.
        let far = CollisionWorld::new(&model, &across_the_wrist(&model, &mid, [0.1, 0.003, 0.1], 0.5));
        let report = check_segment(&far, &a, &b).expect("clear");
        assert!(report.closest.distance > 0.01 && report.checks >= 2, "{report:?}");
    }
}
