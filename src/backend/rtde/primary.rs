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
//!
//! The primary interface (30001, not the secondary) also sends robot messages as things
//! happen; the key messages among them announce each program the controller starts and
//! stops, by the name of its `def` (what UR's client library waits on after sending a script):
//!
//! ```text
//! message:      int32 length · uint8 type = 20 (robot message) · uint64 timestamp · int8 source
//!               · uint8 robot-message type = 7 (key message) · int32 code · int32 argument
//!               · uint8 title length · title (PROGRAM_XXX_STARTED | PROGRAM_XXX_STOPPED)
//!               · text, to the end (the program's name)
//! ```
//!
//! [`ProgramMonitor`] listens to them for the RTDE backend, so a fault can name the program
//! that replaced urmotion's.

use std::io::Read;
use std::net::{Shutdown, SocketAddr, TcpStream};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::model::StandardDh;

/// Message type of a robot-state message.
pub const ROBOT_STATE: u8 = 16;
/// Message type of a robot message (text, key, runtime exception, …).
pub const ROBOT_MESSAGE: u8 = 20;
/// Robot-message type of a key message.
pub const KEY_MESSAGE: u8 = 7;
/// The key message's title when a program starts.
pub const PROGRAM_STARTED: &str = "PROGRAM_XXX_STARTED";
/// The key message's title when a program ends.
pub const PROGRAM_STOPPED: &str = "PROGRAM_XXX_STOPPED";
/// The longest message read (a robot-state message is a few kilobytes).
const MAX_MESSAGE: usize = 1 << 20;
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

/// A program the controller announced starting or stopping (a key message).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ProgramEvent {
    /// Started (`PROGRAM_XXX_STARTED`) or stopped (`PROGRAM_XXX_STOPPED`).
    pub started: bool,
    /// The program's name (its `def`).
    pub name: String,
}

impl ProgramEvent {
    /// `name` started.
    pub fn started(name: impl Into<String>) -> Self {
        Self { started: true, name: name.into() }
    }

    /// `name` stopped.
    pub fn stopped(name: impl Into<String>) -> Self {
        Self { started: false, name: name.into() }
    }

    /// The key message, whole (what the emulator sends); `timestamp` in µs. Code and argument
    /// are 0 (urmotion reads neither).
    pub fn to_message(&self, timestamp: u64) -> Vec<u8> {
        let title = if self.started { PROGRAM_STARTED } else { PROGRAM_STOPPED };
        let mut out = Vec::with_capacity(32 + self.name.len());
        out.extend_from_slice(&[0; 4]);
        out.push(ROBOT_MESSAGE);
        out.extend_from_slice(&timestamp.to_be_bytes());
        out.push(0);
        out.push(KEY_MESSAGE);
        out.extend_from_slice(&0i32.to_be_bytes());
        out.extend_from_slice(&0i32.to_be_bytes());
        out.push(title.len() as u8);
        out.extend_from_slice(title.as_bytes());
        out.extend_from_slice(self.name.as_bytes());
        let len = out.len() as i32;
        out[..4].copy_from_slice(&len.to_be_bytes());
        out
    }

    /// The program event in one message (type byte and body, without the length), if it is one.
    pub fn parse(message_type: u8, body: &[u8]) -> Option<Self> {
        // timestamp (8), source (1), robot-message type (1), code (4), argument (4), title length (1)
        if message_type != ROBOT_MESSAGE || *body.get(9)? != KEY_MESSAGE {
            return None;
        }
        let title_len = usize::from(*body.get(18)?);
        let title = body.get(19..19 + title_len)?;
        let text = body.get(19 + title_len..)?;
        let started = match title {
            t if t == PROGRAM_STARTED.as_bytes() => true,
            t if t == PROGRAM_STOPPED.as_bytes() => false,
            _ => return None,
        };
        Some(Self { started, name: String::from_utf8_lossy(text).trim().to_string() })
    }
}

/// What the key messages since urmotion sent its program say became of it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ProgramFate {
    /// The controller started this program after urmotion's (the last one it announced).
    Replaced(String),
    /// urmotion's program ended and no other program started.
    Stopped,
    /// Nothing announced.
    Unknown,
}

