//! Collision geometry: the arm's own capsules, the scene's objects, the clearance between
//! them at a configuration, the certified check along a joint path and the planner around
//! them (docs/collision.md). Pure: no I/O, no clock; queries allocate nothing once their
//! buffers are sized.
//!
//! - [`shape`]: shapes as data and the pair query `proximity` (parry for the general pairs).
//! - [`arm`]: the capsules of each model's links, the link pairs never checked.
//! - [`scene`]: a robot's objects, padding and allowed pairs, checked when built.
//! - [`world`]: arm + scene compiled; every shape posed at joints `q`, the closest pair.
//! - [`sweep`]: the continuous check of a joint path, spaced by the motion bound.
//! - [`planner`]: RRT-Connect with shortcutting, edges checked by the sweep.

pub mod arm;
pub mod planner;
pub mod scene;
pub mod shape;
pub mod sweep;
pub mod world;

pub use scene::{DEFAULT_PADDING, Placement, Scene, SceneError, SceneObject};
pub use shape::{Posed, Shape};
pub use sweep::{Hit, Sweep, SweepReport};
pub use world::{Closest, CollisionWorld, Posture, ShapeKind};
