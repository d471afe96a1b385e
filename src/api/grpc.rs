//! The gRPC face of the sessions (tonic): the `urmotion.v1.Motion` service, the standard health
//! service and server reflection (v1 and v1alpha). Same sessions, same validation, same error
//! codes as HTTP; a move started here shows on the HTTP streams and the reverse.
//!
//! Cancellation: cancelling a `Move`/`JointMove` call ends its feedback stream only; the move
//! goes on (call `Stop` to stop it). Ending a `Servo` stream, or going quiet on it for the
//! deadman time, brings the arm to rest.

use std::future::Future;
use std::pin::Pin;
use std::time::Duration;

use futures_util::Stream;
use nalgebra::Vector3;
use tokio::net::TcpListener;
use tokio::sync::mpsc;
use tokio_stream::wrappers::{ReceiverStream, TcpListenerStream};
use tonic::{Request, Response, Status, Streaming};

use super::error::{AppError, Problem};
use super::streams::{StreamItem, checked_rate, spawn_producer};
use super::wire::{self, MoveView, PoseView, PredictionView, RateQuery, StateView};
use super::{AppState, StreamPermit};
use crate::kinematics::Joints;
use crate::motion::Gains;
use crate::motion::target::{PoseInput, QuaternionInput};
use crate::session::servo::{DEFAULT_DEADMAN, MAX_DEADMAN, ServoTarget, TwistFrame};
use crate::session::{MoveRequest, MoveTarget, Session, SessionError, Tolerance};

/// The generated protobuf types and service traits.
#[allow(missing_docs, unreachable_pub, clippy::all, clippy::pedantic)]
pub mod pb {
    tonic::include_proto!("urmotion.v1");

    /// The encoded descriptor set of `motion.proto`, for server reflection.
    pub const FILE_DESCRIPTOR_SET: &[u8] =
        include_bytes!(concat!(env!("OUT_DIR"), "/urmotion_descriptor.bin"));
}

use pb::motion_server::{Motion, MotionServer};

/// The gRPC status of a problem: the same detail as HTTP, its `code` in the
/// `urmotion-code` metadata.
pub fn status_of(problem: &Problem) -> Status {
    let mut status = Status::new(problem.code.grpc(), problem.detail.clone());
    status
        .metadata_mut()
        .insert("urmotion-code", tonic::metadata::MetadataValue::from_static(problem.code.as_str()));
    status
}

impl From<AppError> for Status {
    fn from(e: AppError) -> Self {
        status_of(&e.problem())
    }
}

fn session_status(e: SessionError) -> Status {
    status_of(&Problem::from_session(&e))
}

fn invalid(field: &str, problem: impl Into<String>) -> Status {
    session_status(SessionError::invalid(field, problem))
}

fn fixed<const N: usize>(field: &str, values: &[f64]) -> Result<[f64; N], Status> {
    values.try_into().map_err(|_| invalid(field, format!("expected {N} numbers, got {}", values.len())))
}

fn pose_input(target: Option<pb::PoseInput>) -> Result<PoseInput, Status> {
    let target =
        target.ok_or_else(|| invalid("target", "missing; give a position and at most one orientation"))?;
    let position = fixed::<3>("target.position", &target.position)?;
    let mut input = PoseInput { position, rotation: None, quaternion: None, rotation_vector: None };
    match target.orientation {
        Some(pb::pose_input::Orientation::Rotation(r)) => {
            let v = fixed::<9>("target.rotation", &r.values)?;
            input.rotation = Some([[v[0], v[1], v[2]], [v[3], v[4], v[5]], [v[6], v[7], v[8]]]);
        }
        Some(pb::pose_input::Orientation::Quaternion(q)) => {
            input.quaternion = Some(QuaternionInput { w: q.w, x: q.x, y: q.y, z: q.z })
        }
        Some(pb::pose_input::Orientation::RotationVector(v)) => {
            input.rotation_vector = Some(fixed::<3>("target.rotation_vector", &v.values)?)
        }
        None => {}
    }
    Ok(input)
}