/// Reads `events` (those after urmotion sent its program `own`; its own start among them
/// when `own_start_pending`, which is skipped).
pub fn fate(events: &[ProgramEvent], own: &str, own_start_pending: bool) -> ProgramFate {
    let mut skip_own = own_start_pending;
    let mut fate = ProgramFate::Unknown;
    for event in events {
        match event {
            ProgramEvent { started: true, name } if skip_own && name == own => skip_own = false,
            // The end of an earlier run of it, announced late.
            ProgramEvent { started: false, name } if skip_own && name == own => {}
            ProgramEvent { started: true, name } => fate = ProgramFate::Replaced(name.clone()),
            ProgramEvent { started: false, name } if name == own && fate == ProgramFate::Unknown => {
                fate = ProgramFate::Stopped;
            }
            ProgramEvent { started: false, .. } => {}
        }
    }
    fate
}

/// The events a [`ProgramMonitor`] has heard.
#[derive(Debug, Default)]
struct ProgramLog {
    /// The last [`LOG_LEN`] events; `events[0]` is event number `first`.
    events: Vec<ProgramEvent>,
    first: u64,
    /// Why the connection ended, once it has.
    ended: Option<String>,
}

/// Events kept.
const LOG_LEN: usize = 64;

impl ProgramLog {
    fn seen(&self) -> u64 {
        self.first + self.events.len() as u64
    }

    fn after(&self, mark: u64) -> &[ProgramEvent] {
        let skip = usize::try_from(mark.saturating_sub(self.first)).unwrap_or(usize::MAX);
        self.events.get(skip..).unwrap_or_default()
    }

    fn push(&mut self, event: ProgramEvent) {
        if self.events.len() == LOG_LEN {
            self.events.remove(0);
            self.first += 1;
        }
        self.events.push(event);
    }
}

type SharedLog = Arc<(Mutex<ProgramLog>, Condvar)>;

fn lock(shared: &SharedLog) -> MutexGuard<'_, ProgramLog> {
    shared.0.lock().unwrap_or_else(|p| p.into_inner())
}

/// A connection to the primary interface that keeps the programs the controller announces
/// starting and stopping, on a thread of its own. It only reads.
#[derive(Debug)]
pub struct ProgramMonitor {
    addr: SocketAddr,
    stream: TcpStream,
    log: SharedLog,
    reader: Option<JoinHandle<()>>,
}

impl ProgramMonitor {
    /// Connects to the primary interface at `addr` and starts listening.
    pub fn connect(addr: SocketAddr, timeout: Duration) -> Result<Self, PrimaryError> {
        let connect_error = |e: std::io::Error| PrimaryError::Connect { addr, reason: e.to_string() };
        let stream = TcpStream::connect_timeout(&addr, timeout).map_err(connect_error)?;
        let mut reading = stream.try_clone().map_err(connect_error)?;
        let log = SharedLog::default();
        let shared = log.clone();
        let reader = std::thread::Builder::new()
            .name(format!("primary-{addr}"))
            .spawn(move || {
                let reason = listen(&mut reading, &shared);
                lock(&shared).ended = Some(reason);
                shared.1.notify_all();
            })
            .map_err(connect_error)?;
        Ok(Self { addr, stream, log, reader: Some(reader) })
    }

    /// The primary interface's address.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Events heard so far (a mark for [`after`](Self::after)).
    pub fn seen(&self) -> u64 {
        lock(&self.log).seen()
    }

    /// Why the connection ended, if it has.
    pub fn ended(&self) -> Option<String> {
        lock(&self.log).ended.clone()
    }

    /// The events heard after the first `mark`, waiting up to `timeout` until `enough` holds of
    /// them (or the connection ends).
    pub fn after(
        &self,
        mark: u64,
        timeout: Duration,
        enough: impl Fn(&[ProgramEvent]) -> bool,
    ) -> Vec<ProgramEvent> {
        let deadline = Instant::now() + timeout;
        let mut log = lock(&self.log);
        loop {
            let now = Instant::now();
            if enough(log.after(mark)) || log.ended.is_some() || now >= deadline {
                return log.after(mark).to_vec();
            }
            log = match self.log.1.wait_timeout(log, deadline - now) {
                Ok((log, _)) => log,
                Err(p) => p.into_inner().0,
            };
        }
    }
}

impl Drop for ProgramMonitor {
    fn drop(&mut self) {
        // Unblocks the reader thread's read.
        let _ = self.stream.shutdown(Shutdown::Both);
        if let Some(reader) = self.reader.take() {
            let _ = reader.join();
        }
    }
}

