//! The cell (docs/collision.md): the scene over HTTP, every move checked against it and the
//! arm itself, and planning around it; on the simulated arm, and once over the UR emulator.
//! The real binary on free ports, talked to as a client would.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::processes::{Server, UrEmulator};
use serde_json::{Value, json};

const HOME: [f64; 6] = common::HOME;

async fn call(
    client: &reqwest::Client,
    method: reqwest::Method,
    url: &str,
    body: Option<&Value>,
) -> (u16, Value) {
    let mut request = client.request(method, url);
    if let Some(body) = body {
        request = request.json(body);
    }
    let response = request.send().await.unwrap();
    let status = response.status().as_u16();
    (status, response.json().await.unwrap())
}

async fn post(client: &reqwest::Client, url: &str, body: &Value) -> (u16, Value) {
    call(client, reqwest::Method::POST, url, Some(body)).await
}

/// The TCP position now.
async fn tcp(client: &reqwest::Client, server: &Server) -> [f64; 3] {
    let (_, state) = call(client, reqwest::Method::GET, &server.url("/v1/robots/ur10/state"), None).await;
    let p = state["pose"]["position"].as_array().unwrap();
    [p[0].as_f64().unwrap(), p[1].as_f64().unwrap(), p[2].as_f64().unwrap()]
}

/// The TCP position at `joints` (the stateless kinematics).
async fn tcp_at(client: &reqwest::Client, server: &Server, joints: [f64; 6]) -> [f64; 3] {
    let (_, fk) =
        post(client, &server.url("/v1/kinematics/forward"), &json!({"model": "ur10", "joints": joints}))
            .await;
    let p = fk["pose"]["position"].as_array().unwrap();
    [p[0].as_f64().unwrap(), p[1].as_f64().unwrap(), p[2].as_f64().unwrap()]
}

fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

async fn add_object(client: &reqwest::Client, server: &Server, object: Value) {
    let (status, body) = post(client, &server.url("/v1/robots/ur10/scene/objects"), &object).await;
    assert_eq!(status, 201, "{body}");
}

async fn remove_object(client: &reqwest::Client, server: &Server, name: &str) {
    let url = server.url(&format!("/v1/robots/ur10/scene/objects/{name}"));
    let (status, body) = call(client, reqwest::Method::DELETE, &url, None).await;
    assert_eq!(status, 200, "{body}");
}

fn cartesian(position: [f64; 3]) -> Value {
    json!({"target": {"position": position}, "speed_scale": 0.5})
}

/// Submits `body` to `route` and expects the collision refusal naming `a` and `b`.
async fn refused(
    client: &reqwest::Client,
    server: &Server,
    route: &str,
    body: &Value,
    a: &str,
    b: &str,
) -> Value {
    let (status, problem) = post(client, &server.url(&format!("/v1/robots/ur10/{route}")), body).await;
    assert_eq!(status, 422, "{problem}");
    assert_eq!(problem["code"], "collision", "{problem}");
    let shapes: Vec<&str> =
        problem["shapes"].as_array().unwrap().iter().map(|s| s.as_str().unwrap()).collect();
    assert!(shapes.contains(&a) && shapes.contains(&b), "{problem}");
    assert!(
        problem["time"].as_f64().is_some() && problem["joints"].as_array().unwrap().len() == 6,
        "{problem}"
    );
    problem
}

/// The arm has not moved: a refusal changes nothing.
async fn still_at(client: &reqwest::Client, server: &Server, position: [f64; 3]) {
    let now = tcp(client, server).await;
    let moved = (0..3).map(|i| (now[i] - position[i]).powi(2)).sum::<f64>().sqrt();
    assert!(moved < 1e-6, "the arm moved {moved} m");
}

