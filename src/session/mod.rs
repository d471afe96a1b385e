//! Robot sessions: one control-loop thread per robot, the move lifecycle and the state fan-out.
//!
//! A [`Session`] is the handle the API layers share. It validates and dry-runs a move before
//! anything moves ([`prediction`]), keeps the move book ([`moves`]), and talks to its
//! [`control_loop`] thread through a channel; the loop publishes every tick's
//! [`StateSample`] to a latest-value `watch` and a bounded `broadcast`.

pub mod clock;
pub mod control_loop;
pub mod error;
pub mod moves;
pub mod plan;
pub mod prediction;
mod relay;
pub mod safety;
pub mod sample;
pub mod servo;

use std::sync::mpsc;
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;

use tokio::sync::{broadcast, watch};

pub use error::SessionError;
pub use moves::{MoveEvent, MoveId, MoveKind, MovePhase, MoveRequest, MoveStatus, MoveTarget, Tolerance};
pub use prediction::Prediction;
pub use sample::{Mode, StateSample};

use self::clock::Pacer;
use self::control_loop::{ControlLoop, LoopCommand, Shared};
use self::moves::{MAX_DURATION, MAX_SETTLE_TIMEOUT, MOVE_HISTORY, MoveBook};
use crate::backend::Backend;
use crate::backend::guard::GuardedBackend;
use crate::kinematics::{Joints, forward};
use crate::metrics::Metrics;
use crate::model::RobotModel;

/// Samples a subscriber may fall behind before it starts skipping.
pub const SAMPLE_BUFFER: usize = 1024;
/// Lifecycle events a subscriber may fall behind before it starts skipping.
pub const EVENT_BUFFER: usize = 256;

/// How a session is set up.
#[derive(Debug, Clone)]
pub struct SessionConfig {
    /// Robot id (`ur10`).
    pub id: String,
    /// The model.
    pub model: RobotModel,
    /// Control rate (Hz); the model's cycle unless overridden.
    pub rate_hz: f64,
    /// How many times faster than real time the loop runs (1 in service; more in tests).
    pub time_scale: f64,
    /// Tracking-error bounds that abort a move.
    pub safety: safety::SafetyConfig,
    /// Run the control thread under SCHED_FIFO at this priority (1–99), if the OS allows it.
    pub rt_priority: Option<u8>,
}

/// What a robot session says about itself.
#[derive(Debug, Clone, PartialEq)]
pub struct SessionInfo {
    /// Robot id.
    pub id: String,
    /// Model name.
    pub model: &'static str,
    /// Backend kind.
    pub backend: &'static str,
    /// Control rate (Hz).
    pub rate_hz: f64,
    /// Session time per tick (s).
    pub dt: f64,
}

/// The shared handle of one robot session. Cheap to clone.
#[derive(Debug, Clone)]
pub struct Session {
    inner: Arc<Inner>,
}

#[derive(Debug)]
struct Inner {
    info: SessionInfo,
    model: RobotModel,
    shared: Arc<Shared>,
    commands: Mutex<mpsc::Sender<LoopCommand>>,
    state: watch::Receiver<StateSample>,
    thread: Mutex<Option<JoinHandle<()>>>,
    /// The Servo stream commanding the arm, if any, and the next stream number.
    servo: Mutex<(Option<u64>, u64)>,
    /// The safety bounds and limits it runs with.
    safety: safety::SafetyConfig,
    /// Move submissions per second (a flood of moves or dry runs is refused, not queued).
    submissions: governor::DefaultDirectRateLimiter,
}

