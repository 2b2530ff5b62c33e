//! A read-only picture of the agent's state between steps, for operators:
//! the deploy server shows it with every command so a person watching a
//! robot can see why it goes where it goes. Taking it changes nothing.

use serde::Serialize;

use super::decision::PoiKind;
use super::navigator::{Agent, AgentEnd, Mode};

/// One Point of Interest as an operator sees it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PoiView {
    pub id: u32,
    pub kind: PoiKind,
    /// Plan point, odometry-frame metres.
    pub point: [f32; 2],
    /// The agent's own floor index (in order of arrival).
    pub floor: usize,
    /// Step at which it was made.
    pub created: u32,
}

/// The agent's target: the object it believes is the goal.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TargetView {
    /// The fused object's id.
    pub object: u32,
    /// Its estimated centre, odometry-frame metres.
    pub center: [f32; 3],
}

/// What the agent is doing and what it knows, after its last step.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AgentView {
    /// Observations taken so far.
    pub step: u32,
    /// `spin`, `choose`, `go_to`, `face`, `approach`, `climb` or `done`.
    pub mode: &'static str,
    /// The agent's floor index and its estimate of the feet's height.
    pub floor: usize,
    pub feet_z: f32,
    /// The plan point it walks to now, if any (odometry-frame metres).
    pub waypoint: Option<[f32; 2]>,
    pub target: Option<TargetView>,
    pub pois: Vec<PoiView>,
    pub end: Option<AgentEnd>,
}

impl Agent {
    /// The agent's state as an operator sees it.
    pub fn view(&self) -> AgentView {
        let mode = match self.mode {
            Mode::Spin(_) => "spin",
            Mode::Choose => "choose",
            Mode::GoTo { .. } => "go_to",
            Mode::Face { .. } => "face",
            Mode::Approach { .. } => "approach",
            Mode::Climb { .. } => "climb",
            Mode::Done => "done",
        };
        let target = self.target.and_then(|object| {
            self.objects.get(object).map(|o| TargetView {
                object,
                center: o.center(),
            })
        });
        AgentView {
            step: self.step,
            mode,
            floor: self.floor,
            feet_z: self.feet_z(),
            waypoint: self.waypoint,
            target,
            pois: self
                .pois
                .iter()
                .map(|p| PoiView {
                    id: p.id,
                    kind: p.kind,
                    point: p.point,
                    floor: p.floor,
                    created: p.created,
                })
                .collect(),
            end: self.end,
        }
    }

    /// The body the agent was made for.
    pub fn body(&self) -> super::observation::Body {
        self.body
    }
}