#[tokio::test(flavor = "multi_thread")]
async fn a_cartesian_move_through_a_box_is_refused_naming_it_and_accepted_beside_it() {
    let server = Server::start(&["--time-scale", "4"]);
    let client = reqwest::Client::new();
    let p0 = tcp(&client, &server).await;
    let goal = add(p0, [0.0, 0.3, 0.0]);
    let box_at = |lift: f64| {
        json!({"name": "fixture", "type": "box", "size": [0.08, 0.08, 0.08],
               "pose": {"position": add(p0, [0.0, 0.15, lift])}})
    };
    add_object(&client, &server, box_at(0.0)).await;
    // The dry run says the same as the submission, and the submission moves nothing.
    let (_, dry) = post(
        &client,
        &server.url("/v1/robots/ur10/moves"),
        &json!({"target": {"position": goal}, "speed_scale": 0.5, "dry_run": true}),
    )
    .await;
    assert_eq!(dry["ok"], false, "{dry}");
    assert_eq!(dry["problem"]["code"], "collision", "{dry}");
    let problem = refused(&client, &server, "moves", &cartesian(goal), "wrist_3", "fixture").await;
    assert!(problem["detail"].as_str().unwrap().contains("box 'fixture'"), "{problem}");
    still_at(&client, &server, p0).await;
    // The same box 0.3 m above the path: accepted, and the dry run reports the clearance.
    remove_object(&client, &server, "fixture").await;
    add_object(&client, &server, box_at(0.3)).await;
    let (_, dry) = post(
        &client,
        &server.url("/v1/robots/ur10/moves"),
        &json!({"target": {"position": goal}, "speed_scale": 0.5, "dry_run": true}),
    )
    .await;
    assert_eq!(dry["ok"], true, "{dry}");
    let clearance = dry["clearance"].as_f64().unwrap();
    assert!(clearance > 0.01, "{dry}");
    let (status, ended) =
        post(&client, &server.url("/v1/robots/ur10/moves?wait=true"), &cartesian(goal)).await;
    assert_eq!((status, ended["phase"].as_str()), (200, Some("succeeded")), "{ended}");
}

#[tokio::test(flavor = "multi_thread")]
async fn a_fast_joint_move_is_refused_by_a_3_mm_plate_across_its_path_and_the_floor_is_in_the_scene() {
    let server = Server::start(&["--time-scale", "4"]);
    let client = reqwest::Client::new();
    // The plate stands where the TCP passes as the base turns through 0.5 rad, 3 mm thick
    // along the way it moves (the tangent of the turn).
    let mid = [0.5, HOME[1], HOME[2], HOME[3], HOME[4], HOME[5]];
    let p = tcp_at(&client, &server, mid).await;
    let r = (p[0] * p[0] + p[1] * p[1]).sqrt();
    let (radial, tangent) = ([p[0] / r, p[1] / r, 0.0], [-p[1] / r, p[0] / r, 0.0]);
    let rotation = [[radial[0], tangent[0], 0.0], [radial[1], tangent[1], 0.0], [0.0, 0.0, 1.0]];
    add_object(
        &client,
        &server,
        json!({"name": "plate", "type": "box", "size": [0.1, 0.003, 0.1],
        "pose": {"position": p, "rotation": rotation}}),
    )
    .await;
    let goal = [1.0, HOME[1], HOME[2], HOME[3], HOME[4], HOME[5]];
    refused(
        &client,
        &server,
        "joint_moves",
        &json!({"joints": goal, "speed_scale": 1.0}),
        "wrist_3",
        "plate",
    )
    .await;
    // The floor is there by default: the TCP driven below z = 0 is refused naming it.
    let (_, scene) = call(&client, reqwest::Method::GET, &server.url("/v1/robots/ur10/scene"), None).await;
    assert_eq!(scene["objects"][0]["name"], "floor", "{scene}");
    let p0 = tcp(&client, &server).await;
    let problem =
        refused(&client, &server, "moves", &cartesian([p0[0], p0[1], -0.05]), "wrist_3", "floor").await;
    assert!(problem["detail"].as_str().unwrap().contains("plane 'floor'"), "{problem}");
    still_at(&client, &server, p0).await;
}