impl Session {
    /// Starts the session's control loop on its own thread.
    pub fn spawn(
        config: SessionConfig,
        mut backend: Box<dyn Backend>,
        metrics: Arc<Metrics>,
    ) -> Result<Self, SessionError> {
        let dt = 1.0 / config.rate_hz;
        let q = backend.read().map_err(|e| SessionError::BackendFault { reason: e.to_string() })?.position;
        let initial = StateSample {
            time: 0.0,
            tick: 0,
            joints: q,
            joint_velocities: Joints::zeros(),
            commanded_velocities: Joints::zeros(),
            commanded_joints: q,
            pose: forward(&config.model, &q),
            desired: None,
            position_error: 0.0,
            orientation_error: 0.0,
            mode: Mode::Idle,
            current_move: None,
            loop_period: dt / config.time_scale,
            fault: None,
            clamped: false,
            backend_time: None,
        };
        let (state_tx, state_rx) = watch::channel(initial);
        let shared = Arc::new(Shared {
            book: Mutex::new(MoveBook::default()),
            state: state_tx,
            samples: broadcast::channel(SAMPLE_BUFFER).0,
            events: broadcast::channel(EVENT_BUFFER).0,
        });
        let info = SessionInfo {
            id: config.id.clone(),
            model: config.model.name(),
            backend: backend.kind(),
            rate_hz: config.rate_hz,
            dt,
        };
        let (tx, rx) = mpsc::channel();
        let pacer = Pacer::new(dt, config.time_scale, !backend.paces_loop());
        // Every command passes the joint limits, whatever the backend.
        let backend: Box<dyn Backend> = Box::new(GuardedBackend::new(backend, *config.model.limits(), dt));
        let label = crate::metrics::RobotLabel { robot: config.id.clone() };
        let publisher =
            relay::Publisher::spawn(shared.clone(), metrics.clone(), label, dt / config.time_scale).map_err(
                |e| SessionError::BackendFault { reason: format!("cannot start the relay thread: {e}") },
            )?;
        let control = ControlLoop::new(
            config.model,
            backend,
            dt,
            pacer,
            rx,
            &shared,
            metrics,
            config.id.clone(),
            config.safety,
            publisher,
        );
        let rt_priority = config.rt_priority;
        let thread = std::thread::Builder::new()
            .name(format!("control-{}", config.id))
            .spawn(move || {
                if let Some(priority) = rt_priority {
                    clock::raise_priority(priority);
                }
                control.run()
            })
            .map_err(|e| SessionError::BackendFault {
                reason: format!("cannot start the control thread: {e}"),
            })?;
        Ok(Self {
            inner: Arc::new(Inner {
                info,
                model: config.model,
                shared,
                commands: Mutex::new(tx),
                state: state_rx,
                thread: Mutex::new(Some(thread)),
                servo: Mutex::new((None, 0)),
                safety: config.safety,
                submissions: governor::RateLimiter::direct(governor::Quota::per_second(
                    std::num::NonZeroU32::new(config.safety.max_moves_per_second)
                        .unwrap_or(std::num::NonZeroU32::MIN),
                )),
            }),
        })
    }

    /// Id, model, backend and rate.
    pub fn info(&self) -> &SessionInfo {
        &self.inner.info
    }

    /// The robot model.
    pub fn model(&self) -> &RobotModel {
        &self.inner.model
    }

    /// The latest sample.
    pub fn state(&self) -> StateSample {
        self.inner.state.borrow().clone()
    }

    /// A receiver of the latest sample.
    pub fn watch_state(&self) -> watch::Receiver<StateSample> {
        self.inner.state.clone()
    }

    /// Every sample from now on; a receiver that falls [`SAMPLE_BUFFER`] behind skips.
    pub fn subscribe_samples(&self) -> broadcast::Receiver<StateSample> {
        self.inner.shared.samples.subscribe()
    }

    /// Every lifecycle event from now on.
    pub fn subscribe_events(&self) -> broadcast::Receiver<MoveEvent> {
        self.inner.shared.events.subscribe()
    }

