//! The emulated simulator: clock, joints following their targets, per-client stepping, and
//! the remote API's calls with CoppeliaSim's reply shapes (docs/protocols.md, CoppeliaSim §5, §8, §11).
//!
//! No I/O and no wall clock inside: the server hands each request in with the time it came,
//! a ticker calls [`Simulation::free_run`] when no client steps.

use std::collections::HashMap;
use std::time::{Duration, Instant};

use ciborium::Value;

use super::scene::{Kind, Scene};
use crate::backend::coppeliasim::message::{END, EXECUTED, Reply, WAIT, as_f64, as_i64, as_text, field};
use crate::kinematics::{Joints, forward};
use crate::model::RobotModel;

/// `sim.simulation_stopped`.
pub const STOPPED: i64 = 0;
/// `sim.simulation_paused`.
pub const PAUSED: i64 = 8;
/// `sim.simulation_advancing_running`.
pub const RUNNING: i64 = 17;

/// How the simulator is set up.
#[derive(Debug, Clone, PartialEq)]
pub struct SimulationConfig {
    /// Simulation time step (s).
    pub dt: f64,
    /// Time constant of the joints' first-order lag toward their targets (s); 0: reached in
    /// one step.
    pub lag: f64,
    /// Wall-clock pacing: 1 real time, 0 as fast as the clients step.
    pub speed: f64,
    /// Start joints (rad), restored on every stop.
    pub initial: Joints,
}

#[derive(Debug, Clone)]
struct Client {
    level: u32,
    /// The pass count when its `sim.step` came in, while it waits.
    stepping_since: Option<u64>,
    last_seen: Instant,
    timeout: Duration,
}

/// The simulator.
#[derive(Debug)]
pub struct Simulation {
    scene: Scene,
    model: RobotModel,
    config: SimulationConfig,
    state: i64,
    time: f64,
    passes: u64,
    last_pass: Option<Instant>,
    q: Joints,
    target: Joints,
    clients: HashMap<String, Client>,
    /// `emulator.freeze`: do not answer until then.
    frozen_until: Option<Instant>,
}

fn f(x: f64) -> Value {
    Value::Float(x)
}

fn int(x: i64) -> Value {
    Value::Integer(x.into())
}

/// The functions `zmqRemoteApi.info("sim")` lists.
const FUNCTIONS: [&str; 16] = [
    "getObject",
    "getJointPosition",
    "setJointPosition",
    "getJointTargetPosition",
    "setJointTargetPosition",
    "getSimulationTime",
    "getSimulationTimeStep",
    "getSimulationState",
    "startSimulation",
    "pauseSimulation",
    "stopSimulation",
    "setStepping",
    "step",
    "getObjectPose",
    "getObjectMatrix",
    "getObjectAlias",
];

/// The constants `zmqRemoteApi.info("sim")` lists (sim-1 values).
const CONSTANTS: [(&str, i64); 11] = [
    ("simulation_stopped", 0),
    ("simulation_paused", 8),
    ("simulation_advancing", 16),
    ("simulation_advancing_firstafterstop", 16),
    ("simulation_advancing_running", 17),
    ("simulation_advancing_lastbeforepause", 19),
    ("simulation_advancing_firstafterpause", 20),
    ("simulation_advancing_abouttostop", 21),
    ("simulation_advancing_lastbeforestop", 22),
    ("handle_world", -1),
    ("handle_parent", -11),
];

impl Simulation {
    /// A stopped simulation of `scene`; the tip pose comes from `model`'s kinematics.
    pub fn new(scene: Scene, model: RobotModel, config: SimulationConfig) -> Self {
        Self {
            scene,
            model,
            q: config.initial,
            target: config.initial,
            config,
            state: STOPPED,
            time: 0.0,
            passes: 0,
            last_pass: None,
            clients: HashMap::new(),
            frozen_until: None,
        }
    }

    /// Simulation time (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// The joints (rad).
    pub fn joints(&self) -> Joints {
        self.q
    }

    /// `sim.getSimulationState`.
    pub fn state(&self) -> i64 {
        self.state
    }

    /// Until when the server must not answer (`emulator.freeze`).
    pub fn frozen_until(&self) -> Option<Instant> {
        self.frozen_until
    }

    fn running(&self) -> bool {
        self.state & 0x10 != 0
    }

    fn forget_silent_clients(&mut self, now: Instant) {
        self.clients.retain(|_, c| now.duration_since(c.last_seen) <= c.timeout);
    }

    fn stepping_clients(&self) -> impl Iterator<Item = &Client> {
        self.clients.values().filter(|c| c.level > 0)
    }