#[tokio::test(flavor = "multi_thread")]
async fn the_wrist_folded_into_the_base_is_a_self_collision() {
    let server = Server::start(&[]);
    let client = reqwest::Client::new();
    // The pose: IK puts the flange 74 mm from the base axis, 50 mm up.
    let folded = [1.843, 0.131, 2.812, 0.199, 2.87, -1.571];
    // Without the floor (on this UR10 the folded wrist also dips below it), the arm alone.
    let (status, empty) = call(
        &client,
        reqwest::Method::PUT,
        &server.url("/v1/robots/ur10/scene"),
        Some(&json!({"objects": []})),
    )
    .await;
    assert_eq!(status, 200, "{empty}");
    let (status, check) =
        post(&client, &server.url("/v1/robots/ur10/scene/check"), &json!({"joints": folded})).await;
    assert_eq!(status, 200, "{check}");
    assert_eq!(check["in_collision"], true, "{check}");
    let links = ["base", "shoulder", "upper_arm", "forearm", "wrist_1", "wrist_2", "wrist_3"];
    let (a, b) = (check["closest"]["a"].as_str().unwrap(), check["closest"]["b"].as_str().unwrap());
    assert!(links.contains(&a) && links.contains(&b), "two links: {check}");
    // Every shape is drawn: the arm's nine capsules.
    assert_eq!(check["shapes"].as_array().unwrap().len(), 9, "{check}");
    let (status, problem) = post(
        &client,
        &server.url("/v1/robots/ur10/joint_moves"),
        &json!({"joints": folded, "speed_scale": 0.5}),
    )
    .await;
    assert_eq!((status, problem["code"].as_str()), (422, Some("collision")), "{problem}");
    // Home is clear.
    let (_, home) = post(&client, &server.url("/v1/robots/ur10/scene/check"), &json!({"joints": HOME})).await;
    assert_eq!(home["in_collision"], false, "{home}");
}

#[tokio::test(flavor = "multi_thread")]
async fn an_attached_tool_driven_into_a_part_is_refused_and_the_same_move_without_it_is_accepted() {
    let server = Server::start(&[]);
    let client = reqwest::Client::new();
    let p0 = tcp(&client, &server).await;
    // A part whose top is 0.2 m below the flange (the flange faces down at home).
    add_object(
        &client,
        &server,
        json!({"name": "part", "type": "box", "size": [0.1, 0.1, 0.1],
        "pose": {"position": add(p0, [0.0, 0.0, -0.25])}}),
    )
    .await;
    let goal = add(p0, [0.0, 0.0, -0.14]);
    let dry = json!({"target": {"position": goal}, "speed_scale": 0.5, "dry_run": true});
    let (_, without) = post(&client, &server.url("/v1/robots/ur10/moves"), &dry).await;
    assert_eq!(without["ok"], true, "{without}");
    // A 0.1 m gripper on the flange reaches 0.04 m into the part at the goal.
    add_object(
        &client,
        &server,
        json!({"name": "gripper", "type": "cylinder", "radius": 0.03, "length": 0.1,
        "attached_to": "flange", "pose": {"position": [0.0, 0.0, 0.05]}}),
    )
    .await;
    let problem = refused(&client, &server, "moves", &cartesian(goal), "gripper", "part").await;
    assert!(problem["detail"].as_str().unwrap().contains("mounted cylinder 'gripper'"), "{problem}");
    remove_object(&client, &server, "gripper").await;
    let (status, ended) =
        post(&client, &server.url("/v1/robots/ur10/moves?wait=true"), &cartesian(goal)).await;
    assert_eq!((status, ended["phase"].as_str()), (200, Some("succeeded")), "{ended}");
}

