//! The loop keeps its distance (docs/collision.md, "In the loop"): every tick it measures the
//! clearance of the arm at the joints read (published on the sample), slows a Servo command
//! that approaches something so that the arm can still brake within the joint acceleration
//! limits before the padding, and holds it there; commands that move away pass unchanged. A
//! running move was checked before it started; objects added since are watched, and the move
//! is stopped while the stop ramp still ends short of them.
//!
//! The bound is the sweep's: along a joint step `Δq` no checked distance shrinks by more than
//! `B(Δq) = Σ |Δq_i|·R_i`. Braking from `q̇` at the acceleration limits `a_i` covers at most
//! `Σ R_i·q̇_i²/(2·a_i)` of it, and one tick `B(q̇)·dt` more.

use std::sync::Arc;

use crate::collision::{Closest, CollisionWorld, Posture};
use crate::kinematics::Joints;

/// A tick's change of clearance below which a command is not approaching anything (m).
const APPROACH_TOLERANCE: f64 = 1e-9;

/// The clearance a sample carries: the smallest distance and the pair (m; negative inside).
#[derive(Debug, Clone, PartialEq)]
pub struct Clearance {
    /// Signed distance (m).
    pub distance: f64,
    /// One shape's name.
    pub a: Arc<str>,
    /// The other's.
    pub b: Arc<str>,
}

/// The world the loop checks against, and what was added during the running move.
#[derive(Debug)]
pub(crate) struct Keepout {
    world: Arc<CollisionWorld>,
    posture: Posture,
    ahead: Posture,
    added: Option<(Arc<CollisionWorld>, Posture)>,
    names: Vec<Arc<str>>,
    acceleration: [f64; 6],
}

impl Keepout {
    pub(crate) fn new(world: Arc<CollisionWorld>) -> Self {
        let names = names(&world);
        let acceleration = world.model().limits().acceleration_max;
        Self { posture: world.posture(), ahead: world.posture(), world, added: None, names, acceleration }
    }

    /// A new scene: every check from the next tick uses it; `added`, the objects new since
    /// the running move was checked, are watched until that move ends.
    pub(crate) fn set(&mut self, world: Arc<CollisionWorld>, added: Option<Arc<CollisionWorld>>) {
        self.names = names(&world);
        self.posture = world.posture();
        self.ahead = world.posture();
        self.world = world;
        self.added = added.map(|w| {
            let posture = w.posture();
            (w, posture)
        });
    }

    /// Nothing added to watch any more (a move ended or started, checked against the scene).
    pub(crate) fn forget_added(&mut self) {
        self.added = None;
    }

    /// The clearance at `q`, for this tick's sample.
    pub(crate) fn measure(&mut self, q: &Joints) -> (Closest, Option<Clearance>) {
        let closest = self.world.check(q, &mut self.posture);
        let sample = closest.distance.is_finite().then(|| Clearance {
            distance: closest.distance,
            a: self.names[closest.pair.0].clone(),
            b: self.names[closest.pair.1].clone(),
        });
        (closest, sample)
    }

    fn bound(&self, world: &CollisionWorld, qdot: &Joints) -> (f64, f64) {
        let reach = world.reach();
        let speed: f64 = (0..6).map(|i| qdot[i].abs() * reach[i]).sum();
        let braking: f64 = (0..6).map(|i| reach[i] * qdot[i] * qdot[i] / (2.0 * self.acceleration[i])).sum();
        (speed, braking)
    }

    /// A Servo command `qdot` at `q` (whose clearance is `now`), scaled so the arm can still
    /// brake before the padding; `true` when it was slowed. A command whose next step does
    /// not come closer passes unchanged.
    pub(crate) fn servo(&mut self, q: &Joints, qdot: &Joints, now: &Closest, dt: f64) -> (Joints, bool) {
        let world = self.world.clone();
        if !now.distance.is_finite() || qdot.iter().all(|v| *v == 0.0) {
            return (*qdot, false);
        }
        // Not closer a tick on (to rounding: a turn of the base moves nothing relative to the
        // floor, and the bound below would still see the whole arm swing).
        let ahead = world.check(&(q + qdot * dt), &mut self.ahead);
        if ahead.distance >= now.distance - APPROACH_TOLERANCE {
            return (*qdot, false);
        }
        let slack = now.distance - world.padding();
        if slack <= 0.0 {
            return (Joints::zeros(), true);
        }
        // Largest s in (0, 1] with braking(s·q̇) + B(s·q̇)·dt ≤ slack: A·s² + C·s ≤ slack.
        let (speed, braking) = self.bound(&world, qdot);
        let (a, c) = (braking, speed * dt);
        if a + c <= slack {
            return (*qdot, false);
        }
        let s = if a > 0.0 { (-c + (c * c + 4.0 * a * slack).sqrt()) / (2.0 * a) } else { slack / c };
        (qdot * s.clamp(0.0, 1.0), true)
    }

    /// For a running move commanding `qdot` at `q`: the object added since it was checked
    /// that the stop ramp (`stop_time`, linear) would no longer end short of, if any.
    pub(crate) fn added_in_the_way(
        &mut self,
        q: &Joints,
        qdot: &Joints,
        dt: f64,
        stop_time: f64,
    ) -> Option<String> {
        let (world, posture) = self.added.as_mut()?;
        let closest = world.check(q, posture);
        if !closest.distance.is_finite() {
            return None;
        }
        let reach = world.reach();
        let speed: f64 = (0..6).map(|i| qdot[i].abs() * reach[i]).sum();
        // The ramp runs `speed·stop_time/2`; two ticks of margin for the tick it starts on.
        let needed = speed * (stop_time / 2.0 + 2.0 * dt);
        (closest.distance - world.padding() <= needed).then(|| world.name(closest.pair.1).to_owned())
    }
}

fn names(world: &CollisionWorld) -> Vec<Arc<str>> {
    (0..world.shape_count()).map(|i| Arc::from(world.name(i))).collect()
}
