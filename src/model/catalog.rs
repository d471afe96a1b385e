//! The UR family as data: published geometry, speed limits and controller cycle per model.
//!
//! Geometry is UR's published standard-DH table (d1, a2, a3, d4, d5, d6), turned into the seed's
//! modified-DH form by [`MdhTable::from_ur`]. Speed limits and repeatability are the data-sheet
//! figures; acceleration limits are the planner's (see [`UR_ACCELERATION`]).

use super::dh::{COPPELIASIM_THETA_OFFSET, MdhTable, UrGeometry};
use super::limits::{ControllerCycle, JointLimits};

/// Everything that defines one model, as constant data.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelSpec {
    /// The name clients use (`ur10`, `ur10-coppeliasim`, `ur5e`, …).
    pub name: &'static str,
    /// One line for people.
    pub description: &'static str,
    /// Published geometry.
    pub geometry: UrGeometry,
    /// Joint offsets of this variant (`[0; 6]` for the real robot).
    pub theta_offset: [f64; 6],
    /// Maximum joint speeds, base to wrist 3 (deg/s, as data sheets give them).
    pub speed_max_deg_s: [f64; 6],
    /// Controller generation.
    pub cycle: ControllerCycle,
    /// A comfortable start pose, in this variant's joint coordinates (rad).
    pub home: [f64; 6],
    /// Rated payload (kg), from the data sheet (UR10e: 12.5 kg since 2021, 10 kg before).
    pub rated_payload_kg: f64,
    /// Joint accelerations the time-optimal planner may use, base to wrist 3 (rad/s²).
    pub acceleration_max: [f64; 6],
    /// Pose repeatability (m, ISO 9283), from the data sheet: the default position tolerance
    /// of a move.
    pub repeatability_m: f64,
}

impl ModelSpec {
    /// The modified-DH table of this model.
    pub const fn table(&self) -> MdhTable {
        MdhTable::from_ur(self.geometry, self.theta_offset)
    }

    /// Position and speed limits of this model.
    pub const fn limits(&self) -> JointLimits {
        JointLimits::ur(self.speed_max_deg_s, self.acceleration_max)
    }

    /// The default orientation tolerance (rad): the repeatability seen at the end of a 0.1 m
    /// lever, so a 10 cm tool's tip stays within the repeatability.
    pub fn orientation_repeatability(&self) -> f64 {
        self.repeatability_m / ORIENTATION_LEVER_M
    }
}

const FRAC_PI_2: f64 = std::f64::consts::FRAC_PI_2;
/// The usual UR "home": upper arm horizontal, forearm up, tool pointing down.
const UR_HOME: [f64; 6] = [0.0, -FRAC_PI_2, FRAC_PI_2, -FRAC_PI_2, -FRAC_PI_2, 0.0];
const NO_OFFSET: [f64; 6] = [0.0; 6];

const UR3_GEOMETRY: UrGeometry =
    UrGeometry { d1: 0.1519, a2: -0.24365, a3: -0.21325, d4: 0.11235, d5: 0.08535, d6: 0.0819 };
const UR5_GEOMETRY: UrGeometry =
    UrGeometry { d1: 0.089159, a2: -0.425, a3: -0.39225, d4: 0.10915, d5: 0.09465, d6: 0.0823 };
/// The seed's UR10 (CB3): r1, a2, a3, r2, r5, r7 of `tests/reference/README.md`.
const UR10_GEOMETRY: UrGeometry =
    UrGeometry { d1: 0.1273, a2: -0.612, a3: -0.5723, d4: 0.163941, d5: 0.1157, d6: 0.0922 };
const UR3E_GEOMETRY: UrGeometry =
    UrGeometry { d1: 0.15185, a2: -0.24355, a3: -0.2132, d4: 0.13105, d5: 0.08535, d6: 0.0921 };
const UR5E_GEOMETRY: UrGeometry =
    UrGeometry { d1: 0.1625, a2: -0.425, a3: -0.3922, d4: 0.1333, d5: 0.0997, d6: 0.0996 };
const UR10E_GEOMETRY: UrGeometry =
    UrGeometry { d1: 0.1807, a2: -0.6127, a3: -0.57155, d4: 0.17415, d5: 0.11985, d6: 0.11655 };
const UR16E_GEOMETRY: UrGeometry =
    UrGeometry { d1: 0.1807, a2: -0.4784, a3: -0.36, d4: 0.17415, d5: 0.11985, d6: 0.11655 };

/// Data sheets: base and shoulder 120°/s, elbow and wrists 180°/s (UR10, UR10e, UR16e).
const SPEED_LARGE: [f64; 6] = [120.0, 120.0, 180.0, 180.0, 180.0, 180.0];
/// Data sheets: every joint 180°/s (UR5, UR5e).
const SPEED_MEDIUM: [f64; 6] = [180.0; 6];
/// Data sheets: base, shoulder, elbow 180°/s, wrists 360°/s (UR3, UR3e).
const SPEED_SMALL: [f64; 6] = [180.0, 180.0, 180.0, 360.0, 360.0, 360.0];