fn gains(g: Option<pb::Gains>) -> Gains {
    let d = Gains::default();
    g.map_or(d, |g| Gains {
        kp: g.kp.unwrap_or(d.kp),
        ko: g.ko.unwrap_or(d.ko),
        damping: g.damping.unwrap_or(d.damping),
    })
}

fn tolerance(t: Option<pb::Tolerance>) -> Tolerance {
    let d = Tolerance::default();
    t.map_or(d, |t| Tolerance {
        position: t.position.unwrap_or(d.position),
        orientation: t.orientation.unwrap_or(d.orientation),
        joint: t.joint.unwrap_or(d.joint),
    })
}

fn pose(p: &PoseView) -> pb::Pose {
    let q = &p.quaternion;
    pb::Pose {
        position: p.position.to_vec(),
        rotation: p.rotation.iter().flatten().copied().collect(),
        quaternion: Some(pb::Quaternion { w: q.w, x: q.x, y: q.y, z: q.z }),
        rotation_vector: p.rotation_vector.to_vec(),
    }
}

fn state(s: &StateView) -> pb::State {
    pb::State {
        robot: s.robot.clone(),
        time: s.time,
        tick: s.tick,
        mode: enum_name(&s.mode),
        joints: s.joints.position.to_vec(),
        joint_velocities: s.joints.velocity.to_vec(),
        commanded_velocities: s.joints.commanded_velocity.to_vec(),
        commanded_joints: s.joints.commanded_position.to_vec(),
        pose: Some(pose(&s.pose)),
        desired: s.desired.as_ref().map(pose),
        position_error: s.errors.position,
        orientation_error: s.errors.orientation,
        current_move: s
            .current_move
            .as_ref()
            .map(|m| pb::CurrentMove { id: m.id, phase: enum_name(&m.phase) }),
        loop_period: s.loop_period,
        fault: s.fault.clone(),
        clamped: s.clamped,
        backend_time: s.backend_time,
    }
}

/// The snake_case name serde gives an enum value.
fn enum_name<T: serde::Serialize>(value: &T) -> String {
    serde_json::to_value(value).ok().and_then(|v| v.as_str().map(str::to_owned)).unwrap_or_default()
}

fn move_status(m: &MoveView) -> pb::MoveStatus {
    pb::MoveStatus {
        id: m.id,
        robot: m.robot.clone(),
        kind: enum_name(&m.kind),
        phase: enum_name(&m.phase),
        ended: m.ended,
        duration: m.duration,
        accepted_at: m.accepted_at,
        started_at: m.started_at,
        ended_at: m.ended_at,
        final_position_error: m.final_position_error,
        final_orientation_error: m.final_orientation_error,
        final_joint_error: m.final_joint_error,
        reason: m.reason.clone(),
    }
}

fn prediction(p: &PredictionView) -> pb::Prediction {
    pb::Prediction {
        ok: p.ok,
        code: p.problem.as_ref().map(|x| x.code.as_str().to_owned()),
        detail: p.problem.as_ref().map(|x| x.detail.clone()),
        duration: p.duration,
        dt: p.dt,
        ticks: p.ticks as u64,
        path: p
            .path
            .iter()
            .map(|pt| pb::PathPoint {
                t: pt.t,
                joints: pt.joints.to_vec(),
                joint_velocities: pt.joint_velocities.to_vec(),
                position: pt.position.to_vec(),
            })
            .collect(),
        peak_joint_speed: p.peak_joint_speed.to_vec(),
        speed_limit: p.speed_limit.to_vec(),
        speed_margin: p.speed_margin.to_vec(),
        position_margin: p.position_margin.to_vec(),
        min_singular_value: p.min_singular_value,
        arrival_time: p.arrival_time,
        final_position_error: p.final_position_error,
        final_orientation_error: p.final_orientation_error,
        final_joint_error: p.final_joint_error,
        shortest_duration: p.problem.as_ref().and_then(|x| x.shortest_duration),
    }
}

