//! Robot geometry, limits and controller cycle, as data.
//!
//! A [`RobotModel`] is built once from a [`ModelSpec`] of the [`catalog`] and then shared by the
//! kinematics and the controller; it precomputes what every tick would otherwise recompute.

pub mod calibration;
pub mod catalog;
pub mod dh;
pub mod limits;
pub mod tool;

pub use calibration::{Calibration, CalibrationError, CalibrationSource, StandardDh};
pub use catalog::{MODELS, ModelSpec};
pub use dh::{MdhJoint, MdhTable, UrGeometry};
pub use limits::{ControllerCycle, JointLimits};
pub use tool::{Payload, Tool, ToolError, Tooling};

use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};

/// A model is unknown: the error lists the ones that exist.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown robot model `{name}`; known models: {}", known_model_names().join(", "))]
pub struct UnknownModel {
    /// The name that was asked for.
    pub name: String,
}

/// Largest joint acceleration limit accepted (rad/s²): ur_rtde's ceiling for `moveJ`.
pub const MAX_ACCELERATION_LIMIT: f64 = 40.0;

/// An acceleration limit that cannot be used.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error(
    "acceleration_limits[{joint}] is {value}; each limit must be a finite number in (0, {MAX_ACCELERATION_LIMIT}] rad/s²"
)]
pub struct AccelerationLimitError {
    /// Which joint (0-based).
    pub joint: usize,
    /// The value given.
    pub value: f64,
}

/// The names of every model in the catalog.
pub fn known_model_names() -> Vec<&'static str> {
    MODELS.iter().map(|spec| spec.name).collect()
}

/// A robot model ready for kinematics: the spec, its geometry (nominal or calibrated), the
/// tool, and what a tick would otherwise recompute (per-joint `cos α`, `sin α`; the frame 6 →
/// TCP transform).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotModel {
    spec: ModelSpec,
    table: MdhTable,
    limits: JointLimits,
    calibration: Calibration,
    tool: Tool,
    /// `(cos α_{j−1}, sin α_{j−1})` per joint, so a tick computes only the joint's own trig.
    alpha_trig: [(f64, f64); 6],
    /// The TCP in the flange frame: position (m) and rotation, from `tool`.
    tool_position: Vector3<f64>,
    tool_rotation: Matrix3<f64>,
    /// The TCP in frame 6: `Tz(r7)·Tx(a6)·Rx(α6)·tool` (position, m).
    effector_position: Vector3<f64>,
    /// Its rotation.
    effector_rotation: Matrix3<f64>,
}

impl RobotModel {
    /// Builds the nominal model of a spec, TCP at the flange.
    pub fn new(spec: ModelSpec) -> Self {
        Self::build(spec, spec.table(), Calibration::nominal(spec.geometry), Tool::FLANGE, spec.limits())
    }

