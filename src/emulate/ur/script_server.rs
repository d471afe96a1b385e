//! The secondary interface (port 30002): URScript text in, lines ending with `\n`. A
//! `def name():` … `end` block is a program and replaces the running one; a bare `stopj(…)` or
//! `halt` line stops it. Out, like the real port, a robot-state message at 10 Hz; the
//! emulator's holds the KinematicsInfo sub-package only (the arm's calibration,
//! docs/protocols.md, "Primary interface").
//!
//! The primary interface (30001) is the same, and also sends, as a controller does, a key
//! message for each program started and stopped (`PROGRAM_XXX_STARTED` / `_STOPPED` and the
//! program's name); the secondary interface sends no robot messages.

use std::sync::Arc;

use tokio::io::{AsyncBufReadExt, AsyncWriteExt, BufReader};
use tokio::net::TcpListener;
use tokio::sync::broadcast;
use tokio_util::sync::CancellationToken;

use super::Emulator;
use crate::backend::rtde::primary::{KinematicsInfo, ProgramEvent};

/// How often the robot state goes out (the real controller's 10 Hz).
const STATE_PERIOD: std::time::Duration = std::time::Duration::from_millis(100);

/// The calibration message of the emulated arm.
fn kinematics_info(emulator: &Emulator) -> Vec<u8> {
    let calibration = *emulator.controller().model().calibration();
    // 1: calibrated, the status a calibrated arm reports (UR's client library reads it as is).
    KinematicsInfo { checksum: calibration.checksum, dh: calibration.dh, calibration_status: 1 }.to_message()
}

/// The next program event, or never without a receiver.
async fn next_event(
    events: &mut Option<broadcast::Receiver<(u64, ProgramEvent)>>,
) -> Result<(u64, ProgramEvent), broadcast::error::RecvError> {
    match events {
        Some(events) => events.recv().await,
        None => std::future::pending().await,
    }
}

/// Serves script connections until `shutdown`; `announces` the programs started and stopped
/// (the primary interface).
pub async fn serve(
    listener: TcpListener,
    emulator: Arc<Emulator>,
    shutdown: CancellationToken,
    announces: bool,
) {
    super::accept_loop(listener, shutdown, move |stream, peer| {
        let emulator = emulator.clone();
        async move {
            let (reader, mut writer) = stream.into_split();
            let message = kinematics_info(&emulator);
            let mut events = announces.then(|| emulator.program_events.subscribe());
            // The state stream ends when the client goes (a program upload closes at once).
            let sender = tokio::spawn(async move {
                let mut every = tokio::time::interval(STATE_PERIOD);
                loop {
                    let bytes = tokio::select! {
                        _ = every.tick() => message.clone(),
                        event = next_event(&mut events) => match event {
                            Ok((micros, event)) => event.to_message(micros),
                            // A client that does not keep up misses some, as on a controller.
                            Err(broadcast::error::RecvError::Lagged(_)) => continue,
                            Err(broadcast::error::RecvError::Closed) => return,
                        },
                    };
                    if writer.write_all(&bytes).await.is_err() {
                        return;
                    }
                }
            });
            let mut lines = BufReader::new(reader).lines();
            let mut program: Option<String> = None;
            while let Ok(Some(line)) = lines.next_line().await {
                match &mut program {
                    Some(text) => {
                        text.push_str(&line);
                        text.push('\n');
                        // A top-level `end` closes the program.
                        if line.trim_end() == "end" {
                            let result = emulator.controller().load_program(text);
                            match result {
                                Ok(()) => tracing::info!(%peer, "program started"),
                                Err(reason) => tracing::warn!(%peer, reason, "program not started"),
                            }
                            program = None;
                        }
                    }
                    None if line.starts_with("def ") || line.starts_with("sec ") => {
                        program = Some(format!("{line}\n"));
                    }
                    None => {
                        let statement = line.trim();
                        if statement.starts_with("stopj") || statement == "halt" {
                            emulator.controller().stop_program("stopped by a script line");
                        } else if !statement.is_empty() {
                            tracing::info!(%peer, statement, "ignored script line");
                        }
                    }
                }
            }
            sender.abort();
        }
    })
    .await;
}