type BoxStream<T> = Pin<Box<dyn Stream<Item = Result<T, Status>> + Send + 'static>>;

/// The `Motion` service over the shared sessions.
#[derive(Debug, Clone)]
pub struct MotionService {
    state: AppState,
}

impl MotionService {
    /// The service over `state`'s sessions.
    pub fn new(state: AppState) -> Self {
        Self { state }
    }

    fn robot(&self, id: &str) -> Result<Session, Status> {
        self.state.robot(id).map_err(Status::from)
    }

    /// The bearer token check of a call that changes state (`writes`) or only reads.
    fn authorize<T>(&self, request: &Request<T>, writes: bool) -> Result<(), Status> {
        let header = request.metadata().get("authorization").and_then(|v| v.to_str().ok());
        self.state.auth().check(header, writes).map_err(|e| Status::from(AppError::from(e)))
    }

    /// Runs a move and streams its feedback to its end.
    async fn run_move(
        &self,
        robot: String,
        request: MoveRequest,
        preempt: bool,
        dry_run: bool,
        rate: Option<f64>,
    ) -> Result<Response<BoxStream<pb::MoveFeedback>>, Status> {
        let session = self.robot(&robot)?;
        let rate = checked_rate(&RateQuery { rate }, &session).map_err(Status::from)?;
        if dry_run {
            let (p, verdict) = session.preview(request).await.map_err(session_status)?;
            let view = PredictionView::new(&p, verdict, session.model());
            let item =
                pb::MoveFeedback { kind: Some(pb::move_feedback::Kind::Prediction(prediction(&view))) };
            return Ok(Response::new(Box::pin(tokio_stream::once(Ok(item)))));
        }
        // Subscribe before the move starts, so no event of it is missed.
        let mut items =
            spawn_producer(&self.state, robot.clone(), session.clone(), rate, StreamPermit::uncounted());
        let status = session.submit(request, preempt).await.map_err(session_status)?;
        let id = status.id;
        let (tx, rx) = mpsc::channel(64);
        let accepted = MoveView::new(&robot, &status);
        tokio::spawn(async move {
            let first =
                pb::MoveFeedback { kind: Some(pb::move_feedback::Kind::Accepted(move_status(&accepted))) };
            if tx.send(Ok(first)).await.is_err() {
                return;
            }
            while let Some(item) = items.recv().await {
                let feedback = match item {
                    StreamItem::State(s) => match &s.current_move {
                        Some(m) if m.id == id => pb::move_feedback::Kind::Progress(pb::Progress {
                            time: s.time,
                            joints: s.joints.position.to_vec(),
                            joint_velocities: s.joints.velocity.to_vec(),
                            pose: Some(pose(&s.pose)),
                            desired: s.desired.as_ref().map(pose),
                            position_error: s.errors.position,
                            orientation_error: s.errors.orientation,
                            phase: enum_name(&m.phase),
                        }),
                        _ => continue,
                    },
                    StreamItem::Move(m) if m.id == id && m.ended => {
                        pb::move_feedback::Kind::Ended(move_status(&m))
                    }
                    StreamItem::Move(_) | StreamItem::Lagged { .. } => continue,
                };
                let ended = matches!(feedback, pb::move_feedback::Kind::Ended(_));
                // The client left: its stream ends, the move goes on.
                if tx.send(Ok(pb::MoveFeedback { kind: Some(feedback) })).await.is_err() || ended {
                    return;
                }
            }
            let _ = tx.send(Err(Status::unavailable("the server is shutting down"))).await;
        });
        Ok(Response::new(Box::pin(ReceiverStream::new(rx))))
    }
}

/// The HTTP kinematics body of a gRPC request (`model` defaults to `ur10` there too).
fn kinematics_body(r: pb::KinematicsRequest) -> Result<wire::KinematicsBody, Status> {
    Ok(wire::KinematicsBody {
        model: if r.model.is_empty() { "ur10".into() } else { r.model },
        joints: fixed::<6>("joints", &r.joints)?,
    })
}