#[tokio::test(flavor = "multi_thread")]
async fn a_blocked_joint_move_is_planned_around_the_wall_and_runs_clear() {
    let server = Server::start(&["--time-scale", "4"]);
    let client = reqwest::Client::new();
    let mid = [0.6, HOME[1], HOME[2], HOME[3], HOME[4], HOME[5]];
    let p = tcp_at(&client, &server, mid).await;
    add_object(
        &client,
        &server,
        json!({"name": "wall", "type": "box", "size": [0.3, 0.3, 0.3],
        "pose": {"position": p}}),
    )
    .await;
    let goal = [1.2, HOME[1], HOME[2], HOME[3], HOME[4], HOME[5]];
    refused(&client, &server, "joint_moves", &json!({"joints": goal, "speed_scale": 0.5}), "wrist_3", "wall")
        .await;
    let planned = json!({"joints": goal, "speed_scale": 0.5, "avoid_collisions": true, "seed": 3});
    let mut dry_run = planned.clone();
    dry_run["dry_run"] = json!(true);
    let (_, dry) = post(&client, &server.url("/v1/robots/ur10/joint_moves"), &dry_run).await;
    assert_eq!(dry["ok"], true, "{dry}");
    let planning = &dry["planning"];
    assert!(planning["direct_blocked_by"].as_array().unwrap().iter().any(|n| n == "wall"), "{dry}");
    let waypoints = planning["waypoints"].as_array().unwrap();
    assert!(waypoints.len() >= 3, "{planning}");
    assert_eq!(waypoints[0].as_array().unwrap().len(), 6);
    assert!(dry["clearance"].as_f64().unwrap() >= 0.01, "{dry}");
    // Every state sample while it runs (the loop's rate) keeps the padding.
    let events = client.get(server.url("/v1/robots/ur10/events?rate=125")).send().await.unwrap();
    let url = server.url("/v1/robots/ur10/joint_moves?wait=true");
    let (status, ended) = post(&client, &url, &planned).await;
    assert_eq!((status, ended["phase"].as_str()), (200, Some("succeeded")), "{ended}");
    let samples =
        common::robot_http::read_sse(events, |name, data| name == "move" && data["phase"] == "succeeded")
            .await;
    let moving: Vec<f64> = samples
        .iter()
        .filter(|(name, s)| name == "state" && s["mode"] == "moving")
        .map(|(_, s)| s["clearance"]["distance"].as_f64().unwrap())
        .collect();
    assert!(moving.len() > 50, "{} samples of the move", moving.len());
    let lowest = moving.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(lowest >= 0.01, "a sample came {lowest} m from something");
    // A goal the planner cannot reach (the folded wrist is inside the arm): `no_path`, saying why.
    let folded = json!({"joints": [1.843, 0.131, 2.812, 0.199, 2.87, -1.571], "speed_scale": 0.5, "avoid_collisions": true});
    let (status, problem) = post(&client, &server.url("/v1/robots/ur10/joint_moves"), &folded).await;
    assert_eq!((status, problem["code"].as_str()), (422, Some("no_path")), "{problem}");
    assert!(problem["detail"].as_str().unwrap().contains("the goal is in collision"), "{problem}");
    // A planning budget outside (0, 30] s is refused naming it.
    remove_object(&client, &server, "wall").await;
    let (status, problem) = post(
        &client,
        &server.url("/v1/robots/ur10/joint_moves"),
        &json!({"joints": HOME, "speed_scale": 0.5, "avoid_collisions": true, "planning_timeout": 0.0}),
    )
    .await;
    assert_eq!((status, problem["field"].as_str()), (422, Some("planning_timeout")), "{problem}");
}

