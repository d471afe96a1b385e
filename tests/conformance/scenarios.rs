//! The scenarios, written once: each states its guarantee and tolerance, runs on any
//! [`Arm`], and returns the measured figure (or why it cannot apply to that backend).

use std::time::Duration;

use serde_json::{Value, json};

use crate::arm::{Arm, Backend, Peer, largest, numbers};

/// What a scenario measured on one backend.
#[derive(Debug, Clone)]
pub enum Outcome {
    /// The figure for the table, and whether it is within the guarantee (with the detail).
    Measured { figure: String, ok: bool, detail: String },
    /// The scenario does not apply to this backend, and why.
    NotApplicable(&'static str),
}

fn measured(figure: String, ok: bool, detail: impl Into<String>) -> Outcome {
    Outcome::Measured { figure, ok, detail: detail.into() }
}

/// Every scenario, in the table's order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scenario {
    CartesianMove,
    JointMove,
    TimeOptimalMove,
    Path,
    Stop,
    Preemption,
    MoveAfterStop,
    ServoStep,
    FaultAndRecovery,
    ServoDeadman,
    TcpHonoured,
    WatchdogAfterKilledService,
}

impl Scenario {
    /// The watchdog kills the service, so it runs last.
    pub const ALL: [Self; 12] = [
        Self::CartesianMove,
        Self::JointMove,
        Self::TimeOptimalMove,
        Self::Path,
        Self::Stop,
        Self::Preemption,
        Self::MoveAfterStop,
        Self::ServoStep,
        Self::FaultAndRecovery,
        Self::ServoDeadman,
        Self::TcpHonoured,
        Self::WatchdogAfterKilledService,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Self::CartesianMove => "Cartesian move: final position error",
            Self::JointMove => "joint move: final joint error",
            Self::TimeOptimalMove => "time-optimal move: duration, peak joint speed and acceleration",
            Self::Path => "path with blends: closest approach to each waypoint",
            Self::Stop => "stop during a move: time to rest",
            Self::Preemption => "preemption: largest commanded velocity step",
            Self::MoveAfterStop => "move started during a stop ramp: largest commanded velocity step",
            Self::ServoStep => "Servo velocity step from rest: largest commanded velocity step",
            Self::FaultAndRecovery => "fault mid-move, then recovery",
            Self::ServoDeadman => "Servo deadman: time to rest after the last command",
            Self::TcpHonoured => "TCP set and honoured",
            Self::WatchdogAfterKilledService => "service killed mid-move: time to rest",
        }
    }

    /// The guarantee, with its tolerance.
    pub fn guarantee(self) -> &'static str {
        match self {
            Self::CartesianMove => {
                "`succeeded`, position error within the model's repeatability (0.1 mm CB3, 0.05 mm e-Series)"
            }
            Self::JointMove => {
                "`succeeded`, every joint within the joint tolerance (1 mrad CB3, 0.5 mrad e-Series)"
            }
            Self::TimeOptimalMove => "`speed_scale: 1` `succeeded`; no commanded joint speed above its limit",
            Self::Path => "`succeeded`; the TCP passes within `blend_radius` (20 mm) of each inner waypoint",
            Self::Stop => {
                "at rest (every joint under 1 mrad/s) within 0.2 s of the stop, plus 3 cycles of the arm's lag"
            }
            Self::Preemption => {
                "no joint's commanded velocity steps by more than its acceleration limit × the cycle"
            }
            Self::MoveAfterStop => {
                "from its first tick, the new move's commanded velocity steps by at most a × the cycle"
            }
            Self::ServoStep => "a stream asking 0 → 1 rad/s at once is ramped: at most a × the cycle a tick",
            Self::FaultAndRecovery => {
                "the move ends `failed` with the reason; once cleared, the next move `succeeded`"
            }
            Self::ServoDeadman => "at rest within the 100 ms deadman + the 0.2 s stop ramp + 3 cycles",
            Self::TcpHonoured => {
                "the TCP reaches the target within tolerance; the arm's own TCP pose (RTDE) agrees to 1 µm"
            }
            Self::WatchdogAfterKilledService => {
                "the controller's program stops the arm within its 100 ms watchdog + the stop (≤ 0.2 s)"
            }
        }
    }

    pub async fn run(self, arm: &mut Arm) -> Outcome {
        match self {
            Self::CartesianMove => cartesian_move(arm).await,
            Self::JointMove => joint_move(arm).await,
            Self::TimeOptimalMove => time_optimal_move(arm).await,
            Self::Path => path(arm).await,
            Self::Stop => stop(arm).await,
            Self::Preemption => preemption(arm).await,
            Self::MoveAfterStop => move_after_stop(arm).await,
            Self::ServoStep => servo_step(arm).await,
            Self::FaultAndRecovery => fault_and_recovery(arm).await,
            Self::ServoDeadman => servo_deadman(arm).await,
            Self::TcpHonoured => tcp_honoured(arm).await,
            Self::WatchdogAfterKilledService => watchdog(arm).await,
        }
    }
}