fn servo_target(command: &pb::ServoCommand) -> Result<ServoTarget, Status> {
    match &command.target {
        Some(pb::servo_command::Target::Twist(t)) => Ok(ServoTarget::Twist {
            linear: Vector3::from(fixed::<3>("twist.linear", &t.linear)?),
            angular: Vector3::from(fixed::<3>("twist.angular", &t.angular)?),
            frame: if t.frame == pb::Frame::Tool as i32 { TwistFrame::Tool } else { TwistFrame::Base },
        }),
        Some(pb::servo_command::Target::JointVelocities(v)) => {
            Ok(ServoTarget::Joints(Joints::from(fixed::<6>("joint_velocities", &v.values)?)))
        }
        None => Err(invalid("target", "give a twist or joint_velocities")),
    }
}

#[tonic::async_trait]
impl Motion for MotionService {
    async fn list_robots(
        &self,
        request: Request<pb::ListRobotsRequest>,
    ) -> Result<Response<pb::ListRobotsResponse>, Status> {
        self.authorize(&request, false)?;
        let robots = self
            .state
            .robots()
            .map(|(id, s)| {
                let limits = s.model().limits();
                pb::Robot {
                    id: id.clone(),
                    model: s.info().model.to_owned(),
                    backend: s.info().backend.to_owned(),
                    rate_hz: s.info().rate_hz,
                    mode: enum_name(&s.state().mode),
                    speed_limits: limits.speed_max.to_vec(),
                    position_min: limits.position_min.to_vec(),
                    position_max: limits.position_max.to_vec(),
                }
            })
            .collect();
        Ok(Response::new(pb::ListRobotsResponse { robots }))
    }

    async fn get_state(&self, request: Request<pb::GetStateRequest>) -> Result<Response<pb::State>, Status> {
        self.authorize(&request, false)?;
        let id = request.into_inner().robot_id;
        let session = self.robot(&id)?;
        Ok(Response::new(state(&StateView::new(&id, &session.state()))))
    }

    type StreamStateStream = BoxStream<pb::State>;

    async fn stream_state(
        &self,
        request: Request<pb::StreamStateRequest>,
    ) -> Result<Response<Self::StreamStateStream>, Status> {
        self.authorize(&request, false)?;
        let permit = self.state.stream_permit(request.remote_addr().map(|a| a.ip()))?;
        let request = request.into_inner();
        let session = self.robot(&request.robot_id)?;
        let rate = checked_rate(&RateQuery { rate: request.rate }, &session).map_err(Status::from)?;
        let items = ReceiverStream::new(spawn_producer(&self.state, request.robot_id, session, rate, permit));
        let states = tokio_stream::StreamExt::filter_map(items, |item| match item {
            StreamItem::State(s) => Some(Ok(state(&s))),
            _ => None,
        });
        Ok(Response::new(Box::pin(states)))
    }

    type MoveStream = BoxStream<pb::MoveFeedback>;

