//! A blocking client of CoppeliaSim's ZeroMQ remote API: one REQ socket, every receive bounded.
//!
//! The `zeromq` crate is async; the control loop is a plain OS thread, so the client owns a
//! small current-thread tokio runtime and blocks on each round trip. A REQ socket that timed out
//! cannot send again, so after any failure the socket is dropped and the next call starts a new
//! one with a new uuid and `zmqRemoteApi.require('sim')` (docs/protocols.md, CoppeliaSim §7).

use std::time::Duration;

use ciborium::Value;
use zeromq::{ReqSocket, Socket, SocketRecv, SocketSend, ZmqMessage};

use super::message::{END, EXECUTED, REPEAT, Reply, WAIT, decode_reply, encode_request};

/// Seconds of silence after which the server may forget this client (sent on the first message).
const CLIENT_TIMEOUT_S: u64 = 10;

/// What went wrong with a call.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ApiError {
    /// No reply in time.
    #[error("CoppeliaSim at {endpoint} did not answer `{func}` within {timeout_ms} ms")]
    Timeout {
        /// The endpoint.
        endpoint: String,
        /// The call.
        func: String,
        /// How long was waited.
        timeout_ms: u64,
    },
    /// The socket failed.
    #[error("the connection to CoppeliaSim at {endpoint} failed: {reason}")]
    Transport {
        /// The endpoint.
        endpoint: String,
        /// What failed.
        reason: String,
    },
    /// The server answered with an error.
    #[error("CoppeliaSim refused `{func}`: {message}")]
    Server {
        /// The call.
        func: String,
        /// Its error text (CoppeliaSim encodes newlines as `_=NL=_`).
        message: String,
    },
    /// The server speaks another protocol.
    #[error("CoppeliaSim at {endpoint} {reason}")]
    Protocol {
        /// The endpoint.
        endpoint: String,
        /// What was wrong.
        reason: String,
    },
}

/// A connected remote-API client.
pub struct RemoteApi {
    runtime: tokio::runtime::Runtime,
    endpoint: String,
    timeout: Duration,
    socket: Option<ReqSocket>,
    uuid: String,
    sent: u64,
}

impl std::fmt::Debug for RemoteApi {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RemoteApi")
            .field("endpoint", &self.endpoint)
            .field("uuid", &self.uuid)
            .field("open", &self.socket.is_some())
            .finish_non_exhaustive()
    }
}

impl RemoteApi {
    /// Connects to `tcp://HOST:PORT` and requires `sim`.
    pub fn connect(endpoint: &str, timeout: Duration) -> Result<Self, ApiError> {
        let runtime = tokio::runtime::Builder::new_current_thread().enable_all().build().map_err(|e| {
            ApiError::Transport { endpoint: endpoint.to_owned(), reason: format!("no runtime: {e}") }
        })?;
        let mut api = Self {
            runtime,
            endpoint: endpoint.to_owned(),
            timeout,
            socket: None,
            uuid: String::new(),
            sent: 0,
        };
        api.open()?;
        Ok(api)
    }

    /// The endpoint.
    pub fn endpoint(&self) -> &str {
        &self.endpoint
    }

    /// Opens a new socket under a new uuid and requires `sim`.
    pub fn open(&mut self) -> Result<(), ApiError> {
        self.socket = None;
        let mut socket = ReqSocket::new();
        let endpoint = self.endpoint.clone();
        let timeout = self.timeout.max(Duration::from_millis(500));
        let connected =
            self.runtime.block_on(async { tokio::time::timeout(timeout, socket.connect(&endpoint)).await });
        match connected {
            Ok(Ok(())) => {}
            Ok(Err(e)) => return Err(ApiError::Transport { endpoint, reason: e.to_string() }),
            Err(_) => {
                return Err(ApiError::Transport {
                    endpoint,
                    reason: format!(
                        "no ZeroMQ peer within {} ms (is CoppeliaSim running with its ZMQ remote API?)",
                        timeout.as_millis()
                    ),
                });
            }
        }
        self.socket = Some(socket);
        // The server keeps per-client state (a stepping level that holds the simulation)
        // under the old uuid: `_*end*_` under that uuid drops it before we start afresh.
        if self.sent > 0 {
            let _ = self.round_trip(END, &[]);
        }
        self.uuid = uuid::Uuid::new_v4().to_string();
        self.sent = 0;
        self.call("zmqRemoteApi.require", vec![Value::Text("sim".into())])?;
        Ok(())
    }

