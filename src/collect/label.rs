//! The labeller: a decision the agent asked, the reply the collection policy
//! gave, and ground truth (through a [`Verifier`]) in; the verifiable target
//! (docs/rewards.md) and the row's `meta` out, or the reason the decision is not
//! written.
//!
//! The targets come from `policy::rules`, the same definitions the oracle
//! answers with, so a corpus's targets and the oracle can never disagree.

use serde_json::{Value, json};

use crate::agent::{Choice, Decision, ImageSource, PoiKind, Reply, Task};
use crate::policy::{Verifier, rules};
use crate::reward::answer::{Answer, Confirmation, Selection, Target};

/// What the labeller does with decisions a trainer cannot learn from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LabelRules {
    /// Leave out confirmations whose pixel count is between the absent and
    /// present thresholds (every answer scores alike there).
    pub drop_ambiguous_confirmations: bool,
    /// Leave out selections whose candidates all earn the same reward (one
    /// candidate, or all at the same distance or all unreachable): GRPO's
    /// advantage is zero on them.
    pub drop_uniform_selections: bool,
}

/// Why a decision was not written; the manifest counts each reason.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum DropReason {
    AmbiguousConfirmation,
    UniformSelection,
    /// A selection offered no candidate (no target can be written).
    NoCandidates,
    /// The recipe's `tasks.keep` leaves the task out.
    TaskNotKept,
    /// The recipe's `tasks.max` for the task was reached in this split.
    TaskCap,
}

impl DropReason {
    /// The manifest's key for this reason (`dropped` object).
    pub fn key(self, task: Task) -> String {
        let reason = match self {
            DropReason::AmbiguousConfirmation => "ambiguous_confirmation",
            DropReason::UniformSelection => "uniform_selection",
            DropReason::NoCandidates => "no_candidates",
            DropReason::TaskNotKept => "task_not_kept",
            DropReason::TaskCap => "task_cap",
        };
        format!("{reason}:{task}")
    }
}

/// A decision's target and the facts a checker needs.
#[derive(Debug, Clone, PartialEq)]
pub struct Label {
    pub answer: Answer,
    /// A JSON object; see [`label`] for its fields.
    pub meta: Value,
}

/// Label one decision.
///
/// `meta` holds: `d_goal` (geodesic metres from the agent to the goal when
/// it asked, or null), `agent` {x, y, floor_z, floor}, `candidates` (each
/// with its marker, kind, map point x, y, floor_z, floor, stair direction
/// and distance to the goal), `chosen` (the marker picked, or the yes/no or
/// confirmation given), `greedy_probability` and `greedy` (the collection
/// policy's draw), `views` (for each image: the step and camera pose it was
/// captured at, or `"map"`), and `object_center` for confirmations and
/// stair types (the object asked about).
pub fn label(
    decision: &Decision,
    reply: &Reply,
    verifier: &dyn Verifier,
    drops: LabelRules,
) -> Result<Label, DropReason> {
    let distances = rules::candidate_distances(verifier, &decision.candidates);
    let target = match decision.task {
        Task::FrontierSelect | Task::StairSelect => {
            if decision.candidates.is_empty() {
                return Err(DropReason::NoCandidates);
            }
            let selection = Selection {
                candidates: decision.candidates.iter().map(|c| c.marker).collect(),
                distances: distances.iter().map(|d| d.map(f64::from)).collect(),
            };
            if drops.drop_uniform_selections && all_alike(&selection.distances) {
                return Err(DropReason::UniformSelection);
            }
            if decision.task == Task::FrontierSelect {
                Target::FrontierSelect(selection)
            } else {
                Target::StairSelect(selection)
            }
        }
        Task::ObjectConfirm => {
            let (count, pixels) = rules::goal_pixel_count(verifier, decision);
            let confirmation = Confirmation::new(u64::from(count), u64::from(pixels));
            if drops.drop_ambiguous_confirmations
                && rules::confirmation(count, pixels) == crate::agent::Confirm::Unconfirmed
            {
                return Err(DropReason::AmbiguousConfirmation);
            }
            Target::ObjectConfirm(confirmation)
        }
        Task::FloorSwitch => Target::FloorSwitch {
            should_switch: rules::should_switch(verifier, decision),
        },
        Task::StagnationBan => Target::StagnationBan {
            should_ban: rules::should_ban(verifier, decision),
        },
        Task::StairType => Target::StairType {
            stair: rules::stair_type(verifier, decision),
        },
    };
    let answer = Answer {
        goal: Some(decision.goal.name().to_string()),
        target,
    };
    Ok(Label {
        answer,
        meta: meta(decision, reply, verifier, &distances),
    })
}

/// Whether every candidate earns the same soft reward: all unreachable, or
/// all reachable within 1 cm of one another (one candidate included).
fn all_alike(distances: &[Option<f64>]) -> bool {
    let reachable: Vec<f64> = distances.iter().flatten().copied().collect();
    if reachable.is_empty() {
        return true;
    }
    if reachable.len() != distances.len() {
        return false;
    }
    let lo = reachable.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = reachable.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    hi - lo <= 0.01
}

fn meta(decision: &Decision, reply: &Reply, verifier: &dyn Verifier, distances: &[Option<f32>]) -> Value {
    let candidates: Vec<Value> = decision
        .candidates
        .iter()
        .zip(distances)
        .map(|(c, d)| {
            json!({
                "marker": c.marker,
                "kind": poi_kind(c.kind),
                "x": c.point[0],
                "y": c.point[1],
                "floor_z": c.floor_z,
                "floor": verifier.floor_of(c.floor_z),
                "stair_direction": c.stair_direction,
                "distance": d,
            })
        })
        .collect();
    let views: Vec<Value> = decision
        .sources
        .iter()
        .map(|s| match s {
            ImageSource::View { step, pose } => json!({
                "step": step,
                "position": pose.position,
                "yaw": pose.yaw,
                "pitch": pose.pitch,
            }),
            ImageSource::Map => json!("map"),
        })
        .collect();
    let chosen = match reply.choice {
        Choice::Select(marker) => json!(marker),
        Choice::Confirm(c) => serde_json::to_value(c).unwrap_or(Value::Null),
        Choice::YesNo(yes) => json!(yes),
        Choice::Stair(way) => json!(way.as_str()),
    };
    let [x, y] = decision.agent_point;
    json!({
        "d_goal": verifier.distance(decision.agent_point, decision.floor_z),
        "agent": {"x": x, "y": y, "floor_z": decision.floor_z, "floor": verifier.floor_of(decision.floor_z)},
        "candidates": candidates,
        "chosen": chosen,
        "greedy_probability": reply.greedy_probability,
        "greedy": reply.greedy,
        "views": views,
        "object_center": decision.object_center,
    })
}

fn poi_kind(kind: PoiKind) -> &'static str {
    match kind {
        PoiKind::Frontier => "frontier",
        PoiKind::SuspectObject => "suspect_object",
        PoiKind::Stair => "stair",
        PoiKind::FloorSummary => "floor_summary",
    }
}

#[cfg(test)]
mod tests;
