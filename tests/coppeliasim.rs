//! `urmotion serve --backend coppeliasim://…` against `urmotion emulate coppeliasim`, both real
//! binaries: moves reach their targets, loop and simulation stay in lockstep, scenes without
//! the current names or without a robot, and the fault paths (stopped or paused from the
//! simulator's side, a stalled simulator, a killed one).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::time::{Duration, Instant};

use common::processes::{CoppeliaSimEmulator, Server, post_json};
use common::robot_http::{clear_fault, get, reconnected, target, under_way, wait_for, waiting_move};
use serde_json::Value;
use urmotion::backend::coppeliasim::SIMULATION_ADVANCING;
use urmotion::backend::coppeliasim::message::{as_f64, as_i64, field};
use urmotion::backend::coppeliasim::remote_api::RemoteApi;

/// One call to the emulator from a client of its own (its fault switches, its state).
async fn control(endpoint: &str, func: &'static str, args: Vec<ciborium::Value>) -> Vec<ciborium::Value> {
    let endpoint = endpoint.to_owned();
    tokio::task::spawn_blocking(move || {
        let mut api = RemoteApi::connect(&endpoint, Duration::from_secs(2)).unwrap();
        api.call(func, args).unwrap()
    })
    .await
    .unwrap()
}

async fn emulator_state(endpoint: &str) -> ciborium::Value {
    control(endpoint, "emulator.state", vec![]).await.remove(0)
}

fn serve(emulator: &CoppeliaSimEmulator, settings: &str) -> Server {
    Server::start(&["--backend", &emulator.backend(settings)])
}

#[tokio::test(flavor = "multi_thread")]
async fn a_move_reaches_its_target_with_loop_and_simulation_in_lockstep() {
    let emulator = CoppeliaSimEmulator::start_on(0, &["--speed", "0"]);
    let server = serve(&emulator, "");
    let client = reqwest::Client::new();
    let robots = get(&client, &server.url("/v1/robots")).await;
    assert_eq!(robots[0]["id"], "ur10");
    assert_eq!(robots[0]["backend"], "coppeliasim");
    assert_eq!(robots[0]["model"], "ur10-coppeliasim", "the seed's CoppeliaSim table");
    assert_eq!(robots[0]["rate_hz"], 20.0, "the simulation's 50 ms step");
    let done =
        post_json(&client, &server.url("/v1/robots/ur10/moves?wait=true"), &target([-0.5, -0.3, 0.6], 2.0))
            .await;
    assert_eq!(done["phase"], "succeeded", "{done}");
    let state = get(&client, &server.url("/v1/robots/ur10/state")).await;
    for (p, e) in state["pose"]["position"].as_array().unwrap().iter().zip([-0.5, -0.3, 0.6]) {
        assert!((p.as_f64().unwrap() - e).abs() < 3e-4, "{state}");
    }
    // The simulator's joints are where the service reads them (at rest, target = position).
    let sim = emulator_state(&emulator.endpoint).await;
    let joints = field(&sim, "joints").unwrap().as_array().unwrap().clone();
    for (i, q) in joints.iter().enumerate() {
        let ours = state["joints"]["position"][i].as_f64().unwrap();
        assert!((as_f64(q).unwrap() - ours).abs() < 1e-6, "joint {i}");
    }
    // Lockstep: every sample's simulation time is its tick times dt (one step per tick).
    let response = client.get(server.url("/v1/robots/ur10/events?rate=20")).send().await.unwrap();
    let mut stream = futures_util::StreamExt::boxed(response.bytes_stream());
    let mut text = String::new();
    while text.matches("event: state").count() < 60 {
        let chunk = futures_util::StreamExt::next(&mut stream).await.unwrap().unwrap();
        text.push_str(&String::from_utf8_lossy(&chunk));
    }
    let samples: Vec<Value> = text
        .split("\n\n")
        .filter(|b| b.contains("event: state"))
        .filter_map(|b| {
            b.lines().find_map(|l| l.strip_prefix("data:")).and_then(|d| serde_json::from_str(d.trim()).ok())
        })
        .collect();
    assert!(samples.len() >= 50);
    for s in &samples {
        let (tick, sim_time) = (s["tick"].as_f64().unwrap(), s["backend_time"].as_f64().unwrap());
        assert!((sim_time - tick * 0.05).abs() < 1e-9, "tick {tick} at simulation time {sim_time}");
    }
}

