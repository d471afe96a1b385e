//! Live streams: Server-Sent Events at `events`, WebSocket at `ws`.
//!
//! Both are fed by one producer task per client on a bounded channel (tonic's routeguide
//! pattern): it merges the session's sample broadcast, decimated to the requested rate, with
//! every lifecycle event, and ends when the client leaves (the send fails) or the server shuts
//! down. A slow client makes the producer wait; the broadcast then skips samples for it and the
//! client gets a `lagged` item saying how many. The control loop never waits.

use std::convert::Infallible;
use std::time::Duration;

use axum::extract::State;
use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use futures_util::Stream;
use serde::Serialize;
use tokio::sync::broadcast::error::RecvError;
use tokio::sync::mpsc;
use tokio_stream::StreamExt;
use tokio_stream::wrappers::ReceiverStream;
use tokio_util::sync::CancellationToken;

use super::AppState;
use super::error::{AppError, Problem};
use super::extract::{ApiPath, ApiQuery};
use super::wire::{MoveView, RateQuery, StateView};
use crate::metrics::RobotLabel;
use crate::session::Session;

/// Default sample rate of a stream (Hz).
pub const DEFAULT_RATE: f64 = 25.0;
/// Items a client may have in flight before its producer waits.
const CLIENT_BUFFER: usize = 64;

/// One item of a stream.
#[derive(Debug, Clone, Serialize)]
#[serde(tag = "type", content = "data", rename_all = "snake_case")]
pub enum StreamItem {
    /// A state sample.
    State(Box<StateView>),
    /// A lifecycle event.
    Move(Box<MoveView>),
    /// Samples skipped because the client fell behind.
    Lagged {
        /// How many.
        skipped: u64,
    },
}

impl StreamItem {
    fn name(&self) -> &'static str {
        match self {
            Self::State(_) => "state",
            Self::Move(_) => "move",
            Self::Lagged { .. } => "lagged",
        }
    }
}

pub(crate) fn checked_rate(query: &RateQuery, session: &Session) -> Result<f64, AppError> {
    let rate = query.rate.unwrap_or(DEFAULT_RATE);
    if !(rate.is_finite() && rate > 0.0) {
        return Err(crate::session::SessionError::invalid(
            "rate",
            format!("must be a number of samples per second above 0, got {rate}"),
        )
        .into());
    }
    Ok(rate.min(session.info().rate_hz))
}

/// The client's address, when the server was started with it (not for in-process calls).
#[derive(Debug, Clone, Copy)]
pub struct Peer(pub Option<std::net::IpAddr>);

impl<S: Send + Sync> axum::extract::FromRequestParts<S> for Peer {
    type Rejection = std::convert::Infallible;

    async fn from_request_parts(
        parts: &mut axum::http::request::Parts,
        _: &S,
    ) -> Result<Self, Self::Rejection> {
        let info = parts.extensions.get::<axum::extract::ConnectInfo<std::net::SocketAddr>>();
        Ok(Self(info.map(|c| c.0.ip())))
    }
}

/// Starts the producer of one client's stream.
pub(crate) fn spawn_producer(
    state: &AppState,
    robot: String,
    session: Session,
    rate: f64,
    permit: super::StreamPermit,
) -> mpsc::Receiver<StreamItem> {
    let (tx, rx) = mpsc::channel(CLIENT_BUFFER);
    let shutdown: CancellationToken = state.shutdown().clone();
    let gauge = state.metrics().subscribers.get_or_create(&RobotLabel { robot: robot.clone() }).clone();
    let mut samples = session.subscribe_samples();
    let mut events = session.subscribe_events();
    tokio::spawn(async move {
        // Held for the stream's life: the client's count goes down when it ends.
        let _permit = permit;
        gauge.inc();
        let min_interval = 1.0 / rate;
        let first = session.state();
        let mut last_sent = first.time;
        let mut open = tx.send(StreamItem::State(Box::new(StateView::new(&robot, &first)))).await.is_ok();
        while open {
            let item = tokio::select! {
                _ = shutdown.cancelled() => {
                    // The arms are at rest by now: pass on the lifecycle events still queued
                    // (the moves ending `stopped`) and the final state, then end the stream.
                    while let Ok(e) = events.try_recv() {
                        if tx.send(StreamItem::Move(Box::new(MoveView::new(&robot, &e.status)))).await.is_err() {
                            break;
                        }
                    }
                    let _ = tx.send(StreamItem::State(Box::new(StateView::new(&robot, &session.state())))).await;
                    break;
                }
                _ = tx.closed() => break,
                sample = samples.recv() => match sample {
                    // Session time, so a faster-than-real-time session streams alike.
                    Ok(s) if s.time - last_sent >= min_interval * 0.999 => {
                        last_sent = s.time;
                        StreamItem::State(Box::new(StateView::new(&robot, &s)))
                    }
                    Ok(_) => continue,
                    Err(RecvError::Lagged(skipped)) => StreamItem::Lagged { skipped },
                    Err(RecvError::Closed) => break,
                },
                event = events.recv() => match event {
                    Ok(e) => StreamItem::Move(Box::new(MoveView::new(&robot, &e.status))),
                    Err(RecvError::Lagged(skipped)) => StreamItem::Lagged { skipped },
                    Err(RecvError::Closed) => break,
                },
            };
            open = tx.send(item).await.is_ok();
        }
        gauge.dec();
    });
    rx
}