    fn book(&self) -> MutexGuard<'_, MoveBook> {
        self.inner.shared.book.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
    }

    /// A move's record.
    pub fn move_status(&self, id: MoveId) -> Result<MoveStatus, SessionError> {
        self.book().get(id).cloned().ok_or_else(|| SessionError::MoveNotFound {
            robot: self.inner.info.id.clone(),
            id,
            kept: MOVE_HISTORY,
        })
    }

    /// The active move, if any.
    pub fn active_move(&self) -> Option<MoveStatus> {
        let book = self.book();
        book.active().and_then(|id| book.get(id).cloned())
    }

    /// The dry run: checks `request`, rolls it out from the current joints and says whether it
    /// would be accepted (the refusal a submission would get), moving nothing. The prediction and
    /// its verdict come from the same joints.
    pub fn dry_run(
        &self,
        request: &MoveRequest,
    ) -> Result<(Prediction, Result<(), SessionError>), SessionError> {
        self.admit()?;
        self.validate(request)?;
        let (model, q, dt) = (&self.inner.model, self.state().joints, self.inner.info.dt);
        let prediction = prediction::predict(model, request, &q, dt)?;
        let verdict = prediction::verdict(model, request, &q, dt, &prediction);
        Ok((prediction, verdict))
    }

    /// Validates, dry-runs and starts a move. With `preempt: false` a running move makes this
    /// [`SessionError::Busy`]; with `preempt: true` the running move ends `preempted` and this
    /// one starts from the arm's state at the next tick.
    pub fn start_move(&self, request: MoveRequest, preempt: bool) -> Result<MoveStatus, SessionError> {
        self.admit()?;
        let state = self.state();
        if let Some(reason) = &state.fault {
            return Err(SessionError::BackendFault { reason: reason.to_string() });
        }
        if self.servo_owner().is_some() {
            return Err(SessionError::Servoing);
        }
        if !preempt {
            if let Some(active) = self.book().active() {
                return Err(SessionError::Busy { active });
            }
        }
        self.validate(&request)?;
        prediction::check(&self.inner.model, &request, &state.joints, self.inner.info.dt)?;
        let kind = match request.target {
            MoveTarget::Pose { .. } => MoveKind::Cartesian,
            MoveTarget::Joints(_) => MoveKind::Joint,
        };
        // Check-and-accept under one lock, so two clients cannot both start a move.
        let mut book = self.book();
        if let (false, Some(active)) = (preempt, book.active()) {
            return Err(SessionError::Busy { active });
        }
        // Accepted now, after the dry run (which takes a while for a long move).
        let status = book.accept(kind, request, self.state().time);
        // `accepted` goes out before the loop can hear of the move (it needs the book's lock to
        // publish `running`), so every stream sees the phases in order.
        let _ = self.inner.shared.events.send(MoveEvent { status: status.clone() });
        self.send(LoopCommand::Start { id: status.id, request })?;
        drop(book);
        Ok(status)
    }

    /// Waits until move `id` has ended and returns its final record.
    pub async fn wait_for_end(&self, id: MoveId) -> Result<MoveStatus, SessionError> {
        let mut events = self.subscribe_events();
        loop {
            let status = self.move_status(id)?;
            if status.phase.is_terminal() {
                return Ok(status);
            }
            match events.recv().await {
                Ok(event) if event.status.id == id && event.status.phase.is_terminal() => {
                    return Ok(event.status);
                }
                Ok(_) | Err(broadcast::error::RecvError::Lagged(_)) => {}
                Err(broadcast::error::RecvError::Closed) => return Err(SessionError::ShutDown),
            }
        }
    }

    /// Brings the arm to rest (within [`control_loop::STOP_TIME`]) and ends the current move
    /// as `stopped`. Always accepted; returns the move it stops, if any.
    pub fn stop(&self) -> Result<Option<MoveId>, SessionError> {
        // A stop also ends any Servo stream's hold on the arm: its next command is refused.
        self.inner.servo.lock().unwrap_or_else(|p| p.into_inner()).0 = None;
        let active = self.book().active();
        self.send(LoopCommand::Stop)?;
        Ok(active)
    }

    /// Leaves `fault` once the backend can command the arm again (reconnected, controller
    /// program restarted, …). Not in fault: nothing to do. Otherwise the error says what still
    /// prevents it; the session stays in fault and nothing moves.
    pub async fn clear_fault(&self) -> Result<(), SessionError> {
        let (reply, answer) = tokio::sync::oneshot::channel();
        self.send(LoopCommand::ClearFault { reply })?;
        match answer.await {
            Ok(Ok(())) => {
                // Answer once the published state has left fault, so the caller sees it.
                let mut state = self.watch_state();
                let left = state.wait_for(|s| s.mode != Mode::Fault);
                let _ = tokio::time::timeout(std::time::Duration::from_secs(1), left).await;
                Ok(())
            }
            Ok(Err(e)) => Err(SessionError::FaultNotCleared { reason: e.to_string() }),
            Err(_) => Err(SessionError::ShutDown),
        }
    }

    /// The submission rate limit.
    fn admit(&self) -> Result<(), SessionError> {
        self.inner
            .submissions
            .check()
            .map_err(|_| SessionError::RateLimited { per_second: self.inner.safety.max_moves_per_second })
    }

    fn servo_owner(&self) -> Option<u64> {
        self.inner.servo.lock().unwrap_or_else(|p| p.into_inner()).0
    }

    /// Takes the arm for a Servo stream: refused while a move runs, another stream servos, or
    /// the robot is in fault. Returns the stream's token.
    pub fn begin_servo(&self) -> Result<u64, SessionError> {
        if let Some(reason) = &self.state().fault {
            return Err(SessionError::BackendFault { reason: reason.to_string() });
        }
        let book = self.book();
        if let Some(active) = book.active() {
            return Err(SessionError::Busy { active });
        }
        let mut servo = self.inner.servo.lock().unwrap_or_else(|p| p.into_inner());
        if servo.0.is_some() {
            return Err(SessionError::Servoing);
        }
        servo.1 += 1;
        servo.0 = Some(servo.1);
        drop(book);
        Ok(servo.1)
    }

    /// One servo command of the stream `token`.
    pub fn servo(
        &self,
        token: u64,
        target: servo::ServoTarget,
        deadman: std::time::Duration,
    ) -> Result<(), SessionError> {
        if self.servo_owner() != Some(token) {
            return Err(SessionError::Servoing);
        }
        if !target.is_finite() {
            return Err(SessionError::invalid("target", "every velocity must be a finite number"));
        }
        self.send(LoopCommand::Servo { target, deadman })
    }

    /// Ends the Servo stream `token`: the arm is brought to rest.
    pub fn end_servo(&self, token: u64) {
        let mut servo = self.inner.servo.lock().unwrap_or_else(|p| p.into_inner());
        if servo.0 == Some(token) {
            servo.0 = None;
            let _ = self.send(LoopCommand::Stop);
        }
    }

    /// Stops the arm, ends the loop and waits for its thread.
    pub fn shutdown(&self) {
        let _ = self.send(LoopCommand::Shutdown);
        let thread = self.inner.thread.lock().unwrap_or_else(|p| p.into_inner()).take();
        if let Some(thread) = thread {
            let _ = thread.join();
        }
    }

    fn send(&self, command: LoopCommand) -> Result<(), SessionError> {
        let sender = self.inner.commands.lock().unwrap_or_else(|p| p.into_inner());
        sender.send(command).map_err(|_| SessionError::ShutDown)
    }

    /// Checks every number of a request against the model, before any dry run.
    pub fn validate(&self, request: &MoveRequest) -> Result<(), SessionError> {
        validate_request(&self.inner.model, request)?;
        validate_gains_for_step(request, self.inner.info.dt)
    }
}

