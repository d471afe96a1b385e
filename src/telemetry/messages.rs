//! From what the sessions publish to the messages of every channel: one place that decides
//! what goes on which channel, at which log time, shared by the recorder and the Foxglove face
//! (so a recording and a live view carry the same thing).

use std::collections::BTreeMap;
use std::sync::Arc;

use bytes::Bytes;

use super::channels::{self, Kind, TF_RATE};
use super::scene;
use crate::kinematics::EffectorPose;
use crate::session::{MovePhase, Session, TapItem, Tapped};

/// One message for one channel.
#[derive(Debug, Clone)]
pub struct Outgoing {
    /// The robot.
    pub robot: Arc<str>,
    /// The channel.
    pub kind: Kind,
    /// Log time (ns): the arm's clock ([`channels::log_time`]).
    pub log_time: u64,
    /// The encoded message.
    pub data: Bytes,
}

#[derive(Debug, Default)]
struct RobotClock {
    /// Log time of the latest sample (events take it: they follow the tick they happened in).
    latest: u64,
    /// Log time of the latest frame transforms.
    transforms: Option<u64>,
    /// The pose at the latest sample (a new move's path starts there).
    pose: Option<EffectorPose>,
    /// The scene's objects drawn last, by name (a later scene without one deletes it).
    objects: Vec<String>,
}

impl RobotClock {
    /// The objects drawn before and not in `scene`; `scene`'s are drawn from now on.
    fn redraw(&mut self, scene: &crate::collision::Scene) -> Vec<String> {
        let gone =
            self.objects.iter().filter(|n| !scene.objects().iter().any(|o| &o.name == *n)).cloned().collect();
        self.objects = scene.objects().iter().map(|o| o.name.clone()).collect();
        gone
    }
}

/// Turns tapped items into messages.
#[derive(Debug)]
pub struct MessageMaker {
    sessions: BTreeMap<String, Session>,
    clocks: BTreeMap<String, RobotClock>,
}

impl MessageMaker {
    /// For these sessions.
    pub fn new(sessions: BTreeMap<String, Session>) -> Self {
        Self { sessions, clocks: BTreeMap::new() }
    }

    /// What a reader gets first: each arm drawn, and the objects of its scene.
    pub fn opening(&mut self) -> Vec<Outgoing> {
        let mut out = Vec::with_capacity(2 * self.sessions.len());
        for (id, session) in &self.sessions {
            let clock = self.clocks.entry(id.clone()).or_default();
            let (objects, _) = session.scene();
            let gone = clock.redraw(&objects);
            let model = session.model();
            for data in [scene::arm_scene(id, &model), scene::objects_scene(id, &model, &objects, &gone)] {
                out.push(Outgoing {
                    robot: id.as_str().into(),
                    kind: Kind::Scene,
                    log_time: clock.latest,
                    data: data.into(),
                });
            }
        }
        out
    }

    /// The messages of one tapped item, appended to `out`.
    pub fn messages(&mut self, tapped: &Tapped, out: &mut Vec<Outgoing>) {
        let robot = &tapped.robot;
        let clock = self.clocks.entry(robot.to_string()).or_default();
        let session = self.sessions.get(&**robot);
        let mut push =
            |kind, log_time, data: Bytes| out.push(Outgoing { robot: robot.clone(), kind, log_time, data });
        match &tapped.item {
            TapItem::Sample(sample) => {
                let log_time = channels::log_time(sample);
                push(Kind::State, log_time, channels::state_bytes(robot, sample));
                clock.latest = log_time;
                clock.pose = Some(sample.pose);
                let due = clock
                    .transforms
                    .is_none_or(|last| log_time.saturating_sub(last) as f64 >= 1e9 / TF_RATE * 0.999);
                if let (true, Some(session)) = (due, session) {
                    clock.transforms = Some(log_time);
                    let transforms = channels::frame_transforms(robot, &session.model(), sample);
                    push(Kind::Transforms, log_time, transforms.into());
                }
            }
            TapItem::Scene(objects, _) => {
                let log_time = clock.latest;
                // The objects drawn before and gone now are deleted by id.
                let gone = clock.redraw(objects);
                if let Some(session) = session {
                    push(
                        Kind::Scene,
                        log_time,
                        scene::objects_scene(robot, &session.model(), objects, &gone).into(),
                    );
                }
            }
            TapItem::Event(status) => {
                let log_time = clock.latest;
                push(Kind::Moves, log_time, channels::move_bytes(robot, status).into());
                if status.phase == MovePhase::Accepted {
                    let model = session.map(Session::model);
                    let tcp = model.as_ref().map_or([0.0; 6], |m| m.tool().pose);
                    push(Kind::Requests, log_time, channels::request_bytes(status, &tcp).into());
                    if let (Some(model), Some(start)) = (&model, &clock.pose) {
                        let points = scene::path_points(model, start, &status.request.target);
                        push(Kind::Scene, log_time, scene::path_scene(robot, &points).into());
                    }
                }
            }
        }
    }
}