    fn round_trip(&mut self, func: &str, args: &[Value]) -> Result<Reply, ApiError> {
        let first = (self.sent == 0).then_some(CLIENT_TIMEOUT_S);
        let bytes = encode_request(func, args, &self.uuid, first);
        self.sent += 1;
        let Some(mut socket) = self.socket.take() else {
            return Err(ApiError::Transport {
                endpoint: self.endpoint.clone(),
                reason: "not connected".into(),
            });
        };
        let timeout = self.timeout;
        let outcome = self.runtime.block_on(async {
            tokio::time::timeout(timeout, async {
                socket.send(ZmqMessage::from(bytes)).await?;
                socket.recv().await
            })
            .await
        });
        let message = match outcome {
            Ok(Ok(message)) => message,
            // The socket is left in the middle of a request: it is dropped, not kept.
            Ok(Err(e)) => {
                return Err(ApiError::Transport { endpoint: self.endpoint.clone(), reason: e.to_string() });
            }
            Err(_) => {
                return Err(ApiError::Timeout {
                    endpoint: self.endpoint.clone(),
                    func: func.to_owned(),
                    timeout_ms: timeout.as_millis() as u64,
                });
            }
        };
        self.socket = Some(socket);
        let frame = message.get(0).map(|b| b.to_vec()).unwrap_or_default();
        decode_reply(&frame).map_err(|e| {
            self.socket = None;
            ApiError::Protocol {
                endpoint: self.endpoint.clone(),
                reason: format!("sent an unreadable reply: {e}"),
            }
        })
    }

    /// Calls `func`: answers waits and callbacks, resends on `_*repeat*_`, returns `ret`.
    /// The whole exchange, waits included, must end within the timeout.
    pub fn call(&mut self, func: &str, args: Vec<Value>) -> Result<Vec<Value>, ApiError> {
        let deadline = std::time::Instant::now() + self.timeout;
        let mut reply = self.round_trip(func, &args)?;
        loop {
            if std::time::Instant::now() > deadline {
                // The server is still mid-handshake for this uuid: start afresh next time.
                self.socket = None;
                return Err(ApiError::Timeout {
                    endpoint: self.endpoint.clone(),
                    func: func.to_owned(),
                    timeout_ms: self.timeout.as_millis() as u64,
                });
            }
            reply = match reply {
                Reply::Ret(values) => return Ok(values),
                Reply::Err(message) => {
                    return Err(ApiError::Server {
                        func: func.to_owned(),
                        message: message.replace("_=NL=_", "\n").replace("_=TB=_", "\t"),
                    });
                }
                Reply::Legacy(_) => {
                    self.socket = None;
                    return Err(ApiError::Protocol {
                        endpoint: self.endpoint.clone(),
                        reason: "speaks remote API protocol 1 (CoppeliaSim 4.5 or older); use CoppeliaSim 4.6 or later".into(),
                    });
                }
                Reply::Func { name, .. } if name == REPEAT => self.round_trip(func, &args)?,
                // A wait, or a callback this client never registered: nothing to run.
                Reply::Func { name, .. } => {
                    if name != WAIT {
                        tracing::debug!(callback = %name, "unexpected callback from CoppeliaSim");
                    }
                    self.round_trip(EXECUTED, &[])?
                }
            };
        }
    }

    /// Whether the socket is usable (no failure since it was opened).
    pub fn is_open(&self) -> bool {
        self.socket.is_some()
    }
}

impl Drop for RemoteApi {
    /// Says goodbye with `_*end*_`, as CoppeliaSim's C++ client does on shutdown: the server
    /// forgets this client and its stepping level at once, so the simulation runs on by itself
    /// instead of waiting for steps from a client that left until its `timeout`
    /// (docs/protocols.md, CoppeliaSim §2 and §7).
    fn drop(&mut self) {
        if self.socket.is_some() && self.sent > 0 {
            let _ = self.round_trip(END, &[]);
        }
    }
}
