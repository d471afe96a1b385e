//! Joint limits and the controller cycle of a model.

/// Per-joint position, speed and acceleration limits. Radians, rad/s, rad/s².
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    /// Lowest allowed joint position (rad).
    pub position_min: [f64; 6],
    /// Highest allowed joint position (rad).
    pub position_max: [f64; 6],
    /// Largest allowed joint speed, symmetric (rad/s).
    pub speed_max: [f64; 6],
    /// Largest joint acceleration the planner uses, symmetric (rad/s²).
    pub acceleration_max: [f64; 6],
}

/// The ±2π range that every UR joint has.
pub const UR_POSITION_RANGE: f64 = 2.0 * std::f64::consts::PI;

impl JointLimits {
    /// UR limits: ±2π on every joint, the given speed limits (deg/s in, rad/s stored) and
    /// acceleration limits (rad/s²).
    pub const fn ur(speed_max_deg_s: [f64; 6], acceleration_max: [f64; 6]) -> Self {
        let mut speed_max = [0.0; 6];
        let mut i = 0;
        while i < 6 {
            speed_max[i] = speed_max_deg_s[i].to_radians();
            i += 1;
        }
        Self {
            position_min: [-UR_POSITION_RANGE; 6],
            position_max: [UR_POSITION_RANGE; 6],
            speed_max,
            acceleration_max,
        }
    }

    /// Whether `q` lies inside the position limits (inclusive).
    pub fn contains_position(&self, joint: usize, q: f64) -> bool {
        q >= self.position_min[joint] && q <= self.position_max[joint]
    }
}

/// The controller generation, which fixes the control cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ControllerCycle {
    /// CB3 controllers: 125 Hz (8 ms).
    Cb3,
    /// e-Series controllers: 500 Hz (2 ms).
    ESeries,
}

impl ControllerCycle {
    /// Control rate (Hz).
    pub const fn rate_hz(self) -> f64 {
        match self {
            Self::Cb3 => 125.0,
            Self::ESeries => 500.0,
        }
    }

    /// The generation's name: `cb3`, `e-series`.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Cb3 => "cb3",
            Self::ESeries => "e-series",
        }
    }

    /// Control period (s).
    pub const fn period_s(self) -> f64 {
        1.0 / self.rate_hz()
    }
}
