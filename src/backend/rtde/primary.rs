//! The calibration a UR controller reports on its primary/secondary interface (30001/30002).
//!
//! The controller streams robot-state messages (10 Hz) made of sub-packages; the
//! KinematicsInfo sub-package carries the arm's calibrated standard-DH table. Layout, big
//! endian, as UR's client library reads it (docs/protocols.md, "Primary interface"):
//!
//! ```text
//! message:      int32 length (whole message) · uint8 type = 16 (robot state) · sub-packages…
//! sub-package:  int32 length (whole package) · uint8 type = 5 (kinematics info)
//!               uint32 checksum[6] · double dh_theta[6] · dh_a[6] · dh_d[6] · dh_alpha[6]
//!               · uint32 calibration_status
//! ```
//!
//! Other messages (version, text) and sub-packages are skipped by their length.

use std::io::Read;
use std::net::{SocketAddr, TcpStream};
use std::time::{Duration, Instant};

use crate::model::StandardDh;

/// Message type of a robot-state message.
pub const ROBOT_STATE: u8 = 16;
/// Sub-package type of KinematicsInfo.
pub const KINEMATICS_INFO: u8 = 5;
/// Length of a KinematicsInfo sub-package, header included.
pub const KINEMATICS_INFO_LEN: usize = 5 + 6 * 4 + 4 * 6 * 8 + 4;

/// What the KinematicsInfo sub-package holds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KinematicsInfo {
    /// Per-joint checksums of the calibration.
    pub checksum: [u32; 6],
    /// The calibrated standard-DH table.
    pub dh: StandardDh,
    /// The controller's calibration status.
    pub calibration_status: u32,
}

impl KinematicsInfo {
    /// A robot-state message holding only this sub-package (what the emulator sends).
    pub fn to_message(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(5 + KINEMATICS_INFO_LEN);
        out.extend_from_slice(&((5 + KINEMATICS_INFO_LEN) as i32).to_be_bytes());
        out.push(ROBOT_STATE);
        out.extend_from_slice(&(KINEMATICS_INFO_LEN as i32).to_be_bytes());
        out.push(KINEMATICS_INFO);
        for c in self.checksum {
            out.extend_from_slice(&c.to_be_bytes());
        }
        for values in [self.dh.theta, self.dh.a, self.dh.d, self.dh.alpha] {
            for v in values {
                out.extend_from_slice(&v.to_be_bytes());
            }
        }
        out.extend_from_slice(&self.calibration_status.to_be_bytes());
        out
    }

    /// The KinematicsInfo in one message (type byte and body, without the length), if it
    /// holds one. Malformed lengths end the search.
    pub fn find_in(message_type: u8, body: &[u8]) -> Option<Self> {
        if message_type != ROBOT_STATE {
            return None;
        }
        let mut rest = body;
        while rest.len() >= 5 {
            let len = i32::from_be_bytes(rest[..4].try_into().ok()?);
            let len = usize::try_from(len).ok().filter(|l| (5..=rest.len()).contains(l))?;
            if rest[4] == KINEMATICS_INFO {
                return Self::parse(&rest[5..len]);
            }
            rest = &rest[len..];
        }
        None
    }

    /// The sub-package's content (after its 5-byte header).
    fn parse(content: &[u8]) -> Option<Self> {
        // The status is a uint32 in UR's client library, a uint8 in older documents.
        if content.len() < 6 * 4 + 4 * 6 * 8 + 1 {
            return None;
        }
        let u32_at = |i: usize| content.get(i..i + 4).and_then(|b| b.try_into().ok()).map(u32::from_be_bytes);
        let f64_at = |i: usize| content.get(i..i + 8).and_then(|b| b.try_into().ok()).map(f64::from_be_bytes);
        let mut checksum = [0; 6];
        for (i, c) in checksum.iter_mut().enumerate() {
            *c = u32_at(4 * i)?;
        }
        let mut tables = [[0.0; 6]; 4];
        for (t, table) in tables.iter_mut().enumerate() {
            for (i, v) in table.iter_mut().enumerate() {
                *v = f64_at(24 + 48 * t + 8 * i)?;
            }
        }
        let status_at = 24 + 4 * 48;
        let calibration_status = u32_at(status_at).unwrap_or(u32::from(content[status_at]));
        let [theta, a, d, alpha] = tables;
        Some(Self { checksum, dh: StandardDh { theta, a, d, alpha }, calibration_status })
    }
}