/// CB3 data sheets (UR3, UR5, UR10): ±0.1 mm. e-Series data sheets: UR3e and UR5e ±0.03 mm,
/// UR10e and UR16e ±0.05 mm.
const CB3_REPEATABILITY: f64 = 0.1e-3;

/// The lever (m) that turns the position repeatability into the orientation tolerance.
pub const ORIENTATION_LEVER_M: f64 = 0.1;

/// Joint acceleration limits (rad/s²), every UR model. UR publishes no joint acceleration limit
/// (the arm is limited by torque); these are the figures Universal Robots' own MoveIt
/// configuration uses for time parameterisation (`ur_moveit_config/config/joint_limits.yaml`,
/// Universal_Robots_ROS2_Driver: `max_acceleration: 5.0` on every joint, "chosen
/// conservatively to work in most use cases"). A cell may raise or lower them per robot
/// (`acceleration_limits` in the config).
pub const UR_ACCELERATION: [f64; 6] = [5.0; 6];

/// Every model urmotion knows, the seed's two UR10 variants first.
pub const MODELS: &[ModelSpec] = &[
    ModelSpec {
        name: "ur10",
        description: "UR10 (CB3), the seed's real-robot table",
        geometry: UR10_GEOMETRY,
        theta_offset: NO_OFFSET,
        speed_max_deg_s: SPEED_LARGE,
        cycle: ControllerCycle::Cb3,
        home: UR_HOME,
        rated_payload_kg: 10.0,
        acceleration_max: UR_ACCELERATION,
        repeatability_m: CB3_REPEATABILITY,
    },
    ModelSpec {
        name: "ur10-coppeliasim",
        description: "UR10 as CoppeliaSim's model counts its joints: the seed's θ2−π/2, θ5−π/2 table",
        geometry: UR10_GEOMETRY,
        theta_offset: COPPELIASIM_THETA_OFFSET,
        speed_max_deg_s: SPEED_LARGE,
        cycle: ControllerCycle::Cb3,
        // The real home pose in simulator coordinates: q_sim = q_real − offset.
        home: [0.0, 0.0, FRAC_PI_2, -FRAC_PI_2, 0.0, 0.0],
        rated_payload_kg: 10.0,
        acceleration_max: UR_ACCELERATION,
        repeatability_m: CB3_REPEATABILITY,
    },
    ModelSpec {
        name: "ur3",
        description: "UR3 (CB3)",
        geometry: UR3_GEOMETRY,
        theta_offset: NO_OFFSET,
        speed_max_deg_s: SPEED_SMALL,
        cycle: ControllerCycle::Cb3,
        home: UR_HOME,
        rated_payload_kg: 3.0,
        acceleration_max: UR_ACCELERATION,
        repeatability_m: CB3_REPEATABILITY,
    },
    ModelSpec {
        name: "ur5",
        description: "UR5 (CB3)",
        geometry: UR5_GEOMETRY,
        theta_offset: NO_OFFSET,
        speed_max_deg_s: SPEED_MEDIUM,
        cycle: ControllerCycle::Cb3,
        home: UR_HOME,
        rated_payload_kg: 5.0,
        acceleration_max: UR_ACCELERATION,
        repeatability_m: CB3_REPEATABILITY,
    },
    ModelSpec {
        name: "ur3e",
        description: "UR3e (e-Series)",
        geometry: UR3E_GEOMETRY,
        theta_offset: NO_OFFSET,
        speed_max_deg_s: SPEED_SMALL,
        cycle: ControllerCycle::ESeries,
        home: UR_HOME,
        rated_payload_kg: 3.0,
        acceleration_max: UR_ACCELERATION,
        repeatability_m: 0.03e-3,
    },
    ModelSpec {
        name: "ur5e",
        description: "UR5e (e-Series)",
        geometry: UR5E_GEOMETRY,
        theta_offset: NO_OFFSET,
        speed_max_deg_s: SPEED_MEDIUM,
        cycle: ControllerCycle::ESeries,
        home: UR_HOME,
        rated_payload_kg: 5.0,
        acceleration_max: UR_ACCELERATION,
        repeatability_m: 0.03e-3,
    },
    ModelSpec {
        name: "ur10e",
        description: "UR10e (e-Series)",
        geometry: UR10E_GEOMETRY,
        theta_offset: NO_OFFSET,
        speed_max_deg_s: SPEED_LARGE,
        cycle: ControllerCycle::ESeries,
        home: UR_HOME,
        rated_payload_kg: 12.5,
        acceleration_max: UR_ACCELERATION,
        repeatability_m: 0.05e-3,
    },
    ModelSpec {
        name: "ur16e",
        description: "UR16e (e-Series)",
        geometry: UR16E_GEOMETRY,
        theta_offset: NO_OFFSET,
        speed_max_deg_s: SPEED_LARGE,
        cycle: ControllerCycle::ESeries,
        home: UR_HOME,
        rated_payload_kg: 16.0,
        acceleration_max: UR_ACCELERATION,
        repeatability_m: 0.05e-3,
    },
];
