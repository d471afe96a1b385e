//! The dashboard server (port 29999): a greeting line, then one answer line per command, in
//! the words of a real controller for the common commands.
//!
//! Fault switches for tests are extra commands under `emulator` (no UR controller has them):
//!
//! | command | effect |
//! |---|---|
//! | `emulator protective_stop` | protective stop (program stopped, arm stopped) |
//! | `emulator emergency_stop` / `emulator release_emergency_stop` | the e-stop button |
//! | `emulator speed_scaling X` / `emulator speed_slider X` | 0..1 |
//! | `emulator freeze on` / `off` | stop / resume sending RTDE output packages |
//! | `emulator delay MS` | hold every output package back MS milliseconds |
//! | `emulator drop_connections` | close every RTDE connection |
//! | `emulator state` | one line: joints, TCP, payload, calibration, modes, program, programs started |
//!
//! As on a controller, `programState` and `get loaded program` are about the teach pendant's
//! program (a `.urp`; the emulator has none): a program sent to the script port shows in
//! `running` (and in `runtime_state`, and the primary interface's key messages), not there.

use std::sync::Arc;
use std::time::Duration;

use tokio::io::{AsyncBufReadExt, AsyncWriteExt, BufReader};
use tokio::net::TcpListener;
use tokio_util::sync::CancellationToken;

use super::Emulator;
use super::controller::{robot_mode, safety_mode};
use crate::backend::rtde::controller_state::{robot_mode_name, safety_mode_name};

/// The greeting every connection gets first.
pub const GREETING: &str = "Connected: Universal Robots Dashboard Server";

/// Serves dashboard connections until `shutdown`.
pub async fn serve(listener: TcpListener, emulator: Arc<Emulator>, shutdown: CancellationToken) {
    super::accept_loop(listener, shutdown, move |stream, _peer| {
        let emulator = emulator.clone();
        async move {
            let (reader, mut writer) = stream.into_split();
            if writer.write_all(format!("{GREETING}\n").as_bytes()).await.is_err() {
                return;
            }
            let mut lines = BufReader::new(reader).lines();
            while let Ok(Some(line)) = lines.next_line().await {
                let (answer, close) = answer(&emulator, line.trim());
                if writer.write_all(format!("{answer}\n").as_bytes()).await.is_err() || close {
                    return;
                }
            }
        }
    })
    .await;
}

/// The answer to one command, and whether the connection closes after it.
pub fn answer(emulator: &Emulator, command: &str) -> (String, bool) {
    let mut c = emulator.controller();
    let e_series = c.version().major >= 5;
    let reply = match command {
        "robotmode" => format!("Robotmode: {}", robot_mode_name(c.robot_mode())),
        "safetymode" => format!("Safetymode: {}", safety_mode_name(c.safety_mode())),
        "safetystatus" => format!("Safetystatus: {}", safety_mode_name(c.safety_mode())),
        // The pendant's program: none loaded (`<unnamed>`), so stopped whatever script runs.
        "programState" => "STOPPED <unnamed>".into(),
        "get loaded program" => "No program loaded".into(),
        "running" => format!("Program running: {}", c.program_running()),
        "power on" => {
            if c.power_on() {
                "Powering on".into()
            } else {
                "Failed to execute: power on (emergency stop active)".into()
            }
        }
        "power off" => {
            c.power_off();
            "Powering off".into()
        }
        "brake release" => {
            if c.brake_release() {
                "Brake releasing".into()
            } else {
                "Failed to execute: brake release (power the arm on first)".into()
            }
        }
        "unlock protective stop" => {
            if c.unlock_protective_stop() {
                "Protective stop releasing".into()
            } else {
                "Cannot unlock protective stop: the robot is not in protective stop".into()
            }
        }
        "close safety popup" | "close popup" => "closing safety popup".into(),
        "play" => match c.play() {
            Ok(()) => "Starting program".into(),
            Err(reason) => format!("Failed to execute: play ({reason})"),
        },
        "stop" => {
            c.stop_program("stopped from the dashboard");
            "Stopped".into()
        }
        "pause" => {
            c.stop_program("paused from the dashboard");
            "Pausing program".into()
        }
        "PolyscopeVersion" => format!("URSoftware {} (emulated by urmotion)", c.version()),
        "get serial number" => "20180000000".into(),
        "get robot model" => c.model().name().trim_end_matches("-coppeliasim").to_uppercase(),
        "is in remote control" if e_series => "true".into(),
        "quit" => return ("Disconnected".into(), true),
        other => match other.strip_prefix("emulator ") {
            Some(switch) => {
                drop(c);
                return (emulator_switch(emulator, switch.trim()), false);
            }
            None => format!("could not understand: '{other}'"),
        },
    };
    (reply, false)
}

