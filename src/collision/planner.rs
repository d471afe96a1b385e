//! Planning a joint path around the scene: a straight joint path if it is clear, otherwise
//! RRT-Connect (Kuffner and LaValle, 2000) with every edge certified by the continuous check
//! ([`check_segment`]), then shortcutting (docs/collision.md, "The planner").
//!
//! Deterministic for a given seed: the samples come from ChaCha8 seeded with it, and the time
//! budget is only consulted between iterations (a budget that runs out ends the search; one
//! that does not changes nothing). Pure: the caller passes the clock as `out_of_time`.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::sweep::{Hit, check_segment};
use super::world::CollisionWorld;
use crate::kinematics::Joints;

/// Longest edge a tree grows in one extension, per joint (rad).
pub const EXTEND_STEP: f64 = 0.3;
/// How far beyond the start and goal the samples range, per joint (rad), inside the limits.
pub const SAMPLING_MARGIN: f64 = std::f64::consts::PI;
/// Shortcut attempts after a path is found.
pub const SHORTCUT_ROUNDS: usize = 60;
/// Most tree nodes before the search gives up (bounds memory whatever the budget).
pub const MAX_NODES: usize = 20_000;

/// A planned path.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedPath {
    /// Start and goal included (rad).
    pub waypoints: Vec<Joints>,
    /// What blocked the straight joint path, if it was blocked.
    pub direct_blocked_by: Option<Hit>,
    /// Tree nodes grown.
    pub nodes: usize,
    /// Joint-space length before and after shortcutting (rad, Euclidean).
    pub length_before_shortcut: f64,
    /// After.
    pub length: f64,
}

/// Why no path was found.
#[derive(Debug, Clone, PartialEq)]
pub enum PlanError {
    /// The start is closer than the padding to something.
    StartInCollision(Hit),
    /// The goal is.
    GoalInCollision(Hit),
    /// The budget (time or nodes) ran out; what blocked the straight path.
    NoPath {
        /// What blocked the straight path.
        direct: Hit,
        /// Nodes grown.
        nodes: usize,
    },
}

struct Tree {
    nodes: Vec<Joints>,
    parents: Vec<usize>,
}

impl Tree {
    fn new(root: Joints) -> Self {
        Self { nodes: vec![root], parents: vec![0] }
    }

    fn nearest(&self, q: &Joints) -> usize {
        let mut best = (0, f64::INFINITY);
        for (i, node) in self.nodes.iter().enumerate() {
            let d = (node - q).norm_squared();
            if d < best.1 {
                best = (i, d);
            }
        }
        best.0
    }

    fn path_to_root(&self, mut i: usize) -> Vec<Joints> {
        let mut path = vec![self.nodes[i]];
        while i != 0 {
            i = self.parents[i];
            path.push(self.nodes[i]);
        }
        path
    }
}

enum Extend {
    Reached(usize),
    Advanced(usize),
    Trapped,
}

/// A step from `from` toward `to`, at most [`EXTEND_STEP`] on any joint.
fn steer(from: &Joints, to: &Joints) -> (Joints, bool) {
    let delta = to - from;
    let largest = delta.amax();
    if largest <= EXTEND_STEP { (*to, true) } else { (from + delta * (EXTEND_STEP / largest), false) }
}

fn extend(world: &CollisionWorld, tree: &mut Tree, target: &Joints) -> Extend {
    let near = tree.nearest(target);
    let (q_new, reached) = steer(&tree.nodes[near], target);
    if check_segment(world, &tree.nodes[near], &q_new).is_err() {
        return Extend::Trapped;
    }
    tree.nodes.push(q_new);
    tree.parents.push(near);
    let index = tree.nodes.len() - 1;
    if reached { Extend::Reached(index) } else { Extend::Advanced(index) }
}

fn length(path: &[Joints]) -> f64 {
    path.windows(2).map(|w| (w[1] - w[0]).norm()).sum()
}

