//! The secondary interface (port 30002) as far as programs go: URScript text in, lines ending
//! with `\n`. A `def name():` … `end` block is a program and replaces the running one; a bare
//! `stopj(…)` or `halt` line stops it. Nothing is sent back (the real port's state messages
//! are optional for a client that only uploads, docs/protocols.md, RTDE §10).

use std::sync::Arc;

use tokio::io::{AsyncBufReadExt, BufReader};
use tokio::net::TcpListener;
use tokio_util::sync::CancellationToken;

use super::Emulator;

/// Serves script connections until `shutdown`.
pub async fn serve(listener: TcpListener, emulator: Arc<Emulator>, shutdown: CancellationToken) {
    super::accept_loop(listener, shutdown, move |stream, peer| {
        let emulator = emulator.clone();
        async move {
            let mut lines = BufReader::new(stream).lines();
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
        }
    })
    .await;
}