/// A move answered when it has ended.
async fn move_and_wait(arm: &Arm, route: &str, body: Value) -> Value {
    let (status, done) = arm.post(&format!("{route}?wait=true"), &body).await;
    assert_eq!(status, 200, "{body} → {done}");
    done
}

fn relative(offset: [f64; 3], duration: f64) -> Value {
    json!({"target": {"position": offset, "relative": true}, "duration": duration})
}

fn mm(metres: f64) -> String {
    format!("{:.3} mm", metres * 1e3)
}

async fn cartesian_move(arm: &mut Arm) -> Outcome {
    let done = move_and_wait(arm, "/moves", relative([0.05, 0.1, -0.1], 2.0)).await;
    let error = done["final_position_error"].as_f64().unwrap_or(f64::INFINITY);
    let tolerance = arm.tolerance("position");
    measured(mm(error), done["phase"] == "succeeded" && error <= tolerance, format!("{done}"))
}

async fn joint_move(arm: &mut Arm) -> Outcome {
    let body = json!({"joints": [0.1, -0.1, 0.1, -0.1, 0.1, -0.1], "relative": true, "duration": 2.0});
    let done = move_and_wait(arm, "/joint_moves", body).await;
    let error = done["final_joint_error"].as_f64().unwrap_or(f64::INFINITY);
    let ok = done["phase"] == "succeeded" && error <= arm.tolerance("joint");
    measured(format!("{:.3} mrad", error * 1e3), ok, format!("{done}"))
}

async fn time_optimal_move(arm: &mut Arm) -> Outcome {
    let from = arm.samples.len();
    // What this checks is the timing against the limits; settling within 0.05 mm after a
    // full-speed move (kp = 1.5/s) takes longer than the default 3 s when a loaded machine
    // makes ticks late (each command then steps by at most a·dt and the catch-up is spread, so
    // the arm can end the path behind; docs/control-law.md, "Late ticks"): under
    // scripts/ci-under-load.sh the e-Series move was still 0.0502 mm off after 3 s.
    let body = json!({"target": {"position": [0.15, 0.0, -0.1], "relative": true}, "speed_scale": 1.0, "settle_timeout": 10});
    let done = move_and_wait(arm, "/moves", body).await;
    let limits = arm.limits("speed_limits");
    let accelerations = arm.limits("acceleration_limits");
    let (first, end) = arm.span(from, &done["id"]).await;
    let samples = &arm.samples.since(first)[..end - first];
    let peak = samples
        .iter()
        .flat_map(|s| numbers(&s["joints"]["commanded_velocity"]).into_iter().zip(limits.clone()))
        .map(|(v, limit)| v.abs() / limit)
        .fold(0.0, f64::max);
    // How close the timing comes to the acceleration limits (what makes it time-optimal on a
    // short move): the commanded velocity's change between consecutive ticks, over the arm's
    // own time between them (a late tick finds the controller cycles on: docs/control-law.md,
    // "Late ticks").
    let dt = arm.dt();
    let mut peak_acceleration: f64 = 0.0;
    for pair in samples.windows(2) {
        if pair[1]["tick"].as_u64() == pair[0]["tick"].as_u64().map(|t| t + 1) {
            let elapsed = match (pair[0]["backend_time"].as_f64(), pair[1]["backend_time"].as_f64()) {
                (Some(t0), Some(t1)) if t1 > t0 => t1 - t0,
                _ => dt,
            };
            let (a, b) = (
                numbers(&pair[0]["joints"]["commanded_velocity"]),
                numbers(&pair[1]["joints"]["commanded_velocity"]),
            );
            for j in 0..6 {
                peak_acceleration = peak_acceleration.max((b[j] - a[j]).abs() / elapsed / accelerations[j]);
            }
        }
    }
    let duration = done["duration"].as_f64().unwrap();
    let ok = done["phase"] == "succeeded" && peak <= 1.0 + 1e-9;
    let figure = format!(
        "{duration:.2} s; peak speed {:.0} %, peak acceleration {:.0} % of the limits",
        peak * 100.0,
        peak_acceleration * 100.0
    );
    measured(figure, ok, format!("{done}"))
}