    /// One simulation pass: joints move toward their targets, time advances by dt.
    fn advance(&mut self, now: Instant) {
        let dt = self.config.dt;
        let alpha = if self.config.lag > 0.0 { 1.0 - (-dt / self.config.lag).exp() } else { 1.0 };
        let limits = *self.model.limits();
        for i in 0..6 {
            let step = ((self.target[i] - self.q[i]) * alpha)
                .clamp(-limits.speed_max[i] * dt, limits.speed_max[i] * dt);
            self.q[i] = (self.q[i] + step).clamp(limits.position_min[i], limits.position_max[i]);
        }
        self.time += dt;
        self.passes += 1;
        self.last_pass = Some(now);
    }

    /// Whether the wall clock allows the next pass (`speed` 1 paces at real time).
    fn pace_allows(&self, now: Instant) -> bool {
        match (self.config.speed > 0.0, self.last_pass) {
            (true, Some(last)) => {
                now.duration_since(last).as_secs_f64() >= self.config.dt / self.config.speed
            }
            _ => true,
        }
    }

    /// Called by the ticker: without stepping clients a running simulation advances freely.
    pub fn free_run(&mut self, now: Instant) {
        self.forget_silent_clients(now);
        if self.running() && self.stepping_clients().next().is_none() && self.pace_allows(now) {
            self.advance(now);
        }
    }

    fn stop(&mut self, reset_levels: bool) {
        self.state = STOPPED;
        self.time = 0.0;
        // CoppeliaSim restores the scene's initial state on stop.
        self.q = self.config.initial;
        self.target = self.config.initial;
        if reset_levels {
            self.clients.values_mut().for_each(|c| c.level = 0);
        }
    }

    fn joint_index(&self, handle: Option<&Value>) -> Result<usize, String> {
        let handle = handle.and_then(as_i64).ok_or("argument 1: a handle is an integer")?;
        match self.scene.object(handle).map(|o| o.kind) {
            Some(Kind::Joint(i)) => Ok(i),
            Some(_) => Err(format!("object {handle} is not a joint")),
            None => Err("object does not exist.".into()),
        }
    }

    fn info(&self, name: &str) -> Value {
        let entries: Vec<(Value, Value)> = match name {
            "sim" => FUNCTIONS
                .iter()
                .map(|n| {
                    (
                        Value::Text((*n).into()),
                        Value::Map(vec![(Value::Text("func".into()), Value::Map(vec![]))]),
                    )
                })
                .chain(CONSTANTS.iter().map(|(n, v)| {
                    (Value::Text((*n).into()), Value::Map(vec![(Value::Text("const".into()), int(*v))]))
                }))
                .collect(),
            _ => return Value::Array(vec![Value::Null]),
        };
        Value::Map(entries)
    }

    fn tip_pose(&self) -> (nalgebra::Vector3<f64>, nalgebra::UnitQuaternion<f64>) {
        let pose = forward(&self.model, &self.q);
        (pose.position, nalgebra::UnitQuaternion::from_rotation_matrix(&pose.rotation))
    }

    /// Answers one request from client `uuid` at `now`.
    pub fn handle(
        &mut self,
        uuid: &str,
        timeout: Option<u64>,
        func: &str,
        args: &[Value],
        now: Instant,
    ) -> Reply {
        self.forget_silent_clients(now);
        let client = self.clients.entry(uuid.to_owned()).or_insert_with(|| Client {
            level: 0,
            stepping_since: None,
            last_seen: now,
            timeout: Duration::from_secs(timeout.unwrap_or(600)),
        });
        client.last_seen = now;
        match self.call(uuid, func, args, now) {
            Outcome::Done(Ok(values)) => Reply::Ret(values),
            Outcome::Done(Err(message)) => Reply::Err(message),
            Outcome::Wait => Reply::Func { name: WAIT.into(), args: vec![] },
        }
    }

