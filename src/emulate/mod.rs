//! Protocol-faithful peers of the real backends, so they are exercised end to end in tests and
//! can be tried without hardware: [`ur`] is a UR controller (RTDE, script and dashboard ports)
//! that runs the service's URScript program; [`coppeliasim`] is CoppeliaSim's ZeroMQ remote
//! API with a UR10 scene.

pub mod coppeliasim;
pub mod ur;