fn finite_in(field: &str, value: f64, lo: f64, hi: f64, unit: &str) -> Result<(), SessionError> {
    if value.is_finite() && value > lo && value <= hi {
        Ok(())
    } else {
        Err(SessionError::invalid(
            field,
            format!("must be a finite number in ({lo}, {hi}] {unit}, got {value}"),
        ))
    }
}

/// Checks that the gains suit a loop stepping `dt` seconds. Integrating `q̇` once a tick (the
/// seed's `q_{k+1} = q_k + q̇_k·dt`) shrinks the error by `1 − k·dt` a tick: past `k·dt = 1` it
/// overshoots, past 2 it grows without bound, so a gain is refused above `1/dt`.
pub fn validate_gains_for_step(request: &MoveRequest, dt: f64) -> Result<(), SessionError> {
    let g = request.gains;
    for (field, gain) in [("gains.kp", g.kp), ("gains.ko", g.ko)] {
        if gain * dt > 1.0 {
            return Err(SessionError::invalid(
                field,
                format!(
                    "{gain} 1/s is too high for this robot's loop at {:.0} Hz (dt = {dt} s): \
                     the joint update would overshoot; use at most 1/dt = {:.1} 1/s",
                    1.0 / dt,
                    1.0 / dt
                ),
            ));
        }
    }
    Ok(())
}