/// Server-Sent Events: `state` samples at `?rate=HZ` (default 25), every `move` lifecycle
/// event, and `lagged` when the client fell behind.
#[utoipa::path(get, path = "/v1/robots/{id}/events", tag = "streams",
    params(("id" = String, Path, description = "Robot id"), RateQuery),
    responses(
        (status = 200, description = "An event stream: `event: state|move|lagged`, `data:` JSON", content_type = "text/event-stream", body = String),
        (status = 404, description = "No such robot", body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn events(
    State(state): State<AppState>,
    peer: Peer,
    ApiPath(id): ApiPath<String>,
    ApiQuery(query): ApiQuery<RateQuery>,
) -> Result<Sse<impl Stream<Item = Result<Event, Infallible>>>, AppError> {
    let session = state.robot(&id)?;
    let rate = checked_rate(&query, &session)?;
    let permit = state.stream_permit(peer.0)?;
    let items = ReceiverStream::new(spawn_producer(&state, id, session, rate, permit));
    let stream = items.map(|item| {
        let event = Event::default().event(item.name());
        Ok(match &item {
            StreamItem::State(s) => event.json_data(s),
            StreamItem::Move(m) => event.json_data(m),
            StreamItem::Lagged { skipped } => event.json_data(serde_json::json!({ "skipped": skipped })),
        }
        .unwrap_or_else(|_| Event::default().event("error")))
    });
    Ok(Sse::new(stream).keep_alive(KeepAlive::new().interval(Duration::from_secs(10))))
}

/// WebSocket: the same items as `events`, as JSON text messages `{"type": "state"|"move"|"lagged", "data": …}`.
#[utoipa::path(get, path = "/v1/robots/{id}/ws", tag = "streams",
    params(("id" = String, Path, description = "Robot id"), RateQuery),
    responses(
        (status = 101, description = "Switching to WebSocket"),
        (status = 400, description = "Not a WebSocket handshake (`Connection: upgrade`, `Upgrade: websocket`, `Sec-WebSocket-Version: 13`, `Sec-WebSocket-Key`)", body = Problem, content_type = "application/problem+json"),
        (status = 404, description = "No such robot", body = Problem, content_type = "application/problem+json"),
        (status = 426, description = "The connection cannot be upgraded (HTTP/2 without extended CONNECT)", body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn ws(
    State(state): State<AppState>,
    peer: Peer,
    ApiPath(id): ApiPath<String>,
    ApiQuery(query): ApiQuery<RateQuery>,
    upgrade: Result<WebSocketUpgrade, axum::extract::ws::rejection::WebSocketUpgradeRejection>,
) -> Result<Response, AppError> {
    let session = state.robot(&id)?;
    // A problem document like every other refusal, not the framework's plain text.
    let upgrade = upgrade.map_err(|e| AppError::BadRequest {
        detail: format!("{}; connect with a WebSocket client (ws://…/v1/robots/{id}/ws)", e.body_text()),
        field: None,
        status: e.status(),
    })?;
    let rate = checked_rate(&query, &session)?;
    let permit = state.stream_permit(peer.0)?;
    Ok(upgrade
        .on_upgrade(move |socket| forward(socket, spawn_producer(&state, id, session, rate, permit)))
        .into_response())
}

async fn forward(mut socket: WebSocket, mut items: mpsc::Receiver<StreamItem>) {
    loop {
        tokio::select! {
            item = items.recv() => {
                let Some(item) = item else { break };
                let Ok(text) = serde_json::to_string(&item) else { continue };
                if socket.send(Message::Text(text.into())).await.is_err() {
                    break;
                }
            }
            incoming = socket.recv() => match incoming {
                // The stream is one-way; a close or an error from the client ends it.
                Some(Ok(Message::Close(_))) | None | Some(Err(_)) => break,
                Some(Ok(_)) => {}
            },
        }
    }
    let _ = socket.send(Message::Close(None)).await;
}
