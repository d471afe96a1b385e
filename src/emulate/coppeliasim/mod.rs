//! `urmotion emulate coppeliasim`: a CoppeliaSim ZeroMQ remote-API server (protocol 2) with
//! a UR10 scene.
//!
//! - [`scene`] — the objects and `sim.getObject`'s path rules.
//! - [`simulation`] — clock, joints, stepping, and every call's reply (pure).
//!
//! One REP socket answers every request, undecodable ones included (a REQ peer hangs
//! otherwise); a ticker advances a running simulation that no client steps.

pub mod scene;
pub mod simulation;

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use tokio_util::sync::CancellationToken;
use zeromq::{RepSocket, Socket, SocketRecv, SocketSend, ZmqMessage};

use self::scene::{Scene, SceneKind};
use self::simulation::{Simulation, SimulationConfig};
use crate::backend::coppeliasim::message::{Reply, VERSION_MISMATCH, decode_request, encode_reply};
use crate::model::RobotModel;

/// How the emulator is set up.
#[derive(Debug, Clone)]
pub struct EmulatorConfig {
    /// `HOST:PORT` to bind (port 0 picks a free one).
    pub listen: String,
    /// Which scene.
    pub scene: SceneKind,
    /// The simulator's settings.
    pub simulation: SimulationConfig,
}

/// Binds, then serves until `shutdown`; `ready` hears the bound endpoint.
pub async fn run(
    config: EmulatorConfig,
    shutdown: CancellationToken,
    ready: impl FnOnce(&str),
) -> Result<(), String> {
    let mut socket = RepSocket::new();
    let endpoint = socket
        .bind(&format!("tcp://{}", config.listen))
        .await
        .map_err(|e| format!("cannot listen on {}: {e}", config.listen))?;
    ready(&endpoint.to_string());
    let model = RobotModel::named(crate::backend::coppeliasim::MODEL).map_err(|e| e.to_string())?;
    let simulation =
        Arc::new(Mutex::new(Simulation::new(Scene::new(config.scene), model, config.simulation.clone())));

    let ticker = {
        let simulation = simulation.clone();
        let shutdown = shutdown.clone();
        tokio::spawn(async move {
            let mut interval = tokio::time::interval(Duration::from_millis(1));
            interval.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
            loop {
                tokio::select! {
                    () = shutdown.cancelled() => return,
                    _ = interval.tick() => {
                        simulation.lock().unwrap_or_else(|p| p.into_inner()).free_run(Instant::now());
                    }
                }
            }
        })
    };
    loop {
        let message = tokio::select! {
            () = shutdown.cancelled() => break,
            message = socket.recv() => message,
        };
        let message = match message {
            Ok(message) => message,
            Err(e) => {
                tracing::debug!(error = %e, "receive failed");
                continue;
            }
        };
        let bytes = message.get(0).map(|b| b.to_vec()).unwrap_or_default();
        let (reply, frozen_until) = {
            let mut sim = simulation.lock().unwrap_or_else(|p| p.into_inner());
            let reply = match decode_request(&bytes) {
                Err(e) => Reply::Err(format!("could not decode the request: {e}")),
                Ok(request) => match (request.uuid, request.func) {
                    (None, _) => Reply::Legacy(VERSION_MISMATCH.into()),
                    (Some(_), None) => Reply::Err("the request has no `func` (`eval` is not served)".into()),
                    (Some(uuid), Some(func)) => {
                        sim.handle(&uuid, request.timeout, &func, &request.args, Instant::now())
                    }
                },
            };
            (reply, sim.frozen_until())
        };
        // The `emulator.freeze` switch: the answer comes late, as from a stalled simulator.
        if let Some(until) = frozen_until.filter(|u| *u > Instant::now()) {
            tokio::select! {
                () = shutdown.cancelled() => break,
                () = tokio::time::sleep_until(until.into()) => {}
            }
        }
        if let Err(e) = socket.send(ZmqMessage::from(encode_reply(&reply))).await {
            tracing::debug!(error = %e, "reply not sent (the client left)");
        }
    }
    ticker.abort();
    Ok(())
}