#[tokio::test(flavor = "multi_thread")]
async fn older_scene_names_are_found_and_a_scene_without_a_ur10_or_a_wrong_model_is_refused() {
    let legacy = CoppeliaSimEmulator::start_on(0, &["--speed", "0", "--scene", "ur10-legacy"]);
    let server = serve(&legacy, "");
    let client = reqwest::Client::new();
    let done =
        post_json(&client, &server.url("/v1/robots/ur10/moves?wait=true"), &target([-0.6, -0.2, 0.5], 1.0))
            .await;
    assert_eq!(done["phase"], "succeeded", "{done}");

    let empty = CoppeliaSimEmulator::start_on(0, &["--speed", "0", "--scene", "empty"]);
    let (status, stderr) = Server::try_start(&["--backend", &empty.backend("")]).err().unwrap();
    assert_eq!(status.code(), Some(2));
    assert!(stderr.contains("has no UR10") && stderr.contains("/UR10/joint"), "{stderr}");
    let (status, stderr) =
        Server::try_start(&["--backend", &legacy.backend(""), "--model", "ur10"]).err().unwrap();
    assert_eq!(status.code(), Some(2));
    assert!(stderr.contains("ur10-coppeliasim"), "{stderr}");
    let (_, stderr) = Server::try_start(&["--backend", &legacy.backend(""), "--rate", "125"]).err().unwrap();
    assert!(stderr.contains("simulation steps every 0.05 s"), "{stderr}");
}

#[tokio::test(flavor = "multi_thread")]
async fn a_simulation_stopped_or_paused_from_coppeliasim_faults_and_clearing_restarts_it() {
    let emulator = CoppeliaSimEmulator::start_on(0, &["--speed", "4"]);
    let server = serve(&emulator, "");
    let client = reqwest::Client::new();
    let running =
        post_json(&client, &server.url("/v1/robots/ur10/moves"), &target([-0.5, -0.3, 0.4], 6.0)).await;
    under_way(&client, &server, 0.4).await;
    control(&emulator.endpoint, "emulator.stopFromGui", vec![]).await;
    let failed = wait_for(
        &client,
        &server.url(&format!("/v1/robots/ur10/moves/{}", running["id"])),
        Duration::from_secs(5),
        |m| m["ended"] == true,
    )
    .await;
    assert_eq!(failed["phase"], "failed");
    assert!(failed["reason"].as_str().unwrap().contains("simulation is stopped"), "{failed}");
    let state = get(&client, &server.url("/v1/robots/ur10/state")).await;
    assert_eq!(state["mode"], "fault");
    let refused = client
        .post(server.url("/v1/robots/ur10/moves"))
        .json(&target([-0.6, -0.3, 0.5], 2.0))
        .send()
        .await
        .unwrap();
    assert_eq!(refused.status(), 503);
    let (status, state) = clear_fault(&client, &server).await;
    assert_eq!(status, 200, "{state}");
    assert_eq!(
        as_i64(field(&emulator_state(&emulator.endpoint).await, "state").unwrap()),
        Some(17),
        "running again"
    );

    control(&emulator.endpoint, "emulator.pauseFromGui", vec![]).await;
    let state = wait_for(&client, &server.url("/v1/robots/ur10/state"), Duration::from_secs(5), |s| {
        s["mode"] == "fault"
    })
    .await;
    assert!(state["fault"].as_str().unwrap().contains("paused"), "{state}");
    let (status, _) = clear_fault(&client, &server).await;
    assert_eq!(status, 200);

    // A stop through the remote API (another client) also resets every stepping level.
    control(&emulator.endpoint, "sim.stopSimulation", vec![]).await;
    wait_for(&client, &server.url("/v1/robots/ur10/state"), Duration::from_secs(5), |s| s["mode"] == "fault")
        .await;
    let (status, _) = clear_fault(&client, &server).await;
    assert_eq!(status, 200);
    let sim = emulator_state(&emulator.endpoint).await;
    assert_eq!(as_i64(field(&sim, "stepping_clients").unwrap()), Some(1), "the service steps again");
    let done =
        post_json(&client, &server.url("/v1/robots/ur10/moves?wait=true"), &target([-0.6, -0.3, 0.5], 1.0))
            .await;
    assert_eq!(done["phase"], "succeeded", "{done}");
}