    fn call(&mut self, uuid: &str, func: &str, args: &[Value], now: Instant) -> Outcome {
        let arg = |i: usize| args.get(i);
        let number = |i: usize| args.get(i).and_then(as_f64);
        let result: Result<Vec<Value>, String> = match func {
            "zmqRemoteApi.require" => match arg(0).and_then(as_text).as_deref() {
                Some("sim") => Ok(vec![]),
                Some(other) => Err(format!("module '{other}' not found")),
                None => Err("require: the module name is a string".into()),
            },
            "zmqRemoteApi.info" => Ok(vec![self.info(&arg(0).and_then(as_text).unwrap_or_default())]),
            END => {
                self.clients.remove(uuid);
                Ok(vec![])
            }
            "sim.getObject" => {
                let path = arg(0).and_then(as_text).unwrap_or_default();
                let options = arg(1);
                let index = options.and_then(|o| field(o, "index")).and_then(as_i64);
                let no_error =
                    options.and_then(|o| field(o, "noError")).is_some_and(|v| matches!(v, Value::Bool(true)));
                match self.scene.find(&path, index) {
                    Some(handle) => Ok(vec![int(handle)]),
                    None if no_error => Ok(vec![int(-1)]),
                    None => Err(format!(
                        "object does not exist, or alias/path is ill formatted. (in function 'sim.getObject') path: {path}"
                    )),
                }
            }
            "sim.getObjectAlias" => match arg(0).and_then(as_i64).and_then(|h| self.scene.object(h)) {
                Some(o) => Ok(vec![Value::Text(o.alias.clone())]),
                None => Err("object does not exist.".into()),
            },
            "sim.getJointPosition" => self.joint_index(arg(0)).map(|i| vec![f(self.q[i])]),
            "sim.getJointTargetPosition" => self.joint_index(arg(0)).map(|i| vec![f(self.target[i])]),
            "sim.setJointTargetPosition" => match (self.joint_index(arg(0)), number(1)) {
                (Ok(i), Some(target)) if target.is_finite() => {
                    self.target[i] = target;
                    Ok(vec![])
                }
                (Err(e), _) => Err(e),
                _ => Err("argument 2: the target position is a finite number".into()),
            },
            "sim.setJointPosition" => match (self.joint_index(arg(0)), number(1)) {
                (Ok(i), Some(q)) if q.is_finite() => {
                    self.q[i] = q;
                    Ok(vec![])
                }
                (Err(e), _) => Err(e),
                _ => Err("argument 2: the position is a finite number".into()),
            },
            "sim.getSimulationTime" => Ok(vec![f(self.time)]),
            "sim.getSimulationTimeStep" => Ok(vec![f(self.config.dt)]),
            "sim.getSimulationState" => Ok(vec![int(self.state)]),
            "sim.startSimulation" => {
                self.state = RUNNING;
                Ok(vec![])
            }
            "sim.pauseSimulation" => {
                if self.running() {
                    self.state = PAUSED;
                }
                Ok(vec![])
            }
            // A stop through the remote API resets every client's stepping level (§5).
            "sim.stopSimulation" => {
                self.stop(true);
                Ok(vec![])
            }
            "sim.setStepping" => {
                let enable = matches!(arg(0), Some(Value::Bool(true)));
                let previous = self.clients.get(uuid).map_or(0, |c| c.level);
                if let Some(client) = self.clients.get_mut(uuid) {
                    client.level = if enable { previous + 1 } else { previous.saturating_sub(1) };
                }
                Ok(vec![int(i64::from(previous))])
            }
            "sim.step" => {
                let passes = self.passes;
                if let Some(client) = self.clients.get_mut(uuid) {
                    client.stepping_since = Some(passes);
                }
                // Always at least one wait round trip: a client must loop until the final ret.
                return Outcome::Wait;
            }
            EXECUTED => return self.continue_step(uuid, now),
            "sim.getObjectPose" => {
                match arg(0).and_then(as_i64).and_then(|h| self.scene.object(h)).map(|o| o.kind) {
                    Some(Kind::Tip) => {
                        let (p, q) = self.tip_pose();
                        Ok(vec![Value::Array(vec![f(p.x), f(p.y), f(p.z), f(q.i), f(q.j), f(q.k), f(q.w)])])
                    }
                    Some(Kind::Shape) if arg(0).and_then(as_i64) == self.scene.find("/UR10", None) => {
                        Ok(vec![Value::Array(vec![f(0.0), f(0.0), f(0.0), f(0.0), f(0.0), f(0.0), f(1.0)])])
                    }
                    Some(_) => Err("the emulator gives the pose of the robot's base and tip only".into()),
                    None => Err("object does not exist.".into()),
                }
            }
            "sim.getObjectMatrix" => {
                match arg(0).and_then(as_i64).and_then(|h| self.scene.object(h)).map(|o| o.kind) {
                    Some(Kind::Tip) => {
                        let pose = forward(&self.model, &self.q);
                        let (r, p) = (pose.rotation.matrix(), pose.position);
                        let m: Vec<Value> = (0..3)
                            .flat_map(|row| [f(r[(row, 0)]), f(r[(row, 1)]), f(r[(row, 2)]), f(p[row])])
                            .collect();
                        Ok(vec![Value::Array(m)])
                    }
                    Some(_) => Err("the emulator gives the matrix of the robot's tip only".into()),
                    None => Err("object does not exist.".into()),
                }
            }
            // Fault switches: no CoppeliaSim has these.
            "emulator.stopFromGui" => {
                self.stop(false);
                Ok(vec![])
            }
            "emulator.pauseFromGui" => {
                self.state = PAUSED;
                Ok(vec![])
            }
            "emulator.freeze" => {
                let ms =
                    number(0).filter(|ms| ms.is_finite() && *ms >= 0.0 && *ms <= 60_000.0).unwrap_or(0.0);
                self.frozen_until = Some(now + Duration::from_secs_f64(ms / 1000.0));
                Ok(vec![])
            }
            "emulator.state" => Ok(vec![Value::Map(vec![
                (Value::Text("time".into()), f(self.time)),
                (Value::Text("state".into()), int(self.state)),
                (Value::Text("passes".into()), int(self.passes as i64)),
                (Value::Text("joints".into()), Value::Array(self.q.iter().map(|x| f(*x)).collect())),
                (Value::Text("targets".into()), Value::Array(self.target.iter().map(|x| f(*x)).collect())),
                (Value::Text("stepping_clients".into()), int(self.stepping_clients().count() as i64)),
            ])]),
            other => Err(format!("No such function: {other}")),
        };
        Outcome::Done(result)
    }