#[tokio::test(flavor = "multi_thread")]
async fn bad_scenes_are_refused_naming_the_field_and_change_nothing() {
    let server = Server::start(&[]);
    let client = reqwest::Client::new();
    let scene_url = server.url("/v1/robots/ur10/scene");
    let (_, before) = call(&client, reqwest::Method::GET, &scene_url, None).await;
    let cases = [
        (json!({"objects": [{"name": "a", "type": "sphere", "radius": 0.0}]}), "objects[0].radius"),
        (json!({"objects": [{"name": "a", "type": "cone", "radius": 0.1}]}), "objects[0].type"),
        (json!({"objects": [{"name": "a", "type": "box", "radius": 0.1}]}), "objects[0].size"),
        (
            json!({"objects": [{"name": "a", "type": "box", "size": [0.1, 0.1, 0.1], "radius": 0.1}]}),
            "objects[0].radius",
        ),
        (
            json!({"objects": [{"name": "a", "type": "sphere", "radius": 0.1}, {"name": "a", "type": "sphere", "radius": 0.1}]}),
            "objects[1].name",
        ),
        (json!({"objects": [{"name": "w", "type": "plane", "normal": [0, 0, 0]}]}), "objects[0].normal"),
        (json!({"objects": [], "padding": -0.01}), "padding"),
        (
            json!({"objects": [{"name": "g", "type": "sphere", "radius": 0.1, "attached_to": "wrist_2"}]}),
            "objects[0].attached_to",
        ),
        (json!({"objects": [], "allowed_collisions": [["wrist_3", "nothing"]]}), "allowed_collisions[0][1]"),
    ];
    for (body, field) in cases {
        let (status, problem) = call(&client, reqwest::Method::PUT, &scene_url, Some(&body)).await;
        assert_eq!((status, problem["field"].as_str()), (422, Some(field)), "{body}: {problem}");
    }
    let (status, problem) =
        call(&client, reqwest::Method::DELETE, &server.url("/v1/robots/ur10/scene/objects/nothing"), None)
            .await;
    assert_eq!((status, problem["code"].as_str()), (404, Some("not_found")), "{problem}");
    assert!(problem["detail"].as_str().unwrap().contains("floor"), "lists what there is: {problem}");
    let (_, after) = call(&client, reqwest::Method::GET, &scene_url, None).await;
    assert_eq!(before, after, "nothing changed");
    // What GET answers, PUT takes back.
    let (status, same) = call(
        &client,
        reqwest::Method::PUT,
        &scene_url,
        Some(&json!({"objects": before["objects"], "padding": before["padding"]})),
    )
    .await;
    assert_eq!(status, 200, "{same}");
    assert_eq!(same["objects"], before["objects"]);
}

#[tokio::test(flavor = "multi_thread")]
async fn over_rtde_a_move_through_a_box_is_refused_naming_it() {
    let emulator = UrEmulator::start(&[]);
    let server = Server::start(&["--backend", &emulator.backend()]);
    let client = reqwest::Client::new();
    let p0 = tcp(&client, &server).await;
    let goal = add(p0, [0.0, 0.3, 0.0]);
    add_object(
        &client,
        &server,
        json!({"name": "fixture", "type": "box", "size": [0.08, 0.08, 0.08],
        "pose": {"position": add(p0, [0.0, 0.15, 0.0])}}),
    )
    .await;
    refused(&client, &server, "moves", &cartesian(goal), "wrist_3", "fixture").await;
    still_at(&client, &server, p0).await;
}