#[tokio::test(flavor = "multi_thread")]
async fn a_stalled_simulator_is_a_timeout_and_a_killed_one_a_clean_fault() {
    let mut emulator = CoppeliaSimEmulator::start_on(0, &["--speed", "4"]);
    let port = emulator.port;
    let server = serve(&emulator, "timeout_ms=300");
    let client = reqwest::Client::new();
    control(&emulator.endpoint, "emulator.freeze", vec![ciborium::Value::Float(1000.0)]).await;
    let state = wait_for(&client, &server.url("/v1/robots/ur10/state"), Duration::from_secs(5), |s| {
        s["mode"] == "fault"
    })
    .await;
    assert!(state["fault"].as_str().unwrap().contains("did not answer within 300 ms"), "{state}");
    // The timed-out REQ socket is dropped; the loop reconnects with a new one once the
    // simulator answers again, and a clear resumes.
    reconnected(&client, &server, &state).await;
    let (status, state) = clear_fault(&client, &server).await;
    assert_eq!(status, 200, "{state}");

    let waiter = waiting_move(&client, &server, target([-0.5, -0.3, 0.4], 6.0), 0.4).await;
    emulator.kill();
    let failed = tokio::time::timeout(Duration::from_secs(5), waiter).await.unwrap().unwrap();
    assert_eq!(failed["phase"], "failed", "{failed}");
    assert!(failed["reason"].as_str().unwrap().starts_with("backend_fault"), "{failed}");
    assert_eq!(get(&client, &server.url("/v1/health")).await["status"], "ok");
    let (status, _) = clear_fault(&client, &server).await;
    assert_eq!(status, 409, "no simulator to clear against");

    let emulator = CoppeliaSimEmulator::start_on(port, &["--speed", "4"]);
    let deadline = Instant::now() + Duration::from_secs(5);
    loop {
        let (status, _) = clear_fault(&client, &server).await;
        if status == 200 {
            break;
        }
        assert!(Instant::now() < deadline, "the fault did not clear after the restart");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    let done =
        post_json(&client, &server.url("/v1/robots/ur10/moves?wait=true"), &target([-0.6, -0.3, 0.5], 1.0))
            .await;
    assert_eq!(done["phase"], "succeeded", "{done}");
    drop(emulator);
}

#[tokio::test(flavor = "multi_thread")]
async fn sigterm_mid_move_rests_the_arm_and_leaves_the_simulation_running_free() {
    let emulator = CoppeliaSimEmulator::start_on(0, &[]);
    let mut server = serve(&emulator, "");
    let client = reqwest::Client::new();
    let sse = client.get(server.url("/v1/robots/ur10/events?rate=20")).send().await.unwrap();
    let reader = tokio::spawn(common::robot_http::read_sse(sse, |_, _| false));
    let accepted =
        post_json(&client, &server.url("/v1/robots/ur10/moves"), &target([-0.4, -0.4, 0.3], 4.0)).await;
    under_way(&client, &server, 1.0).await;
    let status = tokio::task::spawn_blocking(move || server.terminate()).await.unwrap();
    assert_eq!(status.code(), Some(0));
    let events = tokio::time::timeout(Duration::from_secs(5), reader).await.unwrap().unwrap();
    let last_move = events.iter().rev().find(|(n, v)| n == "move" && v["id"] == accepted["id"]).unwrap();
    assert_eq!(last_move.1["phase"], "stopped", "{:?}", last_move.1);
    // The service said goodbye: no client holds the simulation at a step, so it runs on by
    // itself, and the joints sit at their last targets (the stop ramp ended at rest).
    let joints = |s: &ciborium::Value| -> Vec<f64> {
        field(s, "joints").unwrap().as_array().unwrap().iter().map(|q| as_f64(q).unwrap()).collect()
    };
    let before = emulator_state(&emulator.endpoint).await;
    assert_eq!(as_i64(field(&before, "stepping_clients").unwrap()), Some(0), "{before:?}");
    assert_ne!(as_i64(field(&before, "state").unwrap()).unwrap() & SIMULATION_ADVANCING, 0);
    tokio::time::sleep(Duration::from_millis(300)).await;
    let after = emulator_state(&emulator.endpoint).await;
    let (t0, t1) =
        (as_f64(field(&before, "time").unwrap()).unwrap(), as_f64(field(&after, "time").unwrap()).unwrap());
    assert!(t1 - t0 >= 0.1, "the simulation runs free: {t0} then {t1}");
    for (a, b) in joints(&before).iter().zip(joints(&after)) {
        assert!(
            (a - b).abs() < 1e-6,
            "the arm stays at rest: {:?} then {:?}",
            joints(&before),
            joints(&after)
        );
    }
}
