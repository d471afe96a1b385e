//! Quintic time scaling `r(t) = 10τ³ − 15τ⁴ + 6τ⁵`, `τ = t/t_f` (the seed's §3.1).

/// The scaling and its time derivatives at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scaling {
    /// `r ∈ [0, 1]`.
    pub r: f64,
    /// `ṙ` (1/s).
    pub r_dot: f64,
    /// `r̈` (1/s²).
    pub r_ddot: f64,
}

/// Quintic rest-to-rest scaling over `[0, t_f]`: zero velocity and acceleration at both ends.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuinticScaling {
    duration: f64,
}

impl QuinticScaling {
    /// Scaling over `duration = t_f` seconds. The caller guarantees `duration > 0`.
    pub fn new(duration: f64) -> Self {
        Self { duration }
    }

    /// `t_f` (s).
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// `r, ṙ, r̈` at `t` seconds; `r = 0` before the start and `r = 1`, `ṙ = 0` from `t_f` on.
    pub fn sample(&self, t: f64) -> Scaling {
        if t <= 0.0 {
            return Scaling { r: 0.0, r_dot: 0.0, r_ddot: 0.0 };
        }
        if t >= self.duration {
            return Scaling { r: 1.0, r_dot: 0.0, r_ddot: 0.0 };
        }
        let tf = self.duration;
        let tau = t / tf;
        let tau2 = tau * tau;
        let tau3 = tau2 * tau;
        Scaling {
            r: tau3 * (10.0 - 15.0 * tau + 6.0 * tau2),
            r_dot: 30.0 * tau2 * (1.0 - 2.0 * tau + tau2) / tf,
            r_ddot: 60.0 * tau * (1.0 - 3.0 * tau + 2.0 * tau2) / (tf * tf),
        }
    }

    /// The largest `ṙ` over the move, at `τ = ½`: `15 / (8 t_f)`.
    pub fn peak_rate(&self) -> f64 {
        15.0 / (8.0 * self.duration)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn endpoints_and_midpoint() {
        let s = QuinticScaling::new(2.0);
        assert_eq!(s.sample(0.0).r, 0.0);
        assert_eq!(s.sample(2.0).r, 1.0);
        assert_eq!(s.sample(5.0).r_dot, 0.0);
        let mid = s.sample(1.0);
        assert!((mid.r - 0.5).abs() < 1e-15);
        assert!((mid.r_dot - s.peak_rate()).abs() < 1e-15);
        assert!(mid.r_ddot.abs() < 1e-15);
    }
}
