//! The real `urmotion serve` binary on a free port, talked to as clients do: HTTP, SSE,
//! WebSocket, several at once, a config file, SIGTERM mid-move, and the README's curl script.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use futures_util::StreamExt;
use serde_json::{Value, json};

struct Server {
    child: Child,
    base: String,
}

impl Server {
    /// Starts `urmotion serve` on port 0 and waits for its "listening" line.
    fn start(extra: &[&str]) -> Self {
        let mut child = Command::new(env!("CARGO_BIN_EXE_urmotion"))
            .args(["serve", "--http", "127.0.0.1:0"])
            .args(extra)
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap()).read_line(&mut line).unwrap();
        let base = line
            .trim()
            .strip_prefix("urmotion listening on ")
            .unwrap_or_else(|| panic!("unexpected first line {line:?}"))
            .to_owned();
        Self { child, base }
    }

    fn url(&self, path: &str) -> String {
        format!("{}{path}", self.base)
    }

    fn terminate(&mut self) -> std::process::ExitStatus {
        let pid = self.child.id().to_string();
        // bash's builtin kill: no procps needed.
        assert!(Command::new("bash").args(["-c", &format!("kill -TERM {pid}")]).status().unwrap().success());
        for _ in 0..200 {
            if let Some(status) = self.child.try_wait().unwrap() {
                return status;
            }
            std::thread::sleep(Duration::from_millis(25));
        }
        panic!("the server did not exit within 5 s of SIGTERM");
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Reads SSE events (`event`, parsed `data`) until `stop` says so or the stream ends.
async fn read_sse(
    response: reqwest::Response,
    mut stop: impl FnMut(&str, &Value) -> bool,
) -> Vec<(String, Value)> {
    let mut stream = response.bytes_stream();
    let mut buffer = String::new();
    let mut events = Vec::new();
    while let Some(chunk) = stream.next().await {
        buffer.push_str(&String::from_utf8_lossy(&chunk.unwrap()));
        while let Some(end) = buffer.find("\n\n") {
            let block: String = buffer.drain(..end + 2).collect();
            let mut name = String::from("message");
            let mut data = String::new();
            for line in block.lines() {
                if let Some(v) = line.strip_prefix("event:") {
                    name = v.trim().to_owned();
                } else if let Some(v) = line.strip_prefix("data:") {
                    data.push_str(v.trim());
                }
            }
            if data.is_empty() {
                continue;
            }
            let value: Value = serde_json::from_str(&data).unwrap();
            let done = stop(&name, &value);
            events.push((name, value));
            if done {
                return events;
            }
        }
    }
    events
}

#[tokio::test]
async fn sse_shows_the_arm_going_there_and_the_move_succeeding() {
    let server = Server::start(&["--time-scale", "4"]);
    let client = reqwest::Client::new();
    let sse = client.get(server.url("/v1/robots/ur10/events?rate=50")).send().await.unwrap();
    assert_eq!(sse.headers()["content-type"], "text/event-stream");
    let reader = tokio::spawn(read_sse(sse, |name, v| name == "move" && v["ended"] == true));
    tokio::time::sleep(Duration::from_millis(100)).await;
    let accepted: Value = client
        .post(server.url("/v1/robots/ur10/moves"))
        .json(&json!({"target": {"position": [-0.5, -0.3, 0.6]}, "duration": 2.0}))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let events = tokio::time::timeout(Duration::from_secs(20), reader).await.unwrap().unwrap();
    let phases: Vec<&str> = events
        .iter()
        .filter(|(n, v)| n == "move" && v["id"] == accepted["id"])
        .map(|(_, v)| v["phase"].as_str().unwrap())
        .collect();
    assert_eq!(phases, ["accepted", "running", "settling", "succeeded"]);
    let states: Vec<&Value> = events.iter().filter(|(n, _)| n == "state").map(|(_, v)| v).collect();
    let moving: Vec<&&Value> = states.iter().filter(|s| s["mode"] == "moving").collect();
    assert!(moving.len() > 20, "{} moving samples", moving.len());
    // Decimated to 50 Hz of session time.
    let times: Vec<f64> = moving.iter().map(|s| s["time"].as_f64().unwrap()).collect();
    assert!(times.windows(2).all(|w| w[1] - w[0] >= 0.0199), "{times:?}");
    // The arm goes there: x from -0.688 to -0.5, desired pose given while moving.
    let xs: Vec<f64> = moving.iter().map(|s| s["pose"]["position"][0].as_f64().unwrap()).collect();
    assert!(xs.first().unwrap() < &-0.65 && xs.last().unwrap() > &-0.52, "{xs:?}");
    assert!(
        moving
            .iter()
            .all(|s| s["desired"]["position"].is_array() && s["current_move"]["id"] == accepted["id"])
    );
    let (_, last) = events.last().unwrap();
    assert!(last["final_position_error"].as_f64().unwrap() <= 2e-4);
}

#[tokio::test]
async fn websocket_streams_samples_and_lifecycle() {
    let server = Server::start(&["--time-scale", "4"]);
    let ws_url = server.url("/v1/robots/ur10/ws?rate=20").replacen("http://", "ws://", 1);
    let (mut socket, _) = tokio_tungstenite::connect_async(ws_url).await.unwrap();
    let client = reqwest::Client::new();
    let body = json!({"joints": [0.3, -1.2, 1.3, -1.7, -1.5, 0.4], "duration": 1.5});
    let post =
        tokio::spawn(client.post(server.url("/v1/robots/ur10/joint_moves?wait=true")).json(&body).send());
    let mut kinds = Vec::new();
    let mut last_phase = String::new();
    while let Some(message) = tokio::time::timeout(Duration::from_secs(20), socket.next()).await.unwrap() {
        let text = message.unwrap().into_text().unwrap();
        let item: Value = serde_json::from_str(&text).unwrap();
        let kind = item["type"].as_str().unwrap().to_owned();
        if kind == "move" {
            last_phase = item["data"]["phase"].as_str().unwrap().to_owned();
        }
        if kind == "state" {
            assert_eq!(item["data"]["joints"]["position"].as_array().unwrap().len(), 6);
        }
        kinds.push(kind);
        if last_phase == "succeeded" {
            break;
        }
    }
    assert_eq!(last_phase, "succeeded");
    assert!(kinds.iter().filter(|k| *k == "state").count() > 5);
    let ended: Value = post.await.unwrap().unwrap().json().await.unwrap();
    assert_eq!(ended["phase"], "succeeded");
}

#[tokio::test]
async fn several_clients_at_once() {
    let server = Server::start(&["--time-scale", "4"]);
    let client = reqwest::Client::new();
    // Four watchers, then eight clients submitting at the same instant: exactly one wins.
    let mut watchers = Vec::new();
    for _ in 0..4 {
        let sse = client.get(server.url("/v1/robots/ur10/events?rate=10")).send().await.unwrap();
        watchers.push(tokio::spawn(read_sse(sse, |name, v| name == "move" && v["ended"] == true)));
    }
    let submissions = (0..8).map(|k| {
        let client = client.clone();
        let url = server.url("/v1/robots/ur10/moves");
        let body = json!({"target": {"position": [-0.55 - 0.01 * k as f64, -0.3, 0.6]}, "duration": 1.5});
        tokio::spawn(async move { client.post(url).json(&body).send().await.unwrap().status().as_u16() })
    });
    let mut statuses = Vec::new();
    for s in submissions {
        statuses.push(s.await.unwrap());
    }
    statuses.sort_unstable();
    assert_eq!(statuses, [202, 409, 409, 409, 409, 409, 409, 409]);
    // Readers of state meanwhile all get answers.
    let reads = (0..16).map(|_| {
        let client = client.clone();
        let url = server.url("/v1/robots/ur10/state");
        tokio::spawn(async move { client.get(url).send().await.unwrap().status().as_u16() })
    });
    for r in reads {
        assert_eq!(r.await.unwrap(), 200);
    }
    for w in watchers {
        let events = tokio::time::timeout(Duration::from_secs(20), w).await.unwrap().unwrap();
        let (_, last) = events.last().unwrap();
        assert_eq!(last["phase"], "succeeded", "every watcher sees the same move end");
    }
    let metrics = client.get(server.url("/metrics")).send().await.unwrap().text().await.unwrap();
    assert!(metrics.contains("urmotion_moves_total{robot=\"ur10\",outcome=\"succeeded\"} 1"), "{metrics}");
}

#[tokio::test]
async fn sigterm_mid_move_stops_the_arm_closes_streams_and_exits_zero() {
    let mut server = Server::start(&["--time-scale", "2"]);
    let client = reqwest::Client::new();
    let sse = client.get(server.url("/v1/robots/ur10/events?rate=20")).send().await.unwrap();
    let reader = tokio::spawn(read_sse(sse, |_, _| false));
    let accepted: Value = client
        .post(server.url("/v1/robots/ur10/moves"))
        .json(&json!({"target": {"position": [-0.5, -0.3, 0.6]}, "duration": 6.0}))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    tokio::time::sleep(Duration::from_millis(500)).await;
    let status = tokio::task::spawn_blocking(move || server.terminate()).await.unwrap();
    assert_eq!(status.code(), Some(0));
    // The stream ended (the reader returned), and its last word on the move was `stopped`.
    let events = tokio::time::timeout(Duration::from_secs(5), reader).await.unwrap().unwrap();
    let last_move = events.iter().rev().find(|(n, v)| n == "move" && v["id"] == accepted["id"]).unwrap();
    assert_eq!(last_move.1["phase"], "stopped", "{:?}", last_move.1);
    let last_state = events.iter().rev().find(|(n, _)| n == "state").unwrap();
    assert!(
        last_state.1["joints"]["commanded_velocity"].as_array().unwrap().iter().all(|v| v
            .as_f64()
            .unwrap()
            .abs()
            < 0.05)
    );
}

#[tokio::test]
async fn a_config_file_serves_several_robots() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("robots.toml");
    std::fs::write(&path, "[[robot]]\nid = \"left\"\nmodel = \"ur10\"\n\n[[robot]]\nid = \"right\"\nmodel = \"ur5e\"\nrate = 250\n").unwrap();
    let server = Server::start(&["--config", path.to_str().unwrap(), "--time-scale", "4"]);
    let client = reqwest::Client::new();
    let robots: Value = client.get(server.url("/v1/robots")).send().await.unwrap().json().await.unwrap();
    let ids: Vec<&str> = robots.as_array().unwrap().iter().map(|r| r["id"].as_str().unwrap()).collect();
    assert_eq!(ids, ["left", "right"]);
    assert_eq!(robots[1]["model"], "ur5e");
    assert_eq!(robots[1]["rate_hz"], 250.0);
    let before: Value =
        client.get(server.url("/v1/robots/right/state")).send().await.unwrap().json().await.unwrap();
    let moved: Value = client
        .post(server.url("/v1/robots/left/joint_moves?wait=true"))
        .json(&json!({"joints": [0.2, -1.4, 1.4, -1.6, -1.6, 0.1], "duration": 1.0}))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(moved["phase"], "succeeded");
    let after: Value =
        client.get(server.url("/v1/robots/right/state")).send().await.unwrap().json().await.unwrap();
    assert_eq!(before["joints"]["position"], after["joints"]["position"], "the other robot did not move");
}

#[test]
fn bad_startup_options_exit_two_and_say_why() {
    let run = |args: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_urmotion")).arg("serve").args(args).output().unwrap();
        (out.status.code(), String::from_utf8(out.stderr).unwrap())
    };
    let (code, err) = run(&["--backend", "rtde://192.0.2.1", "--http", "127.0.0.1:0"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("not implemented"), "{err}");
    let (code, err) = run(&["--http", "not-an-address"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("HOST:PORT"), "{err}");
    let (code, err) = run(&["--model", "ur11", "--http", "127.0.0.1:0"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("ur10e"), "{err}");
}

#[test]
fn the_readme_curl_examples_run_against_a_server() {
    let server = Server::start(&["--time-scale", "4"]);
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/curl-examples.sh");
    let out = Command::new("bash").arg(script).arg(&server.base).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "curl examples failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("\"phase\":\"succeeded\""), "{stdout}");
    assert!(stdout.contains("application/problem+json"), "{stdout}");
}