async fn path(arm: &mut Arm) -> Outcome {
    let p0 = numbers(&arm.get("/state").await["pose"]["position"]);
    let at = |d: [f64; 3]| [p0[0] + d[0], p0[1] + d[1], p0[2] + d[2]];
    let inner = [at([0.0, 0.12, 0.0]), at([0.0, 0.12, -0.12])];
    let last = at([0.1, 0.12, -0.12]);
    let waypoints: Vec<Value> = inner.iter().chain([&last]).map(|p| json!({"position": p})).collect();
    let from = arm.samples.len();
    let body = json!({"waypoints": waypoints, "blend_radius": 0.02, "speed_scale": 0.8});
    let done = move_and_wait(arm, "/moves", body).await;
    let end = arm.idle(from).await;
    let samples = arm.samples.since(from);
    let closest: Vec<f64> = inner
        .iter()
        .map(|w| {
            samples[..end - from]
                .iter()
                .map(|s| {
                    let p = numbers(&s["pose"]["position"]);
                    ((p[0] - w[0]).powi(2) + (p[1] - w[1]).powi(2) + (p[2] - w[2]).powi(2)).sqrt()
                })
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    let worst = closest.iter().copied().fold(0.0, f64::max);
    let ok = done["phase"] == "succeeded" && worst <= 0.02;
    let figure = format!("{} / {} (r = 20 mm)", mm(closest[0]).replace(" mm", ""), mm(closest[1]));
    measured(figure, ok, format!("{done}"))
}

/// The first sample from `from` on at which every joint is at rest.
async fn at_rest(arm: &Arm, from: usize) -> (usize, Value) {
    arm.samples.first(from, Duration::from_secs(10), |s| largest(&s["joints"]["velocity"]) < 1e-3).await
}

async fn stop(arm: &mut Arm) -> Outcome {
    let from = arm.samples.len();
    let (status, accepted) = arm.post("/moves", &relative([0.0, 0.2, 0.0], 4.0)).await;
    assert_eq!(status, 202, "{accepted}");
    let running = arm.under_way(from, 1.0).await;
    let (status, answer) = arm.post("/stop", &json!({})).await;
    assert!(matches!(status, 200 | 202), "{status} {answer}");
    let (acted, stopping) =
        arm.samples.first(running, Duration::from_secs(5), |s| s["mode"] == "stopping").await;
    let (_, rest) = at_rest(arm, acted).await;
    let took = rest["time"].as_f64().unwrap() - stopping["time"].as_f64().unwrap();
    let ended = arm.ended(&accepted["id"], Duration::from_secs(5)).await;
    let ok = ended["phase"] == "stopped" && took <= 0.2 + 3.0 * arm.dt() + 1e-9;
    measured(format!("{:.0} ms", took * 1e3), ok, format!("{ended}"))
}

async fn preemption(arm: &mut Arm) -> Outcome {
    let from = arm.samples.len();
    let (status, first) = arm.post("/moves", &relative([0.0, 0.2, 0.0], 4.0)).await;
    assert_eq!(status, 202, "{first}");
    arm.under_way(from, 1.0).await;
    let mut second = relative([0.1, -0.1, -0.1], 2.0);
    second["preempt"] = json!(true);
    let (status, second) = arm.post("/moves", &second).await;
    assert_eq!(status, 202, "{second}");
    let done = arm.ended(&second["id"], Duration::from_secs(15)).await;
    let first = arm.ended(&first["id"], Duration::from_secs(1)).await;
    let (start, _) = arm.span(from, &first["id"]).await;
    let (_, end) = arm.span(start, &second["id"]).await;
    let worst = worst_step(arm, &arm.samples.since(start)[..end - start], |_, _| true);
    let ok = first["phase"] == "preempted" && done["phase"] == "succeeded" && worst <= 1.0 + 1e-6;
    measured(format!("{:.2} × a·dt", worst), ok, format!("{first} then {done}"))
}

/// The largest step of the commanded velocity between consecutive ticks for which `counts`
/// holds, as a fraction of each joint's acceleration limit times the controller time between
/// them (one cycle, or the cycles a late tick found the controller ran).
fn worst_step(arm: &Arm, samples: &[Value], counts: impl Fn(&Value, &Value) -> bool) -> f64 {
    let limits = arm.limits("acceleration_limits");
    let dt = arm.dt();
    let mut worst: f64 = 0.0;
    for pair in samples.windows(2) {
        // Only consecutive ticks: a sample the stream skipped would double the step.
        if pair[1]["tick"].as_u64() != pair[0]["tick"].as_u64().map(|t| t + 1) || !counts(&pair[0], &pair[1])
        {
            continue;
        }
        // Per cycle, as the controller sees it: it takes each command in one cycle, late tick
        // or not (docs/control-law.md, "Late ticks").
        let (a, b) = (
            numbers(&pair[0]["joints"]["commanded_velocity"]),
            numbers(&pair[1]["joints"]["commanded_velocity"]),
        );
        for j in 0..6 {
            worst = worst.max((b[j] - a[j]).abs() / (limits[j] * dt));
        }
    }
    worst
}

async fn move_after_stop(arm: &mut Arm) -> Outcome {
    let from = arm.samples.len();
    let (status, first) = arm.post("/moves", &relative([0.0, 0.2, 0.0], 2.0)).await;
    assert_eq!(status, 202, "{first}");
    let running = arm.under_way(from, 1.0).await;
    let (status, answer) = arm.post("/stop", &json!({})).await;
    assert!(matches!(status, 200 | 202), "{status} {answer}");
    arm.samples.first(running, Duration::from_secs(5), |s| s["mode"] == "stopping").await;
    // At once, while the arm is still slowing down: a move the other way.
    let mut back = relative([0.0, -0.1, 0.0], 2.0);
    back["preempt"] = json!(true);
    let (status, second) = arm.post("/moves", &back).await;
    assert_eq!(status, 202, "{second}");
    let done = arm.ended(&second["id"], Duration::from_secs(15)).await;
    let id = second["id"].clone();
    let (start, end) = arm.span(from, &id).await;
    // From the sample before the new move's first: its first step is counted.
    let start = start.saturating_sub(1).max(from);
    let samples = &arm.samples.since(start)[..end - start];
    let pairs = samples.windows(2).filter(|w| w[1]["current_move"]["id"] == id).count();
    let worst = worst_step(arm, samples, |_, b| b["current_move"]["id"] == id);
    let ok = done["phase"] == "succeeded" && worst <= 1.0 + 1e-6 && pairs >= 3;
    measured(format!("{:.2} × a·dt", worst), ok, format!("{done}; {pairs} samples of the new move"))
}

async fn servo_step(arm: &mut Arm) -> Outcome {
    use urmotion::api::grpc::pb;
    use urmotion::api::grpc::pb::motion_client::MotionClient;
    let mut motion = MotionClient::connect(format!("http://{}", arm.server.grpc)).await.unwrap();
    let (tx, rx) = tokio::sync::mpsc::channel(64);
    let command = |robot: &str| pb::ServoCommand {
        robot_id: robot.into(),
        target: Some(pb::servo_command::Target::JointVelocities(pb::JointVelocities {
            values: vec![0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
        })),
        deadman_ms: Some(200),
    };
    let from = arm.samples.len();
    tx.send(command(&arm.robot)).await.unwrap();
    let mut replies =
        motion.servo(tokio_stream::wrappers::ReceiverStream::new(rx)).await.unwrap().into_inner();
    // One command per reply until the commanded speed has reached 1 rad/s.
    loop {
        let state = replies.message().await.unwrap().unwrap().state.unwrap();
        if state.commanded_velocities[5] >= 1.0 - 1e-9 {
            break;
        }
        tx.send(command("")).await.unwrap();
    }
    let reached = arm
        .samples
        .first(from, Duration::from_secs(5), |s| numbers(&s["joints"]["commanded_velocity"])[5] >= 1.0 - 1e-9)
        .await
        .0;
    drop(tx);
    while let Ok(Some(_)) = replies.message().await {}
    let samples = &arm.samples.since(from)[..=reached - from];
    let pairs = samples.windows(2).filter(|w| w[1]["mode"] == "servoing").count();
    let worst = worst_step(arm, samples, |_, b| b["mode"] == "servoing");
    let ok = worst <= 1.0 + 1e-6 && pairs >= 3;
    measured(format!("{:.2} × a·dt", worst), ok, format!("1 rad/s reached after {pairs} samples"))
}

async fn fault_and_recovery(arm: &mut Arm) -> Outcome {
    let inject: Box<dyn Fn(&Arm)> = match arm.backend {
        Backend::Sim => {
            return Outcome::NotApplicable("the simulated arm has no fault to inject: it is the model");
        }
        Backend::UrCb3 | Backend::UrESeries => Box::new(|arm: &Arm| {
            assert!(arm.ur().dashboard("emulator protective_stop").starts_with("ok"));
        }),
        Backend::CoppeliaSim => Box::new(|arm: &Arm| {
            let Peer::CoppeliaSim(sim) = &arm.peer else { unreachable!() };
            let endpoint = sim.endpoint.clone();
            std::thread::spawn(move || {
                let mut api = urmotion::backend::coppeliasim::remote_api::RemoteApi::connect(
                    &endpoint,
                    Duration::from_secs(2),
                )
                .unwrap();
                api.call("emulator.stopFromGui", vec![]).unwrap();
            })
            .join()
            .unwrap();
        }),
    };
    let from = arm.samples.len();
    let (status, accepted) = arm.post("/moves", &relative([0.0, 0.2, 0.0], 3.0)).await;
    assert_eq!(status, 202, "{accepted}");
    arm.under_way(from, 0.5).await;
    inject(arm);
    let failed = arm.ended(&accepted["id"], Duration::from_secs(5)).await;
    let (fault, _) = arm.samples.first(from, Duration::from_secs(5), |s| s["mode"] == "fault").await;
    // A UR controller keeps reporting its joints in a protective stop: they must come to rest.
    // A stopped simulation does not advance, so its arm cannot move.
    let at_rest_after_fault = if arm.backend.is_ur() {
        let (_, rest) = at_rest(arm, fault).await;
        assert!(arm.ur().dashboard("unlock protective stop").contains("releasing"));
        largest(&rest["joints"]["velocity"]) < 1e-3
    } else {
        true
    };
    // The cause gone, one clear is enough (the recovery judges by the next controller package).
    let (status, answer) = arm.post("/clear_fault", &json!({})).await;
    assert_eq!(status, 200, "the fault did not clear: {answer}");
    let next = move_and_wait(arm, "/moves", relative([0.0, -0.1, 0.0], 1.5)).await;
    let error = next["final_position_error"].as_f64().unwrap_or(f64::INFINITY);
    let reason = failed["reason"].as_str().unwrap_or_default().to_owned();
    let ok = failed["phase"] == "failed"
        && !reason.is_empty()
        && at_rest_after_fault
        && next["phase"] == "succeeded"
        && error <= arm.tolerance("position");
    measured(format!("failed, cleared; next move {}", mm(error)), ok, format!("{reason}; next: {next}"))
}

async fn servo_deadman(arm: &mut Arm) -> Outcome {
    use urmotion::api::grpc::pb;
    use urmotion::api::grpc::pb::motion_client::MotionClient;
    let mut motion = MotionClient::connect(format!("http://{}", arm.server.grpc)).await.unwrap();
    let (tx, rx) = tokio::sync::mpsc::channel(64);
    let command = |robot: &str| pb::ServoCommand {
        robot_id: robot.into(),
        target: Some(pb::servo_command::Target::JointVelocities(pb::JointVelocities {
            values: vec![0.0, 0.0, 0.0, 0.0, 0.0, 0.3],
        })),
        deadman_ms: Some(100),
    };
    tx.send(command(&arm.robot)).await.unwrap();
    let mut replies =
        motion.servo(tokio_stream::wrappers::ReceiverStream::new(rx)).await.unwrap().into_inner();
    // One command per reply, until the arm has streamed for 0.3 s of session time.
    let first = replies.message().await.unwrap().unwrap().state.unwrap();
    let mut last = first.clone();
    while last.time < first.time + 0.3 || last.mode != "servoing" {
        tx.send(command("")).await.unwrap();
        last = replies.message().await.unwrap().unwrap().state.unwrap();
    }
    // Quiet from here on; the stream stays open. The last command went out after `last`.
    let from = arm.samples.len();
    let (_, rest) = arm
        .samples
        .first(from, Duration::from_secs(5), |s| {
            s["mode"] == "idle" && largest(&s["joints"]["velocity"]) < 1e-3
        })
        .await;
    let took = rest["time"].as_f64().unwrap() - last.time;
    // End the stream, and wait for the server to end its side: the arm is free again then.
    drop(tx);
    while let Ok(Some(_)) = replies.message().await {}
    let ok = took <= 0.1 + 0.2 + 3.0 * arm.dt() + 1e-9;
    measured(
        format!("{:.0} ms", took * 1e3),
        ok,
        format!("last reply at {} s, at rest at {}", last.time, rest["time"]),
    )
}

async fn tcp_honoured(arm: &mut Arm) -> Outcome {
    let tcp = [0.0, 0.0, 0.1, 0.0, 0.0, 0.0];
    let (status, answer) = arm.put("/tcp", &json!({"tcp": tcp})).await;
    assert_eq!(status, 200, "{answer}");
    let before = numbers(&arm.get("/state").await["pose"]["position"]);
    let from = arm.samples.len();
    // Up and back, away from the arm itself: the earlier scenarios leave the elbow folded, and
    // down and out would bring wrist 1 within the padding of the shoulder (docs/collision.md).
    let done = move_and_wait(arm, "/moves", relative([0.0, -0.05, 0.05], 1.5)).await;
    // Compared at rest (every joint speed exactly 0), so that the service's sample and the
    // controller's state, read at different moments, are of the same pose.
    let end = arm.idle(from).await;
    let (_, state) = arm
        .samples
        .first(end, Duration::from_secs(5), |s| {
            s["mode"] == "idle" && largest(&s["joints"]["velocity"]) == 0.0
        })
        .await;
    let pose = numbers(&state["pose"]["position"]);
    let target = [before[0], before[1] - 0.05, before[2] + 0.05];
    let reached = pose.iter().zip(target).map(|(p, t)| (p - t).powi(2)).sum::<f64>().sqrt();
    // The pose is the TCP's: the model's forward kinematics with that TCP say the same.
    let body = json!({"model": arm.info["model"], "joints": state["joints"]["position"], "tcp": tcp});
    let fk: Value = arm
        .client
        .post(arm.server.url("/v1/kinematics/forward"))
        .json(&body)
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let fk_off =
        numbers(&fk["pose"]["position"]).iter().zip(&pose).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    // Over RTDE the controller was given the TCP (set_tcp): its actual_TCP_pose is urmotion's.
    let controller_off = if arm.backend.is_ur() {
        let theirs = numbers(&arm.ur().state()["tcp_pose"]);
        Some((0..3).map(|i| (theirs[i] - pose[i]).abs()).fold(0.0, f64::max))
    } else {
        None
    };
    let (status, _) = arm.put("/tcp", &json!({"tcp": [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]})).await;
    assert_eq!(status, 200);
    let ok = done["phase"] == "succeeded"
        && reached <= arm.tolerance("position")
        && fk_off < 1e-9
        && controller_off.is_none_or(|off| off < 1e-6);
    let figure = match controller_off {
        Some(off) => format!("{}; controller's TCP pose {:.1e} m off", mm(reached), off),
        None => mm(reached),
    };
    measured(figure, ok, format!("{done}; FK off by {fk_off:.1e} m"))
}

async fn watchdog(arm: &mut Arm) -> Outcome {
    match arm.backend {
        Backend::Sim => {
            return Outcome::NotApplicable("the simulated arm lives in the service: it stops with it");
        }
        Backend::CoppeliaSim => {
            return Outcome::NotApplicable(
                "CoppeliaSim has no command watchdog; its joints hold the last position target (position-commanded), so the arm stops where the service left it",
            );
        }
        Backend::UrCb3 | Backend::UrESeries => {}
    }
    let from = arm.samples.len();
    let (status, accepted) = arm.post("/moves", &relative([0.0, 0.2, 0.0], 3.0)).await;
    assert_eq!(status, 202, "{accepted}");
    arm.under_way(from, 1.0).await;
    // The controller's time just before the kill (read from the controller, not from the
    // stream, which may lag on a loaded machine): the figure is an upper bound.
    let before = arm.ur().state();
    arm.server.kill();
    let last = before["timestamp"].as_f64().unwrap();
    let moving = largest(&before["qd"]);
    let deadline = std::time::Instant::now() + Duration::from_secs(5);
    let rest = loop {
        let state = arm.ur().state();
        if largest(&state["qd"]) == 0.0 {
            break state;
        }
        assert!(std::time::Instant::now() < deadline, "the arm kept moving: {state}");
    };
    let took = rest["timestamp"].as_f64().unwrap() - last;
    arm.restart_service().await;
    let ok = moving > 0.05 && took <= 0.2;
    measured(format!("{:.0} ms", took * 1e3), ok, format!("moving at {moving:.3} rad/s when killed; {rest}"))
}