fn emulator_switch(emulator: &Emulator, switch: &str) -> String {
    let (name, arg) = switch.split_once(' ').map_or((switch, ""), |(n, a)| (n, a.trim()));
    let fraction = || arg.parse::<f64>().ok().filter(|f| (0.0..=1.0).contains(f));
    match name {
        "protective_stop" => {
            emulator.controller().protective_stop("emulator switch");
            "ok: protective stop".into()
        }
        "emergency_stop" => {
            emulator.controller().emergency_stop();
            "ok: emergency stop".into()
        }
        "release_emergency_stop" => {
            emulator.controller().release_emergency_stop();
            "ok: emergency stop released; power on and release the brakes".into()
        }
        "speed_scaling" => match fraction() {
            Some(f) => {
                emulator.controller().set_speed_scaling(f);
                format!("ok: speed scaling {f}")
            }
            None => "error: speed_scaling takes a number in 0..1".into(),
        },
        "speed_slider" => match fraction() {
            Some(f) => {
                emulator.controller().set_speed_slider(f);
                format!("ok: speed slider {f}")
            }
            None => "error: speed_slider takes a number in 0..1".into(),
        },
        "freeze" => match arg {
            "on" | "off" => {
                emulator.set_switches(|s| s.freeze = arg == "on");
                format!("ok: freeze {arg}")
            }
            _ => "error: freeze takes on or off".into(),
        },
        "delay" => match arg.parse::<u64>() {
            Ok(ms) if ms <= 10_000 => {
                emulator.set_switches(|s| s.delay = Duration::from_millis(ms));
                format!("ok: delay {ms} ms")
            }
            _ => "error: delay takes milliseconds (0..10000)".into(),
        },
        "drop_connections" => {
            emulator.drop_connections();
            "ok: RTDE connections dropped".into()
        }
        "state" => {
            let controller = emulator.controller();
            let s = controller.snapshot();
            let payload = controller.payload();
            let calibration = controller.model().calibration();
            serde_json::json!({
                "tcp": controller.model().tool().pose,
                "tcp_pose": s.tcp_pose,
                "payload": {"mass": payload.mass, "cog": payload.cog},
                "calibration": {"source": calibration.source.as_str(), "checksum": calibration.checksum_hex()},
                "timestamp": s.timestamp,
                "q": s.q,
                "qd": s.qd,
                "robot_mode": s.robot_mode,
                "safety_mode": s.safety_mode,
                "program_running": s.program_running,
                "program": controller.program_name(),
                "programs_started": controller.programs_started(),
                "output_int_registers": s.output_int.to_vec(),
                "last_stop_reason": controller.last_stop_reason(),
                "powered": s.robot_mode != robot_mode::POWER_OFF,
                "normal": s.safety_mode == safety_mode::NORMAL,
            })
            .to_string()
        }
        other => format!(
            "error: unknown switch `{other}`; known: protective_stop, emergency_stop, release_emergency_stop, speed_scaling X, speed_slider X, freeze on|off, delay MS, drop_connections, state"
        ),
    }
}
