//! A backend under test: `urmotion serve` on free ports driving it, the emulator behind it,
//! and the robot's full-rate state stream recorded from the start.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use serde_json::Value;
use tokio::sync::watch;

use crate::common::processes::{CoppeliaSimEmulator, Server, UrEmulator};
use crate::common::robot_http::on_sse;

/// The four backends every scenario runs on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Backend {
    /// The built-in simulated integrator.
    Sim,
    /// The UR controller emulator as a CB3 (125 Hz).
    UrCb3,
    /// The UR controller emulator as an e-Series (500 Hz).
    UrESeries,
    /// The CoppeliaSim emulator (ZeroMQ remote API, 50 ms steps, real time).
    CoppeliaSim,
}

impl Backend {
    pub const ALL: [Self; 4] = [Self::Sim, Self::UrCb3, Self::UrESeries, Self::CoppeliaSim];

    /// The column title.
    pub fn title(self) -> &'static str {
        match self {
            Self::Sim => "simulated arm",
            Self::UrCb3 => "UR emulator, CB3",
            Self::UrESeries => "UR emulator, e-Series",
            Self::CoppeliaSim => "CoppeliaSim emulator",
        }
    }

    /// A key for file names.
    pub fn key(self) -> &'static str {
        match self {
            Self::Sim => "sim",
            Self::UrCb3 => "ur-cb3",
            Self::UrESeries => "ur-e-series",
            Self::CoppeliaSim => "coppeliasim",
        }
    }

    pub fn is_ur(self) -> bool {
        matches!(self, Self::UrCb3 | Self::UrESeries)
    }
}

/// The peer process behind the service.
pub enum Peer {
    None,
    Ur(UrEmulator),
    CoppeliaSim(CoppeliaSimEmulator),
}

/// Every state sample and move event the stream delivered, in order, and a counter that wakes
/// waiters.
#[derive(Clone)]
pub struct Samples {
    states: Arc<Mutex<Vec<Value>>>,
    moves: Arc<Mutex<Vec<Value>>>,
    count: watch::Receiver<usize>,
}

impl Samples {
    /// Subscribes to the robot's SSE stream at the loop's full rate.
    async fn subscribe(client: &reqwest::Client, url: String) -> Self {
        let response = client.get(url).send().await.unwrap();
        assert_eq!(response.status(), 200);
        let (states, moves) = (Arc::new(Mutex::new(Vec::new())), Arc::new(Mutex::new(Vec::new())));
        let (tx, count) = watch::channel(0);
        let (s, m) = (states.clone(), moves.clone());
        tokio::spawn(on_sse(response, move |name, value| {
            let store = if name == "state" { &s } else { &m };
            store.lock().unwrap().push(value);
            tx.send_modify(|n| *n += 1);
            false
        }));
        Self { states, moves, count }
    }

    /// How many samples have arrived.
    pub fn len(&self) -> usize {
        self.states.lock().unwrap().len()
    }

    /// The samples from index `from` on.
    pub fn since(&self, from: usize) -> Vec<Value> {
        self.states.lock().unwrap()[from..].to_vec()
    }

    /// Waits for the first sample from index `from` on that satisfies `done`; its index and it.
    pub async fn first(
        &self,
        from: usize,
        within: Duration,
        done: impl Fn(&Value) -> bool,
    ) -> (usize, Value) {
        let mut count = self.count.clone();
        let wait = async {
            let mut next = from;
            loop {
                {
                    let all = self.states.lock().unwrap();
                    while next < all.len() {
                        if done(&all[next]) {
                            return (next, all[next].clone());
                        }
                        next += 1;
                    }
                }
                if count.changed().await.is_err() {
                    panic!("the state stream ended");
                }
            }
        };
        tokio::time::timeout(within, wait).await.unwrap_or_else(|_| {
            panic!("no such sample within {within:?}; last: {:?}", self.states.lock().unwrap().last())
        })
    }
}

/// One backend with the service in front of it.
pub struct Arm {
    pub backend: Backend,
    pub server: Server,
    pub peer: Peer,
    pub client: reqwest::Client,
    /// `GET /v1/robots`'s entry for the robot.
    pub info: Value,
    pub robot: String,
    pub samples: Samples,
}

impl Arm {
    pub async fn start(backend: Backend) -> Self {
        let peer = match backend {
            Backend::Sim => Peer::None,
            Backend::UrCb3 => Peer::Ur(UrEmulator::start(&[])),
            Backend::UrESeries => Peer::Ur(UrEmulator::start(&["--model", "ur10e"])),
            Backend::CoppeliaSim => Peer::CoppeliaSim(CoppeliaSimEmulator::start_on(0, &["--speed", "1"])),
        };
        let server = Self::serve(backend, &peer);
        let client = reqwest::Client::new();
        let robots: Value = client.get(server.url("/v1/robots")).send().await.unwrap().json().await.unwrap();
        let info = robots[0].clone();
        let robot = info["id"].as_str().unwrap().to_owned();
        let samples =
            Samples::subscribe(&client, server.url(&format!("/v1/robots/{robot}/events?rate=100000"))).await;
        Self { backend, server, peer, client, info, robot, samples }
    }