    /// A client answered a wait: its step is done once a pass has run since it asked.
    fn continue_step(&mut self, uuid: &str, now: Instant) -> Outcome {
        let Some(since) = self.clients.get(uuid).and_then(|c| c.stepping_since) else {
            // An `_*executed*_` with nothing pending (a callback answer): nothing to do.
            return Outcome::Done(Ok(vec![]));
        };
        let finish = |s: &mut Self| {
            if let Some(c) = s.clients.get_mut(uuid) {
                c.stepping_since = None;
            }
            Outcome::Done(Ok(vec![]))
        };
        // Stopped or paused: one wait round trip, nothing advances.
        if !self.running() {
            return finish(self);
        }
        if self.passes > since {
            return finish(self);
        }
        let stepping: Vec<&Client> = self.stepping_clients().collect();
        // Every stepping client must have asked for this pass; a non-stepping client waits
        // for the next free-running pass.
        let all_asked = !stepping.is_empty() && stepping.iter().all(|c| c.stepping_since.is_some());
        if all_asked && self.pace_allows(now) {
            self.advance(now);
            return finish(self);
        }
        Outcome::Wait
    }
}

/// What a call comes to.
#[derive(Debug)]
enum Outcome {
    /// Answered: `ret` or `err`.
    Done(Result<Vec<Value>, String>),
    /// Not done yet: answer `_*wait*_`.
    Wait,
}

#[cfg(test)]
mod tests {
    use super::super::scene::SceneKind;
    use super::*;

    fn simulation(dt: f64, lag: f64) -> Simulation {
        let config = SimulationConfig { dt, lag, speed: 0.0, initial: Joints::zeros() };
        Simulation::new(Scene::new(SceneKind::Ur10), RobotModel::named("ur10-coppeliasim").unwrap(), config)
    }

    fn ret(reply: Reply) -> Vec<Value> {
        match reply {
            Reply::Ret(v) => v,
            other => panic!("not a ret: {other:?}"),
        }
    }

    /// `sim.step` with its wait handshake, as a client runs it; returns the rounds it took.
    fn step(sim: &mut Simulation, uuid: &str) -> usize {
        let now = Instant::now();
        let mut reply = sim.handle(uuid, None, "sim.step", &[], now);
        let mut rounds = 0;
        while let Reply::Func { .. } = reply {
            rounds += 1;
            assert!(rounds < 100);
            reply = sim.handle(uuid, None, EXECUTED, &[], now);
        }
        rounds
    }