/// Checks a request's numbers, ranges and reach against `model`.
pub fn validate_request(model: &RobotModel, request: &MoveRequest) -> Result<(), SessionError> {
    finite_in("duration", request.duration, 0.0, MAX_DURATION, "s")?;
    if !(request.settle_timeout.is_finite() && (0.0..=MAX_SETTLE_TIMEOUT).contains(&request.settle_timeout)) {
        return Err(SessionError::invalid(
            "settle_timeout",
            format!("must be a finite number in [0, {MAX_SETTLE_TIMEOUT}] s, got {}", request.settle_timeout),
        ));
    }
    let g = request.gains;
    finite_in("gains.kp", g.kp, 0.0, 100.0, "1/s")?;
    finite_in("gains.ko", g.ko, 0.0, 100.0, "1/s")?;
    if !(g.damping.is_finite() && (0.0..=10.0).contains(&g.damping)) {
        return Err(SessionError::invalid(
            "gains.damping",
            format!("must be a finite number in [0, 10], got {}", g.damping),
        ));
    }
    let t = request.tolerance;
    finite_in("tolerance.position", t.position, 0.0, 1.0, "m")?;
    finite_in("tolerance.orientation", t.orientation, 0.0, std::f64::consts::PI, "rad")?;
    finite_in("tolerance.joint", t.joint, 0.0, std::f64::consts::PI, "rad")?;
    match request.target {
        MoveTarget::Pose { position, .. } => {
            if !position.iter().all(|x| x.is_finite()) {
                return Err(SessionError::invalid(
                    "target.position",
                    "must be three finite numbers [x, y, z] in metres",
                ));
            }
            let geometry = model.spec().geometry;
            let shoulder = nalgebra::Vector3::new(0.0, 0.0, geometry.d1);
            // No pose of the arm is farther from the shoulder than the sum of its links.
            let reach = geometry.a2.abs()
                + geometry.a3.abs()
                + geometry.d4.abs()
                + geometry.d5.abs()
                + geometry.d6.abs();
            let distance = (position - shoulder).norm();
            if distance > reach {
                return Err(SessionError::UnreachableTarget {
                    detail: format!(
                        "target.position is {distance:.3} m from the shoulder; no pose of the {} reaches farther than {reach:.3} m",
                        model.name()
                    ),
                });
            }
        }
        MoveTarget::Joints(q) => {
            let limits = model.limits();
            for j in 0..6 {
                if !q[j].is_finite() {
                    return Err(SessionError::invalid(
                        format!("joints[{j}]"),
                        "must be a finite number of radians",
                    ));
                }
                if !limits.contains_position(j, q[j]) {
                    let bound = if q[j] < limits.position_min[j] { "lower" } else { "upper" };
                    return Err(SessionError::JointLimit {
                        joint: j + 1,
                        bound,
                        limit: if bound == "lower" { limits.position_min[j] } else { limits.position_max[j] },
                        value: q[j],
                        time: request.duration,
                        min: limits.position_min[j],
                        max: limits.position_max[j],
                    });
                }
            }
        }
    }
    Ok(())
}