    fn serve(backend: Backend, peer: &Peer) -> Server {
        match (backend, peer) {
            (Backend::Sim, _) => Server::start(&[]),
            (Backend::UrCb3, Peer::Ur(ur)) => Server::start(&["--backend", &ur.backend()]),
            (Backend::UrESeries, Peer::Ur(ur)) => {
                Server::start(&["--backend", &ur.backend(), "--model", "ur10e"])
            }
            (Backend::CoppeliaSim, Peer::CoppeliaSim(sim)) => Server::start(&["--backend", &sim.backend("")]),
            _ => unreachable!("a backend and its peer"),
        }
    }

    /// A new service in front of the same peer (after one was killed).
    pub async fn restart_service(&mut self) {
        self.server = Self::serve(self.backend, &self.peer);
        let url = self.url("/events?rate=100000");
        self.samples = Samples::subscribe(&self.client, url).await;
    }

    /// The URL of a route under the robot.
    pub fn url(&self, path: &str) -> String {
        self.server.url(&format!("/v1/robots/{}{path}", self.robot))
    }

    pub fn ur(&self) -> &UrEmulator {
        match &self.peer {
            Peer::Ur(ur) => ur,
            _ => panic!("not a UR backend"),
        }
    }

    pub async fn get(&self, path: &str) -> Value {
        self.client.get(self.url(path)).send().await.unwrap().json().await.unwrap()
    }

    /// POSTs JSON under the robot: status and answer.
    pub async fn post(&self, path: &str, body: &Value) -> (u16, Value) {
        let response = self.client.post(self.url(path)).json(body).send().await.unwrap();
        (response.status().as_u16(), response.json().await.unwrap())
    }

    pub async fn put(&self, path: &str, body: &Value) -> (u16, Value) {
        let response = self.client.put(self.url(path)).json(body).send().await.unwrap();
        (response.status().as_u16(), response.json().await.unwrap())
    }

    /// The loop's period (s).
    pub fn dt(&self) -> f64 {
        1.0 / self.info["rate_hz"].as_f64().unwrap()
    }

    pub fn limits(&self, name: &str) -> Vec<f64> {
        self.info[name].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect()
    }

    pub fn tolerance(&self, name: &str) -> f64 {
        self.info["default_tolerance"][name].as_f64().unwrap()
    }

    /// Waits for the event of move `id` ending; its status.
    pub async fn ended(&self, id: &Value, within: Duration) -> Value {
        let mut count = self.samples.count.clone();
        let wait = async {
            loop {
                let ended = self
                    .samples
                    .moves
                    .lock()
                    .unwrap()
                    .iter()
                    .find(|m| m["id"] == *id && m["ended"] == true)
                    .cloned();
                if let Some(status) = ended {
                    return status;
                }
                count.changed().await.expect("the state stream ended");
            }
        };
        tokio::time::timeout(within, wait)
            .await
            .unwrap_or_else(|_| panic!("move {id} did not end within {within:?}"))
    }

    /// Waits until the active move has run `into` seconds of session time; the index of that
    /// sample.
    pub async fn under_way(&self, from: usize, into: f64) -> usize {
        let running = |s: &Value| s["mode"] == "moving" && s["current_move"]["phase"] == "running";
        let (i, start) = self.samples.first(from, Duration::from_secs(10), running).await;
        let t0 = start["time"].as_f64().unwrap();
        self.samples
            .first(i, Duration::from_secs(10), |s| running(s) && s["time"].as_f64().unwrap() >= t0 + into)
            .await
            .0
    }

    /// The samples of move `id` (from sample `from` on): the index of its first sample and of the
    /// first idle one after it. Keyed on the move, not on the order of the requests: a stream
    /// that lags (a loaded machine) may still be delivering the previous scenario's samples.
    pub async fn span(&self, from: usize, id: &Value) -> (usize, usize) {
        let (first, _) =
            self.samples.first(from, Duration::from_secs(15), |s| s["current_move"]["id"] == *id).await;
        let end = self.samples.first(first, Duration::from_secs(15), |s| s["mode"] == "idle").await.0;
        (first, end)
    }

    /// The first idle sample after the arm has moved (from sample `from` on): the end of a
    /// move or a stop.
    pub async fn idle(&self, from: usize) -> usize {
        let (moving, _) = self.samples.first(from, Duration::from_secs(15), |s| s["mode"] != "idle").await;
        self.samples.first(moving, Duration::from_secs(15), |s| s["mode"] == "idle").await.0
    }
}

/// The largest absolute value of a JSON number array.
pub fn largest(v: &Value) -> f64 {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap().abs()).fold(0.0, f64::max)
}

pub fn numbers(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}
