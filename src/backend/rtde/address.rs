//! `rtde://HOST?rtde_port=…&script_port=…&dashboard_port=…&watchdog_ms=…`: where the
//! controller is and how the backend talks to it.

use std::net::{SocketAddr, ToSocketAddrs};
use std::time::Duration;

/// Where a UR controller is, and the backend's timing settings.
#[derive(Debug, Clone, PartialEq)]
pub struct RtdeAddress {
    /// Host name or address.
    pub host: String,
    /// RTDE port (30004).
    pub rtde_port: u16,
    /// Port the program is sent to (30002, the secondary interface).
    pub script_port: u16,
    /// Dashboard server port (29999).
    pub dashboard_port: u16,
    /// Primary interface port (30001): `urmotion check` tests it, the backend listens there for
    /// the programs the controller starts (to name one that replaces urmotion's).
    pub primary_port: u16,
    /// The program stops the arm when commands stop for this long.
    pub watchdog: Duration,
    /// The backend faults when no RTDE data arrives for this long.
    pub timeout: Duration,
    /// First input/output register of the recipe (0..=[`MAX_REGISTER_BASE`]; 24 and up is the
    /// range meant for external RTDE clients). The recipe takes a block from it:
    /// `input_int_register_N`, `_N+1` and the [`DOUBLE_REGISTERS`] `input_double_register_N`
    /// to `_N+6`, and `output_int_register_N`, `_N+1`.
    pub register_base: usize,
    /// `speedj` acceleration of the leading joint (rad/s²).
    pub acceleration: f64,
}

/// The largest `register_base` (its block of doubles ends at register 46 of 0..=47).
pub const MAX_REGISTER_BASE: usize = 40;
/// Input int registers the recipe takes from the base: the sequence and the mode.
pub const INT_REGISTERS: usize = 2;
/// Input double registers the recipe takes from the base: six joint speeds and the acceleration.
pub const DOUBLE_REGISTERS: usize = 7;

const KEYS: &str = "rtde_port, script_port, dashboard_port, primary_port, watchdog_ms, timeout_ms, register_base, acceleration";

impl RtdeAddress {
    /// Parses an `rtde://` URL; the error says which part is wrong.
    pub fn parse(text: &str) -> Result<Self, String> {
        let url = url::Url::parse(text).map_err(|e| format!("`{text}`: {e}; expected rtde://HOST"))?;
        if url.scheme() != "rtde" {
            return Err(format!("`{text}`: expected the scheme rtde://"));
        }
        let host = url.host_str().filter(|h| !h.is_empty()).ok_or_else(|| format!("`{text}`: no host"))?;
        if url.port().is_some() || !matches!(url.path(), "" | "/") {
            return Err(format!("`{text}`: give ports as ?rtde_port=…&script_port=…&dashboard_port=…"));
        }
        let mut address = Self {
            host: host.trim_start_matches('[').trim_end_matches(']').to_string(),
            rtde_port: 30004,
            script_port: 30002,
            dashboard_port: 29999,
            primary_port: 30001,
            watchdog: Duration::from_millis(100),
            timeout: Duration::from_millis(100),
            register_base: 24,
            acceleration: 20.0,
        };
        for (key, value) in url.query_pairs() {
            let number = |lo: f64, hi: f64| -> Result<f64, String> {
                value
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite() && (lo..=hi).contains(v))
                    .ok_or_else(|| format!("`{text}`: {key}={value} must be a number in {lo}..={hi}"))
            };
            match key.as_ref() {
                "rtde_port" => address.rtde_port = number(1.0, 65535.0)? as u16,
                "script_port" => address.script_port = number(1.0, 65535.0)? as u16,
                "dashboard_port" => address.dashboard_port = number(1.0, 65535.0)? as u16,
                "primary_port" => address.primary_port = number(1.0, 65535.0)? as u16,
                "watchdog_ms" => address.watchdog = Duration::from_millis(number(10.0, 1000.0)? as u64),
                "timeout_ms" => address.timeout = Duration::from_millis(number(10.0, 5000.0)? as u64),
                "register_base" => {
                    address.register_base = number(0.0, MAX_REGISTER_BASE as f64)? as usize;
                }
                "acceleration" => address.acceleration = number(0.1, 40.0)?,
                other => return Err(format!("`{text}`: unknown setting `{other}`; known: {KEYS}")),
            }
        }
        Ok(address)
    }

    /// Resolves `port` on the host.
    pub fn socket(&self, port: u16) -> Result<SocketAddr, String> {
        (self.host.as_str(), port)
            .to_socket_addrs()
            .map_err(|e| format!("cannot resolve `{}`: {e}", self.host))?
            .next()
            .ok_or_else(|| format!("`{}` resolves to no address", self.host))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_controller_ports_and_settings_override_them() {
        let a = RtdeAddress::parse("rtde://127.0.0.2").unwrap();
        assert_eq!(
            (a.host.as_str(), a.rtde_port, a.script_port, a.dashboard_port),
            ("127.0.0.2", 30004, 30002, 29999)
        );
        assert_eq!(a.watchdog, Duration::from_millis(100));
        let b = RtdeAddress::parse(
            "rtde://localhost?rtde_port=4000&script_port=4001&dashboard_port=4002&watchdog_ms=50",
        )
        .unwrap();
        assert_eq!((b.rtde_port, b.script_port, b.dashboard_port), (4000, 4001, 4002));
        assert_eq!(b.watchdog, Duration::from_millis(50));
        assert_eq!(b.socket(b.rtde_port).unwrap().port(), 4000);
    }

    #[test]
    fn mistakes_say_what_to_write() {
        assert!(RtdeAddress::parse("rtde://").unwrap_err().contains("no host"));
        assert!(RtdeAddress::parse("rtde://h:30004").unwrap_err().contains("?rtde_port="));
        assert!(RtdeAddress::parse("rtde://h?port=1").unwrap_err().contains("known: rtde_port"));
        assert!(RtdeAddress::parse("rtde://h?watchdog_ms=5").unwrap_err().contains("10..=1000"));
        assert!(RtdeAddress::parse("rtde://h?rtde_port=x").unwrap_err().contains("rtde_port=x"));
        assert!(RtdeAddress::parse("http://h").unwrap_err().contains("rtde://"));
    }
}