    async fn r#move(&self, request: Request<pb::MoveRequest>) -> Result<Response<Self::MoveStream>, Status> {
        self.authorize(&request, true)?;
        let r = request.into_inner();
        // An unknown robot is NOT_FOUND whatever the target says.
        self.robot(&r.robot_id)?;
        let (position, rotation) =
            pose_input(r.target)?.validate("target").map_err(|e| session_status(e.into()))?;
        let request = MoveRequest {
            target: MoveTarget::Pose { position, rotation },
            duration: r.duration,
            gains: gains(r.gains),
            tolerance: tolerance(r.tolerance),
            settle_timeout: r.settle_timeout.unwrap_or(crate::session::moves::DEFAULT_SETTLE_TIMEOUT),
        };
        self.run_move(r.robot_id, request, r.preempt, r.dry_run, r.rate).await
    }

    type JointMoveStream = BoxStream<pb::MoveFeedback>;

    async fn joint_move(
        &self,
        request: Request<pb::JointMoveRequest>,
    ) -> Result<Response<Self::JointMoveStream>, Status> {
        self.authorize(&request, true)?;
        let r = request.into_inner();
        self.robot(&r.robot_id)?;
        let request = MoveRequest {
            target: MoveTarget::Joints(Joints::from(fixed::<6>("joints", &r.joints)?)),
            duration: r.duration,
            gains: gains(r.gains),
            tolerance: tolerance(r.tolerance),
            settle_timeout: r.settle_timeout.unwrap_or(crate::session::moves::DEFAULT_SETTLE_TIMEOUT),
        };
        self.run_move(r.robot_id, request, r.preempt, r.dry_run, r.rate).await
    }

    async fn stop(&self, request: Request<pb::StopRequest>) -> Result<Response<pb::StopResponse>, Status> {
        self.authorize(&request, true)?;
        let id = request.into_inner().robot_id;
        let session = self.robot(&id)?;
        let stopped_move = session.stop().map_err(session_status)?;
        Ok(Response::new(pb::StopResponse {
            robot: id,
            stopped_move,
            rest_within: crate::session::control_loop::STOP_TIME,
        }))
    }

    async fn clear_fault(
        &self,
        request: Request<pb::ClearFaultRequest>,
    ) -> Result<Response<pb::State>, Status> {
        self.authorize(&request, true)?;
        let id = request.into_inner().robot_id;
        let session = self.robot(&id)?;
        session.clear_fault().await.map_err(session_status)?;
        Ok(Response::new(state(&StateView::new(&id, &session.state()))))
    }

    async fn forward_kinematics(
        &self,
        request: Request<pb::KinematicsRequest>,
    ) -> Result<Response<pb::ForwardKinematicsResponse>, Status> {
        self.authorize(&request, false)?;
        let body = kinematics_body(request.into_inner())?;
        let axum::Json(view) =
            super::kinematics::forward(super::extract::ApiJson(body)).await.map_err(Status::from)?;
        Ok(Response::new(pb::ForwardKinematicsResponse {
            model: view.model,
            joints: view.joints.to_vec(),
            pose: Some(pose(&view.pose)),
        }))
    }

    async fn jacobian(
        &self,
        request: Request<pb::KinematicsRequest>,
    ) -> Result<Response<pb::JacobianResponse>, Status> {
        self.authorize(&request, false)?;
        let body = kinematics_body(request.into_inner())?;
        let axum::Json(view) =
            super::kinematics::jacobian(super::extract::ApiJson(body)).await.map_err(Status::from)?;
        Ok(Response::new(pb::JacobianResponse {
            model: view.model,
            joints: view.joints.to_vec(),
            jacobian: view.jacobian.iter().flatten().copied().collect(),
            singular_values: view.singular_values.to_vec(),
        }))
    }

    type ServoStream = BoxStream<pb::ServoFeedback>;

    async fn servo(
        &self,
        request: Request<Streaming<pb::ServoCommand>>,
    ) -> Result<Response<Self::ServoStream>, Status> {
        self.authorize(&request, true)?;
        let mut inbound = request.into_inner();
        let first = inbound
            .message()
            .await?
            .ok_or_else(|| invalid("robot_id", "the stream ended before its first message"))?;
        let robot = first.robot_id.clone();
        let session = self.robot(&robot)?;
        let deadman = match first.deadman_ms {
            Some(ms) => {
                let d = Duration::from_millis(u64::from(ms));
                if d.is_zero() || d > MAX_DEADMAN {
                    return Err(invalid(
                        "deadman_ms",
                        format!("must be in 1..={} ms", MAX_DEADMAN.as_millis()),
                    ));
                }
                d
            }
            None => DEFAULT_DEADMAN,
        };
        let target = servo_target(&first)?;
        let token = session.begin_servo().map_err(session_status)?;
        if let Err(e) = session.servo(token, target, deadman) {
            session.end_servo(token);
            return Err(session_status(e));
        }
        let (tx, rx) = mpsc::channel::<Result<pb::ServoFeedback, Status>>(64);
        // Inbound: every message sets the target; the end of the stream, an error or a bad
        // message brings the arm to rest.
        let inbound_session = session.clone();
        let error_tx = tx.clone();
        let inbound_done = tokio_util::sync::CancellationToken::new();
        let done = inbound_done.clone();
        tokio::spawn(async move {
            while let Ok(Some(command)) = inbound.message().await {
                let applied = servo_target(&command)
                    .and_then(|t| inbound_session.servo(token, t, deadman).map_err(session_status));
                if let Err(status) = applied {
                    let _ = error_tx.send(Err(status)).await;
                    break;
                }
            }
            inbound_session.end_servo(token);
            done.cancel();
        });
        // Outbound: state at 50 Hz with the clamp flag, until the inbound side is done.
        let rate = checked_rate(&RateQuery { rate: Some(50.0) }, &session).map_err(Status::from)?;
        let mut items = spawn_producer(&self.state, robot, session, rate, StreamPermit::uncounted());
        tokio::spawn(async move {
            loop {
                tokio::select! {
                    _ = inbound_done.cancelled() => break,
                    item = items.recv() => match item {
                        Some(StreamItem::State(s)) => {
                            let feedback = pb::ServoFeedback { clamped: s.clamped, state: Some(state(&s)) };
                            if tx.send(Ok(feedback)).await.is_err() {
                                break;
                            }
                        }
                        Some(_) => {}
                        None => break,
                    },
                }
            }
        });
        Ok(Response::new(Box::pin(ReceiverStream::new(rx))))
    }
}

