//! Modified Denavit–Hartenberg (Craig) tables, the seed's §2.3.
//!
//! Frame `j` is reached from frame `j−1` by `Rx(α_{j−1})·Tx(a_{j−1})·Rz(θ_j)·Tz(r_j)`, with
//! `θ_j = q_j + θ_offset_j`. The seed's printed matrix mixes the standard-DH rotation block with
//! the modified-DH translation; `kinematics` uses the correct matrix (docs/control-law.md, "Geometry").

/// One row of a modified-DH table. Lengths in metres, angles in radians.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MdhJoint {
    /// `α_{j−1}`: twist about the previous frame's x axis (rad).
    pub alpha_prev: f64,
    /// `a_{j−1}`: distance along the previous frame's x axis (m).
    pub a_prev: f64,
    /// `r_j` (the seed's `d_j`): offset along this frame's z axis (m).
    pub r: f64,
    /// Constant added to the joint coordinate: `θ_j = q_j + theta_offset` (rad).
    pub theta_offset: f64,
}

/// A six-joint modified-DH chain plus the effector offset `r7` along `z6` (the seed's `O67`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MdhTable {
    /// Joints base to wrist 3.
    pub joints: [MdhJoint; 6],
    /// `r7`: the effector point `O7` sits at `(0, 0, r7)` in frame 6 (m).
    pub effector_offset: f64,
}

/// The published (standard-DH) geometry of a UR arm, as UR lists it: `d1, a2, a3, d4, d5, d6`
/// with `α = (π/2, 0, 0, π/2, −π/2, 0)`. `a2` and `a3` are negative in UR's convention.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UrGeometry {
    /// Base height (m).
    pub d1: f64,
    /// Upper-arm length, negative (m).
    pub a2: f64,
    /// Forearm length, negative (m).
    pub a3: f64,
    /// Shoulder offset (m).
    pub d4: f64,
    /// Wrist 1 to wrist 2 (m).
    pub d5: f64,
    /// Wrist 2 to the tool flange (m).
    pub d6: f64,
}

/// Standard-DH twist angles shared by every UR arm.
pub const UR_STANDARD_ALPHA: [f64; 6] =
    [std::f64::consts::FRAC_PI_2, 0.0, 0.0, std::f64::consts::FRAC_PI_2, -std::f64::consts::FRAC_PI_2, 0.0];

impl MdhTable {
    /// The seed's table for a UR arm (§2.3 "Robot Réel"): `r1 = d1`, `a_{2} = a2`, `a_{3} = a3`
    /// (the seed writes them `−a2`, `−a3` with positive lengths), `r2 = d4` (legitimate since
    /// axes 2, 3 and 4 are parallel), `r5 = d5`, `r7 = d6`.
    ///
    /// `theta_offset` is added to each joint; `[0; 6]` is the real robot, and
    /// [`COPPELIASIM_THETA_OFFSET`] the seed's simulator variant.
    pub const fn from_ur(geometry: UrGeometry, theta_offset: [f64; 6]) -> Self {
        use std::f64::consts::FRAC_PI_2;
        const fn row(alpha_prev: f64, a_prev: f64, r: f64, theta_offset: f64) -> MdhJoint {
            MdhJoint { alpha_prev, a_prev, r, theta_offset }
        }
        Self {
            joints: [
                row(0.0, 0.0, geometry.d1, theta_offset[0]),
                row(FRAC_PI_2, 0.0, geometry.d4, theta_offset[1]),
                row(0.0, geometry.a2, 0.0, theta_offset[2]),
                row(0.0, geometry.a3, 0.0, theta_offset[3]),
                row(FRAC_PI_2, 0.0, geometry.d5, theta_offset[4]),
                row(-FRAC_PI_2, 0.0, 0.0, theta_offset[5]),
            ],
            effector_offset: geometry.d6,
        }
    }
}

/// The seed's CoppeliaSim table: `θ2 − π/2` and `θ5 − π/2`, so that
/// `fk_sim(q) = fk_real(q + COPPELIASIM_THETA_OFFSET)`.
pub const COPPELIASIM_THETA_OFFSET: [f64; 6] =
    [0.0, -std::f64::consts::FRAC_PI_2, 0.0, 0.0, -std::f64::consts::FRAC_PI_2, 0.0];
