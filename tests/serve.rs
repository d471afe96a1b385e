//! The real `urmotion serve` binary on a free port, talked to as clients do: HTTP, SSE,
//! WebSocket, several at once, a config file, SIGTERM mid-move, and the README's curl script.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::process::Command;
use std::time::Duration;

use common::processes::{Server, post_json};
use common::robot_http::{read_sse, under_way, wait_for};

use futures_util::StreamExt;
use serde_json::{Value, json};

#[tokio::test]
async fn sse_shows_the_arm_going_there_and_the_move_succeeding() {
    let server = Server::start(&["--time-scale", "4"]);
    let client = reqwest::Client::new();
    let sse = client.get(server.url("/v1/robots/ur10/events?rate=50")).send().await.unwrap();
    assert_eq!(sse.headers()["content-type"], "text/event-stream");
    // The stream subscribed before its headers came back: no event of the move is missed.
    let reader = tokio::spawn(read_sse(sse, |name, v| name == "move" && v["ended"] == true));
    let accepted: Value = post_json(
        &client,
        &server.url("/v1/robots/ur10/moves"),
        &json!({"target": {"position": [-0.5, -0.3, 0.6]}, "duration": 2.0}),
    )
    .await;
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
async fn a_client_that_does_not_read_is_told_what_it_missed() {
    // 125 Hz at 50x real time: 6250 samples a second into a stream nobody reads.
    let server = Server::start(&["--time-scale", "50"]);
    let client = reqwest::Client::new();
    let sse = client.get(server.url("/v1/robots/ur10/events?rate=125")).send().await.unwrap();
    // The loop and the server go on meanwhile, far past the stream's buffers.
    wait_for(&client, &server.url("/v1/robots/ur10/state"), Duration::from_secs(20), |s| {
        s["tick"].as_u64().unwrap() > 10_000
    })
    .await;
    let events = tokio::time::timeout(Duration::from_secs(30), read_sse(sse, |name, _| name == "lagged"))
        .await
        .unwrap();
    let (name, lag) = events.last().unwrap();
    assert_eq!(name, "lagged");
    assert!(lag["skipped"].as_u64().unwrap() > 0, "{lag}");
}

#[tokio::test]
async fn sigterm_mid_move_stops_the_arm_closes_streams_and_exits_zero() {
    let mut server = Server::start(&["--time-scale", "2"]);
    let client = reqwest::Client::new();
    let sse = client.get(server.url("/v1/robots/ur10/events?rate=20")).send().await.unwrap();
    let reader = tokio::spawn(read_sse(sse, |_, _| false));
    let accepted: Value = post_json(
        &client,
        &server.url("/v1/robots/ur10/moves"),
        &json!({"target": {"position": [-0.5, -0.3, 0.6]}, "duration": 6.0}),
    )
    .await;
    under_way(&client, &server, 0.5).await;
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
    let moved: Value = post_json(
        &client,
        &server.url("/v1/robots/left/joint_moves?wait=true"),
        &json!({"joints": [0.2, -1.4, 1.4, -1.6, -1.6, 0.1], "duration": 1.0}),
    )
    .await;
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
    assert!(err.contains("cannot connect to RTDE at 192.0.2.1:30004"), "{err}");
    let (code, err) =
        run(&["--backend", "coppeliasim://127.0.0.1:1?timeout_ms=200", "--http", "127.0.0.1:0"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("no ZeroMQ peer"), "{err}");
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

mod grpc {
    use super::*;
    use urmotion::api::grpc::pb;
    use urmotion::api::grpc::pb::motion_client::MotionClient;

    async fn client(server: &Server) -> MotionClient<tonic::transport::Channel> {
        MotionClient::connect(format!("http://{}", server.grpc)).await.unwrap()
    }

    fn pose_target(position: [f64; 3]) -> Option<pb::PoseInput> {
        Some(pb::PoseInput { position: position.to_vec(), ..Default::default() })
    }

    #[tokio::test]
    async fn a_grpc_move_streams_to_its_end_and_shows_on_the_http_stream() {
        let server = Server::start(&["--time-scale", "4"]);
        let http = reqwest::Client::new();
        let sse = http.get(server.url("/v1/robots/ur10/events?rate=10")).send().await.unwrap();
        let watcher = tokio::spawn(read_sse(sse, |name, v| name == "move" && v["ended"] == true));
        let mut motion = client(&server).await;
        let request = pb::MoveRequest {
            robot_id: "ur10".into(),
            target: pose_target([-0.5, -0.3, 0.6]),
            duration: Some(2.0),
            rate: Some(20.0),
            ..Default::default()
        };
        let mut stream = motion.r#move(request).await.unwrap().into_inner();
        let mut kinds = Vec::new();
        let mut ended = None;
        while let Some(item) = stream.next().await {
            match item.unwrap().kind.unwrap() {
                pb::move_feedback::Kind::Accepted(m) => kinds.push(format!("accepted {}", m.id)),
                pb::move_feedback::Kind::Progress(p) => {
                    assert_eq!(p.joints.len(), 6);
                    assert!(["running", "settling"].contains(&p.phase.as_str()));
                    kinds.push("progress".into());
                }
                pb::move_feedback::Kind::Ended(m) => ended = Some(m),
                pb::move_feedback::Kind::Prediction(_) => panic!("not a dry run"),
            }
        }
        let ended = ended.expect("the stream ends with the outcome");
        assert_eq!(ended.phase, "succeeded");
        assert!(ended.final_position_error.unwrap() <= 2e-4);
        assert!(kinds[0].starts_with("accepted"));
        assert!(kinds.iter().filter(|k| *k == "progress").count() > 10);
        let events = tokio::time::timeout(Duration::from_secs(10), watcher).await.unwrap().unwrap();
        let (_, last) = events.last().unwrap();
        assert_eq!(last["id"], ended.id, "the HTTP stream saw the gRPC move");
        assert_eq!(last["phase"], "succeeded");
        // And the reverse: a move started over HTTP shows on gRPC StreamState.
        let mut states = motion
            .stream_state(pb::StreamStateRequest { robot_id: "ur10".into(), rate: Some(20.0) })
            .await
            .unwrap()
            .into_inner();
        let body = json!({"target": {"position": [-0.6, -0.3, 0.6]}, "duration": 1.0});
        let accepted: Value = http
            .post(server.url("/v1/robots/ur10/moves"))
            .json(&body)
            .send()
            .await
            .unwrap()
            .json()
            .await
            .unwrap();
        let mut saw = false;
        while let Some(s) = tokio::time::timeout(Duration::from_secs(10), states.next()).await.unwrap() {
            let s = s.unwrap();
            if s.current_move.as_ref().is_some_and(|m| accepted["id"] == m.id) {
                saw = true;
                break;
            }
        }
        assert!(saw, "gRPC StreamState shows the HTTP move");
    }

    #[tokio::test]
    async fn errors_map_to_status_codes_with_the_same_detail() {
        let server = Server::start(&["--time-scale", "4"]);
        let mut motion = client(&server).await;
        let status = motion.get_state(pb::GetStateRequest { robot_id: "ur9".into() }).await.unwrap_err();
        assert_eq!(status.code(), tonic::Code::NotFound);
        assert!(status.message().contains("ur10"), "{}", status.message());
        let bad = pb::MoveRequest {
            robot_id: "ur10".into(),
            target: pose_target([1.0, 2.0, 0.0]),
            ..Default::default()
        };
        let mut bad = bad;
        bad.target.as_mut().unwrap().position.pop();
        bad.duration = Some(2.0);
        let status = motion.r#move(bad).await.err().unwrap();
        assert_eq!(status.code(), tonic::Code::InvalidArgument);
        assert!(status.message().contains("target.position"), "{}", status.message());
        assert_eq!(status.metadata().get("urmotion-code").unwrap(), "invalid_request");
        let fast = pb::MoveRequest {
            robot_id: "ur10".into(),
            target: pose_target([-0.9, -0.2, 0.3]),
            duration: Some(0.3),
            ..Default::default()
        };
        let status = motion.r#move(fast.clone()).await.err().unwrap();
        assert_eq!(status.code(), tonic::Code::FailedPrecondition);
        assert_eq!(status.metadata().get("urmotion-code").unwrap(), "joint_speed_limit");
        assert!(status.message().contains("shortest duration"), "{}", status.message());
        // A dry run answers with one prediction.
        let dry = pb::MoveRequest { dry_run: true, ..fast };
        let mut stream = motion.r#move(dry).await.unwrap().into_inner();
        let Some(pb::move_feedback::Kind::Prediction(p)) = stream.next().await.unwrap().unwrap().kind else {
            panic!()
        };
        assert!(
            !p.ok && p.code.as_deref() == Some("joint_speed_limit") && p.shortest_duration.unwrap() > 0.3
        );
        assert!(stream.next().await.is_none());
        // Busy is ABORTED.
        let long = pb::MoveRequest {
            robot_id: "ur10".into(),
            target: pose_target([-0.5, -0.3, 0.6]),
            duration: Some(4.0),
            ..Default::default()
        };
        let _first = motion.r#move(long.clone()).await.unwrap();
        let status = motion.r#move(long).await.err().unwrap();
        assert_eq!(status.code(), tonic::Code::Aborted);
        let stop = motion.stop(pb::StopRequest { robot_id: "ur10".into() }).await.unwrap().into_inner();
        assert!(stop.stopped_move.is_some());
        // Kinematics like HTTP.
        let fk = motion
            .forward_kinematics(pb::KinematicsRequest {
                model: String::new(),
                joints: vec![0.0; 6],
                tcp: vec![],
            })
            .await
            .unwrap()
            .into_inner();
        assert!((fk.pose.unwrap().position[0] + 1.1843).abs() < 1e-12);
        let j = motion
            .jacobian(pb::KinematicsRequest { model: "ur5e".into(), joints: vec![0.1; 6], tcp: vec![] })
            .await
            .unwrap()
            .into_inner();
        assert_eq!((j.jacobian.len(), j.singular_values.len()), (36, 6));
    }

    #[tokio::test]
    async fn health_and_reflection_v1_and_v1alpha() {
        let server = Server::start(&[]);
        let channel = tonic::transport::Channel::from_shared(format!("http://{}", server.grpc))
            .unwrap()
            .connect()
            .await
            .unwrap();
        let mut health = tonic_health::pb::health_client::HealthClient::new(channel.clone());
        let reply = health
            .check(tonic_health::pb::HealthCheckRequest { service: "urmotion.v1.Motion".into() })
            .await
            .unwrap()
            .into_inner();
        assert_eq!(reply.status, tonic_health::pb::health_check_response::ServingStatus::Serving as i32);

        use tonic_reflection::pb::v1 as r1;
        let mut v1 = r1::server_reflection_client::ServerReflectionClient::new(channel.clone());
        let request = r1::ServerReflectionRequest {
            host: String::new(),
            message_request: Some(r1::server_reflection_request::MessageRequest::ListServices(String::new())),
        };
        let mut replies =
            v1.server_reflection_info(tokio_stream::iter([request])).await.unwrap().into_inner();
        let Some(r1::server_reflection_response::MessageResponse::ListServicesResponse(list)) =
            replies.next().await.unwrap().unwrap().message_response
        else {
            panic!("no service list")
        };
        let names: Vec<String> = list.service.into_iter().map(|s| s.name).collect();
        assert!(names.contains(&"urmotion.v1.Motion".to_owned()), "{names:?}");
        assert!(names.contains(&"grpc.health.v1.Health".to_owned()), "{names:?}");

        use tonic_reflection::pb::v1alpha as ra;
        let mut va = ra::server_reflection_client::ServerReflectionClient::new(channel);
        let request = ra::ServerReflectionRequest {
            host: String::new(),
            message_request: Some(ra::server_reflection_request::MessageRequest::FileContainingSymbol(
                "urmotion.v1.Motion".into(),
            )),
        };
        let mut replies =
            va.server_reflection_info(tokio_stream::iter([request])).await.unwrap().into_inner();
        let reply = replies.next().await.unwrap().unwrap();
        assert!(matches!(
            reply.message_response,
            Some(ra::server_reflection_response::MessageResponse::FileDescriptorResponse(_))
        ));
    }

    #[tokio::test]
    async fn one_holder_across_faces_an_http_move_and_a_grpc_servo_stream() {
        let server = Server::start(&[]);
        let http = reqwest::Client::new();
        let mut motion = client(&server).await;
        let command = |robot: &str| pb::ServoCommand {
            robot_id: robot.into(),
            target: Some(pb::servo_command::Target::JointVelocities(pb::JointVelocities {
                values: vec![0.0; 6],
            })),
            deadman_ms: Some(1000),
        };
        // An HTTP move holds the arm: a Servo stream is refused.
        let moving = post_json(
            &http,
            &server.url("/v1/robots/ur10/moves"),
            &json!({"target": {"position": [-0.6, -0.2, 0.5]}, "duration": 30}),
        )
        .await;
        assert_eq!(moving["phase"], "accepted", "{moving}");
        let (tx, rx) = tokio::sync::mpsc::channel(4);
        tx.send(command("ur10")).await.unwrap();
        let refused = motion.servo(tokio_stream::wrappers::ReceiverStream::new(rx)).await.unwrap_err();
        assert_eq!(refused.code(), tonic::Code::Aborted, "{refused:?}");
        assert_eq!(refused.metadata().get("urmotion-code").unwrap(), "busy");
        // Stopped, the move reports stopping, then stopped; the arm is free.
        let stop = http.post(server.url("/v1/robots/ur10/stop")).send().await.unwrap();
        assert_eq!(stop.status(), 202);
        let href = server.url(moving["href"].as_str().unwrap());
        let ended = wait_for(&http, &href, Duration::from_secs(5), |m| m["ended"] == true).await;
        assert_eq!(ended["phase"], "stopped", "{ended}");
        // A Servo stream holds the arm: an HTTP move, preempting or not, is refused.
        let (tx, rx) = tokio::sync::mpsc::channel(4);
        tx.send(command("ur10")).await.unwrap();
        let mut replies =
            motion.servo(tokio_stream::wrappers::ReceiverStream::new(rx)).await.unwrap().into_inner();
        replies.next().await.unwrap().unwrap();
        for preempt in [false, true] {
            let body = json!({"target": {"position": [-0.6, -0.2, 0.5]}, "duration": 3, "preempt": preempt});
            let response = http.post(server.url("/v1/robots/ur10/moves")).json(&body).send().await.unwrap();
            assert_eq!(response.status(), 409);
            let problem: Value = response.json().await.unwrap();
            assert_eq!(problem["code"], "busy", "{problem}");
            assert!(problem["detail"].as_str().unwrap().contains("Servo"), "{problem}");
        }
        // The stream ends: the arm is free again.
        drop(tx);
        while replies.next().await.is_some() {}
        wait_for(&http, &server.url("/v1/robots/ur10/state"), Duration::from_secs(5), |s| {
            s["mode"] == "idle"
        })
        .await;
        let moved = post_json(
            &http,
            &server.url("/v1/robots/ur10/moves"),
            &json!({"target": {"position": [-0.6, -0.2, 0.5]}, "duration": 1}),
        )
        .await;
        assert_eq!(moved["phase"], "accepted", "{moved}");
    }

    #[tokio::test]
    async fn servo_follows_clamps_and_the_deadman_rests_the_arm() {
        let server = Server::start(&[]);
        let mut motion = client(&server).await;
        let (tx, rx) = tokio::sync::mpsc::channel(16);
        let command = |robot: &str, v: [f64; 6]| pb::ServoCommand {
            robot_id: robot.into(),
            target: Some(pb::servo_command::Target::JointVelocities(pb::JointVelocities {
                values: v.to_vec(),
            })),
            deadman_ms: Some(100),
        };
        // Joint 1 asked for 4 rad/s, past its 2.09 rad/s limit (within twice it: scaled, not refused).
        tx.send(command("ur10", [4.0, 0.0, 0.0, 0.0, 0.0, 0.0])).await.unwrap();
        let mut replies =
            motion.servo(tokio_stream::wrappers::ReceiverStream::new(rx)).await.unwrap().into_inner();
        let mut clamped_seen = false;
        for _ in 0..10 {
            tx.send(command("", [4.0, 0.0, 0.0, 0.0, 0.0, 0.0])).await.unwrap();
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        // While it streams: servoing, clamped to the limit (the replies come at 50 Hz).
        for _ in 0..10 {
            let reply = replies.next().await.unwrap().unwrap();
            let state = reply.state.unwrap();
            if state.mode == "servoing" && reply.clamped {
                clamped_seen = true;
                assert!(state.commanded_velocities[0] <= 2.0944 + 1e-9, "{:?}", state.commanded_velocities);
            }
        }
        assert!(clamped_seen, "the replies say the command was clamped");
        // Go quiet: past the 100 ms deadman the arm is brought to rest (the stop ramp takes
        // 0.2 s), while the stream stays open.
        let http = reqwest::Client::new();
        let state_url = server.url("/v1/robots/ur10/state");
        common::robot_http::wait_for(&http, &state_url, Duration::from_secs(2), |s| s["mode"] == "idle")
            .await;
        let state =
            motion.get_state(pb::GetStateRequest { robot_id: "ur10".into() }).await.unwrap().into_inner();
        assert_eq!(state.mode, "idle", "deadman");
        assert!(state.commanded_velocities.iter().all(|v| *v == 0.0));
        // A new command resumes; ending the stream rests the arm again.
        tx.send(command("", [0.0, 0.0, 0.0, 0.0, 0.0, 0.3])).await.unwrap();
        common::robot_http::wait_for(&http, &state_url, Duration::from_secs(2), |s| s["mode"] == "servoing")
            .await;
        drop(tx);
        common::robot_http::wait_for(&http, &state_url, Duration::from_secs(2), |s| s["mode"] == "idle")
            .await;
        let state =
            motion.get_state(pb::GetStateRequest { robot_id: "ur10".into() }).await.unwrap().into_inner();
        assert_eq!(state.mode, "idle", "the stream ending rests the arm");
        // And a move is accepted again.
        let m = pb::JointMoveRequest {
            robot_id: "ur10".into(),
            joints: state.joints.clone(),
            duration: Some(0.5),
            ..Default::default()
        };
        assert!(motion.joint_move(m).await.is_ok());
    }
}

#[test]
fn a_non_loopback_address_needs_a_token_or_insecure() {
    use std::io::{BufRead, BufReader};
    use std::process::Stdio;
    // Ok(first stdout line) when it starts, Err((exit code, stderr)) when it refuses.
    let start = |args: &[&str]| {
        let mut child = Command::new(env!("CARGO_BIN_EXE_urmotion"))
            .arg("serve")
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap()).read_line(&mut line).unwrap();
        if line.starts_with("urmotion listening on") {
            let _ = child.kill();
            let _ = child.wait();
            return Ok(line);
        }
        let status = child.wait().unwrap();
        let mut stderr = String::new();
        std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut stderr).unwrap();
        Err((status.code(), stderr))
    };
    let (code, err) = start(&["--http", "0.0.0.0:0", "--grpc", "127.0.0.1:0"]).unwrap_err();
    assert_eq!(code, Some(2));
    assert!(err.contains("--token") && err.contains("--insecure"), "{err}");
    let (_, err) = start(&["--http", "127.0.0.1:0", "--grpc", "0.0.0.0:0"]).unwrap_err();
    assert!(err.contains("--grpc 0.0.0.0"), "{err}");
    assert!(start(&["--http", "0.0.0.0:0", "--grpc", "0.0.0.0:0", "--token", "t0ken"]).is_ok());
    assert!(start(&["--http", "0.0.0.0:0", "--grpc", "127.0.0.1:0", "--insecure"]).is_ok());
}

#[tokio::test]
async fn grpc_calls_that_change_state_need_the_token() {
    use urmotion::api::grpc::pb;
    use urmotion::api::grpc::pb::motion_client::MotionClient;
    let server = Server::start(&["--token", "t0ken", "--time-scale", "4"]);
    let mut motion = MotionClient::connect(format!("http://{}", server.grpc)).await.unwrap();
    let stop = || pb::StopRequest { robot_id: "ur10".into() };
    let status = motion.stop(stop()).await.unwrap_err();
    assert_eq!(status.code(), tonic::Code::Unauthenticated);
    assert_eq!(status.metadata().get("urmotion-code").unwrap(), "unauthorized");
    let mut wrong = tonic::Request::new(stop());
    wrong.metadata_mut().insert("authorization", "Bearer nope".parse().unwrap());
    assert_eq!(motion.stop(wrong).await.unwrap_err().code(), tonic::Code::Unauthenticated);
    let mut right = tonic::Request::new(stop());
    right.metadata_mut().insert("authorization", "Bearer t0ken".parse().unwrap());
    assert!(motion.stop(right).await.is_ok());
    // Reads stay open.
    assert!(motion.get_state(pb::GetStateRequest { robot_id: "ur10".into() }).await.is_ok());
}

#[tokio::test]
async fn one_client_may_hold_a_bounded_number_of_streams() {
    let server = Server::start(&["--time-scale", "4"]);
    let client = reqwest::Client::new();
    let url = server.url("/v1/robots/ur10/events?rate=1");
    let mut open = Vec::new();
    for _ in 0..urmotion::api::MAX_STREAMS_PER_CLIENT {
        let response = client.get(&url).send().await.unwrap();
        assert_eq!(response.status(), 200);
        open.push(response);
    }
    let refused = client.get(&url).send().await.unwrap();
    assert_eq!(refused.status(), 429);
    let problem: Value = refused.json().await.unwrap();
    assert_eq!(problem["code"], "too_many_streams");
    // Other calls still work, and a closed stream frees its place.
    assert_eq!(client.get(server.url("/v1/robots/ur10/state")).send().await.unwrap().status(), 200);
    drop(open.pop());
    let mut freed = None;
    for _ in 0..50 {
        let response = client.get(&url).send().await.unwrap();
        if response.status() == 200 {
            freed = Some(response);
            break;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    assert!(freed.is_some(), "the closed stream's place was given back");
}

#[tokio::test]
async fn tls_serves_https_and_grpc_with_the_given_certificate() {
    use urmotion::api::grpc::pb;
    use urmotion::api::grpc::pb::motion_client::MotionClient;
    let dir = tempfile::tempdir().unwrap();
    let certified =
        rcgen::generate_simple_self_signed(vec!["localhost".to_owned(), "127.0.0.1".to_owned()]).unwrap();
    let (cert, key) = (dir.path().join("cert.pem"), dir.path().join("key.pem"));
    std::fs::write(&cert, certified.cert.pem()).unwrap();
    std::fs::write(&key, certified.signing_key.serialize_pem()).unwrap();
    let server = Server::start(&["--tls-cert", cert.to_str().unwrap(), "--tls-key", key.to_str().unwrap()]);
    assert!(server.base.starts_with("https://"), "{}", server.base);
    let root = reqwest::Certificate::from_pem(certified.cert.pem().as_bytes()).unwrap();
    let https = reqwest::Client::builder().add_root_certificate(root).build().unwrap();
    let health: Value = https.get(server.url("/v1/health")).send().await.unwrap().json().await.unwrap();
    assert_eq!(health["status"], "ok");
    // Plain HTTP on the TLS port gets nothing it can read.
    let plain = reqwest::get(server.url("/v1/health").replacen("https", "http", 1)).await;
    assert!(plain.is_err() || !plain.unwrap().status().is_success());
    let tls = tonic::transport::ClientTlsConfig::new()
        .ca_certificate(tonic::transport::Certificate::from_pem(certified.cert.pem()))
        .domain_name("localhost");
    let channel = tonic::transport::Channel::from_shared(format!("https://{}", server.grpc))
        .unwrap()
        .tls_config(tls)
        .unwrap()
        .connect()
        .await
        .unwrap();
    let state =
        MotionClient::new(channel).get_state(pb::GetStateRequest { robot_id: "ur10".into() }).await.unwrap();
    assert_eq!(state.into_inner().mode, "idle");
    // A missing key file stops the start with the file's name.
    let refused =
        Server::try_start(&["--tls-cert", cert.to_str().unwrap(), "--tls-key", "/nonexistent/key.pem"]);
    assert!(refused.err().unwrap().1.contains("/nonexistent/key.pem"));
}

/// `urmotion_subscribers{robot="ur10"}` from `/metrics`: the streams the server is feeding.
async fn subscribers(client: &reqwest::Client, server: &Server) -> u64 {
    let metrics = client.get(server.url("/metrics")).send().await.unwrap().text().await.unwrap();
    let line = metrics.lines().find(|l| l.starts_with("urmotion_subscribers{robot=\"ur10\"}")).unwrap();
    line.rsplit(' ').next().unwrap().parse().unwrap()
}

/// Polls until the server feeds no stream any more (it noticed every client that left).
async fn until_no_subscribers(client: &reqwest::Client, server: &Server, what: &str) {
    for _ in 0..100 {
        if subscribers(client, server).await == 0 {
            return;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    panic!("the server still feeds a stream 2 s after {what} left");
}

#[tokio::test]
async fn clients_leaving_mid_stream_change_nothing_and_free_their_place() {
    use urmotion::api::grpc::pb;
    use urmotion::api::grpc::pb::motion_client::MotionClient;
    // One stream per client: each stream below is admitted only if the one before was let go.
    let server = Server::start(&["--time-scale", "2", "--max-streams-per-client", "1"]);
    let client = reqwest::Client::new();
    let body = json!({"target": {"position": [-0.5, -0.3, 0.6]}, "duration": 6.0});
    // A client that asked to wait for a move and hung up once it ran: the move is the robot's,
    // not the connection's, and goes on (Stop stops it).
    let waiting = {
        let request = client.post(server.url("/v1/robots/ur10/moves?wait=true")).json(&body).send();
        tokio::spawn(request)
    };
    under_way(&client, &server, 0.1).await;
    waiting.abort();
    assert!(waiting.await.unwrap_err().is_cancelled(), "the client hung up before the move ended");
    let state: Value =
        client.get(server.url("/v1/robots/ur10/state")).send().await.unwrap().json().await.unwrap();
    assert_eq!(state["mode"], "moving", "{state}");
    let id = state["current_move"]["id"].as_u64().unwrap();

    // SSE: three events, then the client goes.
    let sse = client.get(server.url("/v1/robots/ur10/events?rate=50")).send().await.unwrap();
    assert_eq!(sse.status(), 200);
    let mut body_stream = sse.bytes_stream();
    let mut text = String::new();
    while text.matches("\n\n").count() < 3 {
        text.push_str(&String::from_utf8_lossy(&body_stream.next().await.unwrap().unwrap()));
    }
    assert_eq!(subscribers(&client, &server).await, 1);
    drop(body_stream);
    until_no_subscribers(&client, &server, "an SSE client").await;

    // WebSocket: three messages, then the TCP connection drops without a close frame.
    let ws_url = server.url("/v1/robots/ur10/ws?rate=50").replacen("http://", "ws://", 1);
    let (mut socket, _) = tokio_tungstenite::connect_async(ws_url).await.unwrap();
    for _ in 0..3 {
        socket.next().await.unwrap().unwrap();
    }
    drop(socket);
    until_no_subscribers(&client, &server, "a WebSocket client").await;

    // gRPC StreamState: three samples, then the call is dropped (RST_STREAM).
    let mut motion = MotionClient::connect(format!("http://{}", server.grpc)).await.unwrap();
    let mut states = motion
        .stream_state(pb::StreamStateRequest { robot_id: "ur10".into(), rate: Some(50.0) })
        .await
        .unwrap()
        .into_inner();
    for _ in 0..3 {
        assert_eq!(states.next().await.unwrap().unwrap().mode, "moving");
    }
    drop(states);
    until_no_subscribers(&client, &server, "a gRPC StreamState client").await;

    // Nobody watching any more, the move went on to its end.
    let url = server.url(&format!("/v1/robots/ur10/moves/{id}"));
    let ended =
        common::robot_http::wait_for(&client, &url, Duration::from_secs(10), |m| m["ended"] == true).await;
    assert_eq!(ended["phase"], "succeeded", "{ended}");

    // A gRPC Move whose caller leaves after the acceptance: the move goes on to its end too.
    let request = pb::JointMoveRequest {
        robot_id: "ur10".into(),
        joints: vec![0.3, -1.2, 1.3, -1.7, -1.5, 0.4],
        duration: Some(1.5),
        rate: Some(50.0),
        ..Default::default()
    };
    let mut feedback = motion.joint_move(request).await.unwrap().into_inner();
    let Some(pb::move_feedback::Kind::Accepted(accepted)) = feedback.next().await.unwrap().unwrap().kind
    else {
        panic!("the first feedback is the acceptance")
    };
    drop(feedback);
    until_no_subscribers(&client, &server, "a gRPC Move caller").await;
    let url = server.url(&format!("/v1/robots/ur10/moves/{}", accepted.id));
    let ended =
        common::robot_http::wait_for(&client, &url, Duration::from_secs(10), |m| m["ended"] == true).await;
    assert_eq!(ended["phase"], "succeeded", "{ended}");
    // And the server still admits a stream from this client: nothing was left holding it.
    let sse = client.get(server.url("/v1/robots/ur10/events?rate=1")).send().await.unwrap();
    assert_eq!(sse.status(), 200);
}