/// Serves the `Motion` service, health and reflection on `listener` until `shutdown`.
pub async fn serve_grpc(
    listener: TcpListener,
    state: AppState,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> Result<(), tonic::transport::Error> {
    serve_grpc_tls(listener, state, shutdown, None).await
}

/// [`serve_grpc`], over TLS when an identity is given.
pub async fn serve_grpc_tls(
    listener: TcpListener,
    state: AppState,
    shutdown: impl Future<Output = ()> + Send + 'static,
    identity: Option<&super::tls::TlsIdentity>,
) -> Result<(), tonic::transport::Error> {
    let (health_reporter, health) = tonic_health::server::health_reporter();
    health_reporter.set_serving::<MotionServer<MotionService>>().await;
    let reflection_v1 = tonic_reflection::server::Builder::configure()
        .register_encoded_file_descriptor_set(pb::FILE_DESCRIPTOR_SET)
        .register_encoded_file_descriptor_set(tonic_health::pb::FILE_DESCRIPTOR_SET)
        .build_v1()
        .map_err(|e| {
            tracing::error!(%e, "reflection v1");
            e
        });
    let reflection_v1alpha = tonic_reflection::server::Builder::configure()
        .register_encoded_file_descriptor_set(pb::FILE_DESCRIPTOR_SET)
        .register_encoded_file_descriptor_set(tonic_health::pb::FILE_DESCRIPTOR_SET)
        .build_v1alpha();
    let token = state.shutdown().clone();
    let mut builder = tonic::transport::Server::builder();
    if let Some(identity) = identity {
        let identity = tonic::transport::Identity::from_pem(&identity.cert_pem, &identity.key_pem);
        builder = builder.tls_config(tonic::transport::ServerTlsConfig::new().identity(identity))?;
    }
    let mut router = builder.add_service(health).add_service(MotionServer::new(MotionService::new(state)));
    if let Ok(v1) = reflection_v1 {
        router = router.add_service(v1);
    }
    if let Ok(v1alpha) = reflection_v1alpha {
        router = router.add_service(v1alpha);
    }
    router
        .serve_with_incoming_shutdown(TcpListenerStream::new(listener), async move {
            shutdown.await;
            token.cancel();
        })
        .await
}