    #[test]
    fn a_stepping_client_advances_one_dt_per_step_and_the_joints_follow_their_targets() {
        let mut sim = simulation(0.05, 0.0);
        let now = Instant::now();
        assert_eq!(
            ret(sim.handle("a", Some(600), "sim.setStepping", &[Value::Bool(true)], now)),
            vec![int(0)]
        );
        sim.handle("a", None, "sim.startSimulation", &[], now);
        let j = ret(sim.handle(
            "a",
            None,
            "sim.getObject",
            &[Value::Text("/UR10/joint".into()), Value::Map(vec![(Value::Text("index".into()), int(1))])],
            now,
        ));
        sim.handle("a", None, "sim.setJointTargetPosition", &[j[0].clone(), f(0.05)], now);
        assert!(step(&mut sim, "a") >= 1, "at least one wait");
        assert!((sim.time() - 0.05).abs() < 1e-15);
        assert!((sim.joints()[1] - 0.05).abs() < 1e-15, "no lag: reached in one pass");
        for _ in 0..9 {
            step(&mut sim, "a");
        }
        assert!((sim.time() - 0.5).abs() < 1e-12);
        // Free running is off while a client steps.
        sim.free_run(Instant::now());
        assert!((sim.time() - 0.5).abs() < 1e-12);
    }

    #[test]
    fn a_lag_and_the_speed_limit_slow_the_joints() {
        let mut sim = simulation(0.05, 0.1);
        let now = Instant::now();
        sim.handle("a", None, "sim.setStepping", &[Value::Bool(true)], now);
        sim.handle("a", None, "sim.startSimulation", &[], now);
        sim.handle(
            "a",
            None,
            "sim.setJointTargetPosition",
            &[int(sim.scene.joint(0).unwrap()), f(0.05)],
            now,
        );
        step(&mut sim, "a");
        let expected = 0.05 * (1.0 - (-0.5f64).exp());
        assert!((sim.joints()[0] - expected).abs() < 1e-12);
        sim.handle(
            "a",
            None,
            "sim.setJointTargetPosition",
            &[int(sim.scene.joint(0).unwrap()), f(10.0)],
            now,
        );
        step(&mut sim, "a");
        let limit = 120f64.to_radians() * 0.05;
        assert!((sim.joints()[0] - expected - limit).abs() < 1e-12, "at most the speed limit per pass");
    }

    #[test]
    fn two_stepping_clients_advance_together_and_a_stop_resets_time_joints_and_levels() {
        let mut sim = simulation(0.01, 0.0);
        let now = Instant::now();
        for c in ["a", "b"] {
            sim.handle(c, None, "sim.setStepping", &[Value::Bool(true)], now);
        }
        sim.handle("a", None, "sim.startSimulation", &[], now);
        // a asks; the pass waits for b.
        assert!(matches!(sim.handle("a", None, "sim.step", &[], now), Reply::Func { .. }));
        assert!(matches!(sim.handle("a", None, EXECUTED, &[], now), Reply::Func { .. }));
        assert_eq!(sim.time(), 0.0);
        step(&mut sim, "b");
        assert!(matches!(sim.handle("a", None, EXECUTED, &[], now), Reply::Ret(_)));
        assert!((sim.time() - 0.01).abs() < 1e-15);
        sim.handle("a", None, "sim.setJointPosition", &[int(sim.scene.joint(2).unwrap()), f(1.0)], now);
        sim.handle("b", None, "sim.stopSimulation", &[], now);
        assert_eq!((sim.time(), sim.joints()[2], sim.state()), (0.0, 0.0, STOPPED));
        assert_eq!(
            ret(sim.handle("a", None, "sim.setStepping", &[Value::Bool(true)], now)),
            vec![int(0)],
            "levels were reset"
        );
        // Stopped: a step is one wait round trip and nothing advances.
        assert_eq!(step(&mut sim, "a"), 1);
        assert_eq!(sim.time(), 0.0);
    }

    #[test]
    fn errors_come_as_err_replies() {
        let mut sim = simulation(0.05, 0.0);
        let now = Instant::now();
        let missing = sim.handle("a", None, "sim.getObject", &[Value::Text("/UR5".into())], now);
        assert!(matches!(missing, Reply::Err(ref e) if e.contains("does not exist")), "{missing:?}");
        let quiet = sim.handle(
            "a",
            None,
            "sim.getObject",
            &[
                Value::Text("/UR5".into()),
                Value::Map(vec![(Value::Text("noError".into()), Value::Bool(true))]),
            ],
            now,
        );
        assert_eq!(ret(quiet), vec![int(-1)]);
        assert_eq!(
            sim.handle("a", None, "sim.nope", &[], now),
            Reply::Err("No such function: sim.nope".into())
        );
        let base = sim.scene.find("/UR10", None).unwrap();
        assert!(matches!(sim.handle("a", None, "sim.getJointPosition", &[int(base)], now), Reply::Err(_)));
        assert!(matches!(
            sim.handle("a", None, "zmqRemoteApi.require", &[Value::Text("simIK".into())], now),
            Reply::Err(_)
        ));
    }
}
