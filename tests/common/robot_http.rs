//! The HTTP calls the backend tests make of a started server, for the robot `ur10`.

use std::time::{Duration, Instant};

use serde_json::{Value, json};

use super::processes::Server;

pub async fn get(client: &reqwest::Client, url: &str) -> Value {
    client.get(url).send().await.unwrap().json().await.unwrap()
}

pub async fn post(client: &reqwest::Client, url: &str) -> (u16, Value) {
    let response = client.post(url).send().await.unwrap();
    (response.status().as_u16(), response.json().await.unwrap())
}

/// Polls `url` until `done` holds (or panics after `within`).
pub async fn wait_for(
    client: &reqwest::Client,
    url: &str,
    within: Duration,
    done: impl Fn(&Value) -> bool,
) -> Value {
    let deadline = Instant::now() + within;
    loop {
        let value = get(client, url).await;
        if done(&value) {
            return value;
        }
        assert!(Instant::now() < deadline, "timed out waiting at {url}; last: {value}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

/// Waits (up to 2 s) for the robot to be in fault; returns that state.
pub async fn fault_state(client: &reqwest::Client, server: &Server) -> Value {
    wait_for(client, &server.url("/v1/robots/ur10/state"), Duration::from_secs(2), |s| s["mode"] == "fault")
        .await
}

/// `POST clear_fault`: the status and the answer.
pub async fn clear_fault(client: &reqwest::Client, server: &Server) -> (u16, Value) {
    post(client, &server.url("/v1/robots/ur10/clear_fault")).await
}

pub fn target(position: [f64; 3], duration: f64) -> Value {
    json!({"target": {"position": position}, "duration": duration})
}