/// The monitor's thread: every message, the program events kept. Returns why it ended.
fn listen(stream: &mut TcpStream, log: &SharedLog) -> String {
    loop {
        let mut header = [0u8; 5];
        if let Err(e) = stream.read_exact(&mut header) {
            return format!("the primary interface closed: {e}");
        }
        let len = i32::from_be_bytes([header[0], header[1], header[2], header[3]]);
        let Some(len) = usize::try_from(len).ok().filter(|l| (5..=MAX_MESSAGE).contains(l)) else {
            return format!("the primary interface sent a message of length {len}");
        };
        let mut body = vec![0u8; len - 5];
        if let Err(e) = stream.read_exact(&mut body) {
            return format!("the primary interface closed: {e}");
        }
        if let Some(event) = ProgramEvent::parse(header[4], &body) {
            tracing::debug!(started = event.started, program = %event.name, "controller program event");
            lock(log).push(event);
            log.1.notify_all();
        }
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
        let len =
            usize::try_from(len).ok().filter(|l| (5..=MAX_MESSAGE).contains(l)).ok_or(silent.clone())?;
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

    #[test]
    fn key_messages_round_trip_and_other_messages_are_not_program_events() {
        for event in [ProgramEvent::started("urmotion_speedj"), ProgramEvent::stopped("other_tool")] {
            let message = event.to_message(123_456);
            let len = i32::from_be_bytes(message[..4].try_into().unwrap());
            assert_eq!(len as usize, message.len());
            assert_eq!(ProgramEvent::parse(message[4], &message[5..]), Some(event));
        }
        let message = ProgramEvent::started("x").to_message(0);
        assert_eq!(ProgramEvent::parse(ROBOT_STATE, &message[5..]), None);
        let mut text = message.clone();
        text[14] = 0; // a text message, not a key message
        assert_eq!(ProgramEvent::parse(text[4], &text[5..]), None);
        let mut other_key = message.clone();
        other_key[34] = b'Y'; // PROGRAM_XXY_STARTED: another key message
        assert_eq!(ProgramEvent::parse(other_key[4], &other_key[5..]), None);
        assert_eq!(ProgramEvent::parse(message[4], &message[5..20]), None, "truncated");
    }

    #[test]
    fn the_fate_of_urmotions_program_is_the_last_program_started_after_it() {
        let own = "urmotion_speedj";
        let (start, stop) = (ProgramEvent::started, ProgramEvent::stopped);
        assert_eq!(fate(&[], own, true), ProgramFate::Unknown);
        assert_eq!(fate(&[start(own)], own, true), ProgramFate::Unknown, "its own start");
        assert_eq!(fate(&[start(own), stop(own)], own, true), ProgramFate::Stopped);
        assert_eq!(fate(&[stop(own), start(own)], own, true), ProgramFate::Unknown, "an earlier run's end");
        let replaced = [start(own), stop(own), start("other_tool"), stop("other_tool")];
        assert_eq!(fate(&replaced, own, true), ProgramFate::Replaced("other_tool".into()));
        // Its own start already heard: another urmotion program of the same name replaced it.
        assert_eq!(fate(&[stop(own), start(own)], own, false), ProgramFate::Replaced(own.into()));
        assert_eq!(
            fate(&[start("a"), start("b")], own, false),
            ProgramFate::Replaced("b".into()),
            "the last one started"
        );
    }

    #[test]
    fn the_monitor_keeps_the_programs_announced_and_waits_for_them() {
        let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = listener.local_addr().unwrap();
        let monitor = ProgramMonitor::connect(addr, Duration::from_secs(1)).unwrap();
        let (mut controller, _) = listener.accept().unwrap();
        let mark = monitor.seen();
        assert!(monitor.after(mark, Duration::ZERO, |e| !e.is_empty()).is_empty());
        let state = KinematicsInfo {
            checksum: [0; 6],
            dh: StandardDh::nominal(RobotModel::ur10().spec().geometry),
            calibration_status: 1,
        };
        use std::io::Write;
        controller.write_all(&state.to_message()).unwrap();
        controller.write_all(&ProgramEvent::stopped("urmotion_speedj").to_message(1)).unwrap();
        controller.write_all(&ProgramEvent::started("other_tool").to_message(2)).unwrap();
        let events = monitor.after(mark, Duration::from_secs(5), |e| e.len() == 2);
        assert_eq!(events, [ProgramEvent::stopped("urmotion_speedj"), ProgramEvent::started("other_tool")]);
        assert_eq!(monitor.seen(), mark + 2);
        drop(controller);
        let _ = monitor.after(mark, Duration::from_secs(5), |_| false);
        assert!(monitor.ended().is_some());
    }
}