#[tokio::test(flavor = "multi_thread")]
async fn a_servo_twist_toward_a_wall_stops_short_of_it_and_may_back_away() {
    use futures_util::StreamExt;
    use urmotion::api::grpc::pb;
    let server = Server::start(&[]);
    let client = reqwest::Client::new();
    let p0 = tcp(&client, &server).await;
    // A wall whose face is 0.15 m out from the TCP, along −x (the arm reaches out along −x at home).
    add_object(
        &client,
        &server,
        json!({"name": "wall", "type": "box", "size": [0.1, 0.4, 0.4], "pose": {"position": add(p0, [-0.2, 0.0, 0.0])}}),
    )
    .await;
    let mut motion =
        pb::motion_client::MotionClient::connect(format!("http://{}", server.grpc)).await.unwrap();
    let (tx, rx) = tokio::sync::mpsc::channel(16);
    let twist = |robot: &str, vx: f64| pb::ServoCommand {
        robot_id: robot.into(),
        target: Some(pb::servo_command::Target::Twist(pb::Twist {
            linear: vec![vx, 0.0, 0.0],
            angular: vec![0.0, 0.0, 0.0],
            frame: pb::Frame::Base as i32,
        })),
        deadman_ms: Some(300),
    };
    tx.send(twist("ur10", -0.1)).await.unwrap();
    let mut replies =
        motion.servo(tokio_stream::wrappers::ReceiverStream::new(rx)).await.unwrap().into_inner();
    // 3 s of replies (50 a second) toward the wall, one command after each: twice what it
    // takes to get there at 0.1 m/s.
    let mut slowed = false;
    for _ in 0..150 {
        let reply = replies.next().await.unwrap().unwrap();
        slowed |= reply.clamped;
        tx.send(twist("", -0.1)).await.unwrap();
    }
    assert!(slowed, "the replies say the command was slowed");
    let (_, state) = call(&client, reqwest::Method::GET, &server.url("/v1/robots/ur10/state"), None).await;
    let clearance = &state["clearance"];
    let distance = clearance["distance"].as_f64().unwrap();
    assert_eq!(clearance["b"], "wall", "{state}");
    // Held at the padding, never past it, and close to it (it did approach).
    assert!((0.01 - 1e-6..0.03).contains(&distance), "{state}");
    let x_held = tcp(&client, &server).await[0];
    assert!(
        x_held > p0[0] - 0.15 + 0.01 && x_held < p0[0] - 0.05,
        "short of the wall, after approaching it: {x_held}"
    );
    // Away from the wall is allowed.
    for _ in 0..25 {
        replies.next().await.unwrap().unwrap();
        tx.send(twist("", 0.1)).await.unwrap();
    }
    let x_back = tcp(&client, &server).await[0];
    assert!(x_back > x_held + 0.02, "backed away: {x_held} → {x_back}");
}

#[tokio::test(flavor = "multi_thread")]
async fn an_object_added_in_the_path_of_a_running_move_stops_it_short_and_is_kept() {
    let server = Server::start(&[]);
    let client = reqwest::Client::new();
    let p0 = tcp(&client, &server).await;
    let (status, accepted) = post(
        &client,
        &server.url("/v1/robots/ur10/moves"),
        &json!({"target": {"position": add(p0, [0.0, 0.4, 0.0])}, "duration": 3.0}),
    )
    .await;
    assert_eq!(status, 202, "{accepted}");
    let id = accepted["id"].as_u64().unwrap();
    common::robot_http::under_way(&client, &server, 0.3).await;
    add_object(
        &client,
        &server,
        json!({"name": "intruder", "type": "box", "size": [0.08, 0.08, 0.08],
        "pose": {"position": add(p0, [0.0, 0.3, 0.0])}}),
    )
    .await;
    let url = server.url(&format!("/v1/robots/ur10/moves/{id}"));
    let ended = common::robot_http::wait_for(&client, &url, std::time::Duration::from_secs(10), |m| {
        m["ended"] == true
    })
    .await;
    assert_eq!(ended["phase"], "stopped", "{ended}");
    assert!(ended["reason"].as_str().unwrap().contains("object 'intruder' added in the path"), "{ended}");
    let state_url = server.url("/v1/robots/ur10/state");
    let rest = common::robot_http::wait_for(&client, &state_url, std::time::Duration::from_secs(5), |s| {
        s["mode"] == "idle"
    })
    .await;
    assert!(rest["clearance"]["distance"].as_f64().unwrap() > 0.01, "short of it: {rest}");
    let (_, scene) = call(&client, reqwest::Method::GET, &server.url("/v1/robots/ur10/scene"), None).await;
    assert!(scene["objects"].as_array().unwrap().iter().any(|o| o["name"] == "intruder"), "kept: {scene}");
}
