//! Where a robot's arm is, and the factory that connects to it: every backend is built here.

use super::coppeliasim::CoppeliaSimBackend;
use super::coppeliasim::address::CoppeliaSimAddress;
use super::rtde::RtdeBackend;
use super::rtde::address::RtdeAddress;
use super::sim::SimulatedArm;
use super::{Backend, CommandMode};
use crate::kinematics::Joints;
use crate::model::{Calibration, RobotModel, Tooling};

/// Where a robot's arm is.
#[derive(Debug, Clone, PartialEq)]
pub enum BackendSpec {
    /// The built-in simulated arm.
    Sim,
    /// A UR controller over RTDE.
    Rtde(RtdeAddress),
    /// CoppeliaSim's UR10 over the ZeroMQ remote API.
    CoppeliaSim(CoppeliaSimAddress),
}

impl BackendSpec {
    /// The model a robot on this backend gets when none is named: CoppeliaSim's UR10 scene
    /// needs the seed's CoppeliaSim table.
    pub fn default_model(&self) -> &'static str {
        match self {
            Self::CoppeliaSim(_) => crate::backend::coppeliasim::MODEL,
            Self::Sim | Self::Rtde(_) => "ur10",
        }
    }

    /// Parses `sim`, `coppeliasim://HOST:PORT` or `rtde://HOST`.
    pub fn parse(text: &str) -> Result<Self, String> {
        match text {
            "sim" => Ok(Self::Sim),
            t if t.starts_with("rtde://") => {
                RtdeAddress::parse(t).map(Self::Rtde).map_err(|e| format!("backend {e}"))
            }
            t if t.starts_with("coppeliasim://") => {
                CoppeliaSimAddress::parse(t).map(Self::CoppeliaSim).map_err(|e| format!("backend {e}"))
            }
            t => Err(format!("backend `{t}`: expected `sim`, `coppeliasim://HOST:PORT` or `rtde://HOST`")),
        }
    }
}

/// A connected arm.
pub struct Connected {
    /// The backend.
    pub backend: Box<dyn Backend>,
    /// The rate its loop must run at (a controller's cycle, a simulation's step) (Hz).
    pub rate: f64,
    /// The arm's own calibration, when it reports one (a UR controller's KinematicsInfo).
    pub calibration: Option<Calibration>,
}

impl std::fmt::Debug for Connected {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Connected")
            .field("backend", &self.backend.kind())
            .field("rate", &self.rate)
            .field("calibration", &self.calibration)
            .finish()
    }
}

/// Connects to the arm `spec` names, for `model` carrying `tooling`, at `rate` Hz if given.
/// `initial_joints` places the simulated arm (rad); a real arm starts where it is.
pub fn connect(
    spec: &BackendSpec,
    model: &RobotModel,
    tooling: &Tooling,
    rate: Option<f64>,
    initial_joints: Option<[f64; 6]>,
) -> Result<Connected, String> {
    if initial_joints.is_some() && *spec != BackendSpec::Sim {
        return Err("initial_joints only applies to the simulated arm; a real arm starts where it is".into());
    }
    match spec {
        BackendSpec::Sim => {
            let rate = rate.unwrap_or(model.cycle().rate_hz());
            let q0 = initial_joints.unwrap_or(model.home());
            if !q0.iter().all(|q| q.is_finite()) {
                return Err("initial_joints must be finite".into());
            }
            let backend = Box::new(SimulatedArm::new(Joints::from(q0), 1.0 / rate, CommandMode::Velocity));
            Ok(Connected { backend, rate, calibration: None })
        }
        BackendSpec::Rtde(address) => {
            let backend =
                RtdeBackend::connect(address.clone(), model, tooling, rate).map_err(|e| e.to_string())?;
            let rate = backend.cycle().map_or(model.cycle().rate_hz(), |c| 1.0 / c.as_secs_f64());
            let calibration = backend.calibration();
            Ok(Connected { backend: Box::new(backend), rate, calibration })
        }
        BackendSpec::CoppeliaSim(address) => {
            let backend = CoppeliaSimBackend::connect(address.clone(), model).map_err(|e| e.to_string())?;
            // Lockstep: the session's dt is the simulation's time step.
            let step_rate = 1.0 / backend.dt();
            if rate.is_some_and(|r| (r - step_rate).abs() > 1e-9) {
                return Err(format!(
                    "the simulation steps every {} s, so the loop runs at {step_rate} Hz; leave --rate out (or change the scene's time step)",
                    backend.dt()
                ));
            }
            Ok(Connected { backend: Box::new(backend), rate: step_rate, calibration: None })
        }
    }
}