/// Why the calibration could not be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PrimaryError {
    /// No connection.
    #[error("cannot connect to {addr}: {reason}")]
    Connect {
        /// Where.
        addr: SocketAddr,
        /// What the OS said.
        reason: String,
    },
    /// Connected, but no KinematicsInfo arrived in time.
    #[error("{addr} sent no KinematicsInfo within {waited_ms} ms (a controller older than 3.6 sends none)")]
    Silent {
        /// Where.
        addr: SocketAddr,
        /// How long was waited.
        waited_ms: u64,
    },
}

/// Connects to the primary or secondary interface at `addr` and reads messages until one holds
/// the KinematicsInfo, for at most `timeout`.
pub fn read_kinematics_info(addr: SocketAddr, timeout: Duration) -> Result<KinematicsInfo, PrimaryError> {
    let connect_error = |e: std::io::Error| PrimaryError::Connect { addr, reason: e.to_string() };
    let mut stream = TcpStream::connect_timeout(&addr, timeout).map_err(connect_error)?;
    let deadline = Instant::now() + timeout;
    let silent = PrimaryError::Silent { addr, waited_ms: timeout.as_millis() as u64 };
    let mut read_exact = |buf: &mut [u8]| -> Result<(), PrimaryError> {
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return Err(silent.clone());
        }
        stream.set_read_timeout(Some(left)).map_err(connect_error)?;
        stream.read_exact(buf).map_err(|_| silent.clone())
    };
    loop {
        let mut header = [0u8; 5];
        read_exact(&mut header)?;
        let len = i32::from_be_bytes([header[0], header[1], header[2], header[3]]);
        // A robot-state message is a few kilobytes; anything else is not this protocol.
        let len = usize::try_from(len).ok().filter(|l| (5..=1 << 20).contains(l)).ok_or(silent.clone())?;
        let mut body = vec![0u8; len - 5];
        read_exact(&mut body)?;
        if let Some(info) = KinematicsInfo::find_in(header[4], &body) {
            return Ok(info);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{RobotModel, StandardDh};

    #[test]
    fn a_kinematics_info_round_trips_and_is_found_among_other_sub_packages() {
        let mut dh = StandardDh::nominal(RobotModel::ur10().spec().geometry);
        dh.theta[2] = 1.5e-4;
        let info = KinematicsInfo { checksum: [1, 2, 3, 4, 5, 0xdead_beef], dh, calibration_status: 2 };
        let message = info.to_message();
        assert_eq!(message.len(), 5 + KINEMATICS_INFO_LEN);
        assert_eq!(KINEMATICS_INFO_LEN, 225, "UR's documented sub-package length");
        // Another sub-package first (robot mode data, type 0), as a controller sends it.
        let mut body = vec![0, 0, 0, 9, 0, 1, 2, 3, 4];
        body.extend_from_slice(&message[5..]);
        assert_eq!(KinematicsInfo::find_in(ROBOT_STATE, &body), Some(info));
        assert_eq!(KinematicsInfo::find_in(20, &body), None, "a version message holds none");
        // A truncated or lying length is not read past.
        assert_eq!(KinematicsInfo::find_in(ROBOT_STATE, &body[..100]), None);
        assert_eq!(KinematicsInfo::find_in(ROBOT_STATE, &[0, 0, 0, 1, 5]), None);
    }
}