/// Plans from `start` to `goal` inside the joint limits `[lower, upper]`.
#[allow(clippy::result_large_err)]
pub fn plan(
    world: &CollisionWorld,
    start: &Joints,
    goal: &Joints,
    seed: u64,
    out_of_time: &mut dyn FnMut() -> bool,
) -> Result<PlannedPath, PlanError> {
    let direct = match check_segment(world, start, goal) {
        Ok(_) => {
            let waypoints = vec![*start, *goal];
            let l = length(&waypoints);
            return Ok(PlannedPath {
                waypoints,
                direct_blocked_by: None,
                nodes: 0,
                length_before_shortcut: l,
                length: l,
            });
        }
        Err(hit) => hit,
    };
    if let Err(hit) = check_segment(world, start, start) {
        return Err(PlanError::StartInCollision(hit));
    }
    if let Err(hit) = check_segment(world, goal, goal) {
        return Err(PlanError::GoalInCollision(hit));
    }
    let limits = world.model().limits();
    let lower: [f64; 6] =
        std::array::from_fn(|j| (start[j].min(goal[j]) - SAMPLING_MARGIN).max(limits.position_min[j]));
    let upper: [f64; 6] =
        std::array::from_fn(|j| (start[j].max(goal[j]) + SAMPLING_MARGIN).min(limits.position_max[j]));
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut a = Tree::new(*start);
    let mut b = Tree::new(*goal);
    // `a` grows from the start when true.
    let mut a_is_start = true;
    loop {
        let nodes = a.nodes.len() + b.nodes.len();
        if nodes >= MAX_NODES || out_of_time() {
            return Err(PlanError::NoPath { direct, nodes });
        }
        let sample = Joints::from_fn(|j, _| rng.random_range(lower[j]..=upper[j]));
        if let Extend::Reached(new) | Extend::Advanced(new) = extend(world, &mut a, &sample) {
            let target = a.nodes[new];
            // Connect: grow `b` toward the new node until it gets there or is stopped.
            let joined = loop {
                match extend(world, &mut b, &target) {
                    Extend::Reached(end) => break Some(end),
                    Extend::Advanced(_) => continue,
                    Extend::Trapped => break None,
                }
            };
            if let Some(end) = joined {
                let mut from_a = a.path_to_root(new);
                let from_b = b.path_to_root(end);
                from_a.reverse();
                // from_a: root(a) … new; from_b: end(== new) … root(b).
                from_a.extend(from_b.into_iter().skip(1));
                if !a_is_start {
                    from_a.reverse();
                }
                let nodes = a.nodes.len() + b.nodes.len();
                let before = length(&from_a);
                let waypoints = shortcut(world, from_a, &mut rng);
                let after = length(&waypoints);
                return Ok(PlannedPath {
                    waypoints,
                    direct_blocked_by: Some(direct),
                    nodes,
                    length_before_shortcut: before,
                    length: after,
                });
            }
        }
        std::mem::swap(&mut a, &mut b);
        a_is_start = !a_is_start;
    }
}

/// Random shortcuts: two points on the path, joined straight if that edge is clear; then the
/// waypoints a straight edge can skip are dropped, greedily from the start.
fn shortcut(world: &CollisionWorld, mut path: Vec<Joints>, rng: &mut ChaCha8Rng) -> Vec<Joints> {
    for _ in 0..SHORTCUT_ROUNDS {
        if path.len() <= 2 {
            break;
        }
        let i = rng.random_range(0..path.len() - 2);
        let j = rng.random_range(i + 2..path.len());
        if check_segment(world, &path[i], &path[j]).is_ok() {
            path.drain(i + 1..j);
        }
    }
    let mut kept = vec![path[0]];
    let mut i = 0;
    while i + 1 < path.len() {
        let mut j = path.len() - 1;
        while j > i + 1 && check_segment(world, &path[i], &path[j]).is_err() {
            j -= 1;
        }
        kept.push(path[j]);
        i = j;
    }
    kept
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::RobotModel;

    #[test]
    fn a_wall_between_start_and_goal_is_planned_around_and_every_edge_is_clear() {
        let model = RobotModel::named("ur10e").expect("known");
        let mid = Joints::from([0.0, -1.9, 2.0, -1.67, -1.57, 0.0]);
        let scene = crate::collision::sweep::tests::across_the_wrist(&model, &mid, [0.3, 0.05, 0.3], 0.0);
        let world = CollisionWorld::new(&model, &scene);
        let start = Joints::from([-0.6, -1.9, 2.0, -1.67, -1.57, 0.0]);
        let goal = Joints::from([0.6, -1.9, 2.0, -1.67, -1.57, 0.0]);
        let planned = plan(&world, &start, &goal, 7, &mut || false).expect("a path");
        assert!(planned.direct_blocked_by.is_some(), "the straight path should be blocked");
        assert_eq!(planned.waypoints.first(), Some(&start));
        assert_eq!(planned.waypoints.last(), Some(&goal));
        for w in planned.waypoints.windows(2) {
            assert!(check_segment(&world, &w[0], &w[1]).is_ok());
        }
        // The same seed, the same path.
        let again = plan(&world, &start, &goal, 7, &mut || false).expect("a path");
        assert_eq!(planned.waypoints, again.waypoints);
    }
}