    fn build(
        spec: ModelSpec,
        table: MdhTable,
        calibration: Calibration,
        tool: Tool,
        limits: JointLimits,
    ) -> Self {
        let alpha_trig = table.joints.map(|joint| (joint.alpha_prev.cos(), joint.alpha_prev.sin()));
        let flange = Isometry3::from_parts(
            Translation3::new(table.flange_a, 0.0, table.effector_offset),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), table.flange_alpha),
        );
        let tool_iso = tool.isometry();
        let effector = flange * tool_iso;
        Self {
            spec,
            table,
            limits,
            calibration,
            tool,
            tool_position: tool_iso.translation.vector,
            tool_rotation: tool_iso.rotation.to_rotation_matrix().into_inner(),
            alpha_trig,
            effector_position: effector.translation.vector,
            effector_rotation: effector.rotation.to_rotation_matrix().into_inner(),
        }
    }

    /// This model with `tool` as its TCP: every pose, Jacobian and move is the TCP's from then on.
    pub fn with_tool(&self, tool: Tool) -> Self {
        Self::build(self.spec, self.table, self.calibration, tool, self.limits)
    }

    /// This model with a calibrated geometry (the controller's or a file's standard-DH table).
    pub fn with_calibration(&self, calibration: Calibration) -> Self {
        let table = if calibration.source == CalibrationSource::Nominal {
            self.spec.table()
        } else {
            MdhTable::from_standard_dh(&calibration.dh, self.spec.theta_offset)
        };
        Self::build(self.spec, table, calibration, self.tool, self.limits)
    }

    /// This model with other joint acceleration limits (rad/s², each finite and positive).
    pub fn with_acceleration_limits(
        &self,
        acceleration_max: [f64; 6],
    ) -> Result<Self, AccelerationLimitError> {
        for (joint, &value) in acceleration_max.iter().enumerate() {
            if !(value.is_finite() && value > 0.0 && value <= MAX_ACCELERATION_LIMIT) {
                return Err(AccelerationLimitError { joint, value });
            }
        }
        Ok(Self { limits: JointLimits { acceleration_max, ..self.limits }, ..*self })
    }

    /// The TCP relative to the flange.
    pub fn tool(&self) -> &Tool {
        &self.tool
    }

    /// The geometry this model runs with.
    pub fn calibration(&self) -> &Calibration {
        &self.calibration
    }

    /// Whether the geometry is the published one (the closed-form IK is then exact).
    pub fn is_nominal(&self) -> bool {
        self.calibration.source == CalibrationSource::Nominal
    }

    /// The TCP in the flange frame: position (m) and rotation.
    pub fn tool_in_flange(&self) -> (&Vector3<f64>, &Matrix3<f64>) {
        (&self.tool_position, &self.tool_rotation)
    }

    /// How far from the shoulder (the point `d1` above the base) any pose of the TCP can be:
    /// the sum of the links and the tool's offset (m), on the published geometry.
    pub fn reach(&self) -> f64 {
        let g = self.spec.geometry;
        g.a2.abs() + g.a3.abs() + g.d4.abs() + g.d5.abs() + g.d6.abs() + self.tool_position.norm()
    }

    /// The flange frame in frame 6: `Tz(r7)·Tx(a6)·Rx(α6)` (identity rotation on a nominal arm).
    pub fn flange_in_frame6(&self) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(self.table.flange_a, 0.0, self.table.effector_offset),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), self.table.flange_alpha),
        )
    }

    /// The TCP in frame 6: position (m) and rotation.
    pub(crate) fn effector_in_frame6(&self) -> (&Vector3<f64>, &Matrix3<f64>) {
        (&self.effector_position, &self.effector_rotation)
    }

    /// The catalog model of that name (`ur10`, `ur10-coppeliasim`, `ur5e`, …).
    pub fn named(name: &str) -> Result<Self, UnknownModel> {
        MODELS
            .iter()
            .find(|spec| spec.name == name)
            .map(|spec| Self::new(*spec))
            .ok_or_else(|| UnknownModel { name: name.to_owned() })
    }

    /// The seed's UR10, real-robot table.
    pub fn ur10() -> Self {
        Self::new(MODELS[0])
    }

    /// The model's name.
    pub fn name(&self) -> &'static str {
        self.spec.name
    }

    /// The spec this model was built from.
    pub fn spec(&self) -> &ModelSpec {
        &self.spec
    }

    /// The modified-DH table.
    pub fn table(&self) -> &MdhTable {
        &self.table
    }

    /// Joint position, speed and acceleration limits.
    pub fn limits(&self) -> &JointLimits {
        &self.limits
    }

    /// The controller's cycle.
    pub fn cycle(&self) -> ControllerCycle {
        self.spec.cycle
    }

    /// The model's home pose (rad).
    pub fn home(&self) -> [f64; 6] {
        self.spec.home
    }

    /// `(cos α_{j−1}, sin α_{j−1})` of joint `j` (0-based).
    pub(crate) fn alpha_trig(&self, joint: usize) -> (f64, f64) {
        self.alpha_trig[joint]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_catalog_name_resolves_and_is_unique() {
        let names = known_model_names();
        for name in &names {
            assert_eq!(RobotModel::named(name).unwrap().name(), *name);
        }
        let mut sorted = names.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(sorted.len(), names.len());
    }

    #[test]
    fn unknown_model_lists_the_known_ones() {
        let err = RobotModel::named("ur11").unwrap_err();
        let message = err.to_string();
        assert!(message.contains("`ur11`"), "{message}");
        for name in known_model_names() {
            assert!(message.contains(name), "{message} should list {name}");
        }
    }

    #[test]
    fn ur10_limits_match_the_data_sheet() {
        let limits = *RobotModel::ur10().limits();
        let expected = [120.0f64, 120.0, 180.0, 180.0, 180.0, 180.0].map(f64::to_radians);
        assert_eq!(limits.speed_max, expected);
        assert!((limits.speed_max[0] - 2.0943951023931953).abs() < 1e-15);
        assert_eq!(limits.position_max, [2.0 * std::f64::consts::PI; 6]);
        assert_eq!(limits.position_min, [-2.0 * std::f64::consts::PI; 6]);
        assert_eq!(RobotModel::ur10().cycle().rate_hz(), 125.0);
        assert_eq!(RobotModel::named("ur10e").unwrap().cycle().period_s(), 0.002);
    }

    #[test]
    fn ur10_table_is_the_seeds() {
        let table = *RobotModel::ur10().table();
        let a: Vec<f64> = table.joints.iter().map(|j| j.a_prev).collect();
        let r: Vec<f64> = table.joints.iter().map(|j| j.r).collect();
        assert_eq!(a, [0.0, 0.0, -0.612, -0.5723, 0.0, 0.0]);
        assert_eq!(r, [0.1273, 0.163941, 0.0, 0.0, 0.1157, 0.0]);
        assert_eq!(table.effector_offset, 0.0922);
        let sim = *RobotModel::named("ur10-coppeliasim").unwrap().table();
        let offsets: Vec<f64> = sim.joints.iter().map(|j| j.theta_offset).collect();
        use std::f64::consts::FRAC_PI_2;
        assert_eq!(offsets, [0.0, -FRAC_PI_2, 0.0, 0.0, -FRAC_PI_2, 0.0]);
    }
}
