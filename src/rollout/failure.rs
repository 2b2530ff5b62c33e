//! Why a failed episode failed: one named cause per failure, decided from
//! ground truth the agent never saw (what the camera showed, which floors
//! hold the goal) and the agent's own record. One definition, used by every
//! run's records and summaries (docs/agent.md, "Why episodes fail").

use serde::{Deserialize, Serialize};

use crate::agent::{Agent, AgentEnd};
use crate::sim::Env;
use crate::sim::env::GoalSightings;

use super::record::{GroupSummary, SummaryFile};
use crate::sim::motion::EndReason;

/// The cause of a failed episode, in the order they are checked.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FailureCause {
    /// The goal is only on other floors and the agent never stood on one of
    /// them without ever starting a climb: it did not find a stair, or did
    /// not choose to leave the floor.
    FloorSwitch,
    /// The goal is only on other floors; the agent started climbs but none
    /// took it to a goal floor.
    StairClimb,
    /// The step budget ran out with the robot within [`STUCK_RADIUS`] of
    /// where it stood [`STUCK_WINDOW`] steps before.
    Stuck,
    /// The agent stopped at a target within [`NEAR_GOAL`] of the goal region
    /// but outside the success distance, or ran out of steps walking to a
    /// target: no view point it could reach was close enough.
    UnreachableViewpoint,
    /// The agent stopped at a target far from any goal: a look-alike or a
    /// false detection passed as the goal.
    WrongObject,
    /// The goal filled at least [`GoalSightings::SEEN_SHARE`] of a frame, but
    /// the agent never made it its target.
    SeenNotRecognised,
    /// The agent explored all it could and the goal never filled
    /// [`GoalSightings::SEEN_SHARE`] of a frame.
    GoalNeverSeen,
    /// The step budget ran out while the agent was still exploring, the goal
    /// never seen.
    StepBudget,
}

/// Steps looked back over to call a robot stuck.
pub const STUCK_WINDOW: usize = 100;
/// A robot that stayed within this many metres over [`STUCK_WINDOW`] steps is stuck.
pub const STUCK_RADIUS: f32 = 1.0;
/// A stop within this many metres of the goal region (geodesic) was at the goal.
pub const NEAR_GOAL: f32 = 1.0;

impl FailureCause {
    /// Every cause, in the order of the table in docs/agent.md.
    pub const ALL: [FailureCause; 8] = [
        FailureCause::GoalNeverSeen,
        FailureCause::SeenNotRecognised,
        FailureCause::WrongObject,
        FailureCause::UnreachableViewpoint,
        FailureCause::Stuck,
        FailureCause::StepBudget,
        FailureCause::FloorSwitch,
        FailureCause::StairClimb,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            FailureCause::FloorSwitch => "floor_switch",
            FailureCause::StairClimb => "stair_climb",
            FailureCause::Stuck => "stuck",
            FailureCause::UnreachableViewpoint => "unreachable_viewpoint",
            FailureCause::WrongObject => "wrong_object",
            FailureCause::SeenNotRecognised => "seen_not_recognised",
            FailureCause::GoalNeverSeen => "goal_never_seen",
            FailureCause::StepBudget => "step_budget",
        }
    }
}

/// What the run saw of an episode beyond the env's and agent's end state.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct EpisodeTrace {
    /// The agent had a target at some step.
    pub ever_targeted: bool,
    /// The robot stood on a floor holding a goal at some step.
    pub goal_floor_reached: bool,
}

impl EpisodeTrace {
    /// Note the state after one step.
    pub fn after_step(&mut self, env: &Env, agent: &Agent) {
        self.ever_targeted |= agent.has_target();
        self.goal_floor_reached |= env.goal_on_floor(env.pose().floor);
    }
}

/// The facts a cause is decided from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FailureFacts {
    pub success: bool,
    pub end_reason: EndReason,
    pub agent_end: Option<AgentEnd>,
    /// Whether any goal is on the start floor.
    pub cross_floor: bool,
    pub trace: EpisodeTrace,
    pub has_target: bool,
    pub climbs: u32,
    pub sightings: GoalSightings,
    /// Geodesic metres from the end pose to the goal region (None: unreachable).
    pub final_distance: Option<f32>,
    /// Largest plan distance of the last [`STUCK_WINDOW`] poses from the last one.
    pub recent_spread: f32,
}

impl FailureFacts {
    pub fn of(env: &Env, agent: &Agent, trace: EpisodeTrace) -> FailureFacts {
        let trajectory = env.trajectory();
        let last = trajectory.last().copied();
        let recent_spread = match last {
            Some(end) if trajectory.len() > STUCK_WINDOW => trajectory[trajectory.len() - 1 - STUCK_WINDOW..]
                .iter()
                .map(|p| {
                    if p.floor == end.floor {
                        ((p.x - end.x).powi(2) + (p.y - end.y).powi(2)).sqrt()
                    } else {
                        f32::INFINITY
                    }
                })
                .fold(0.0, f32::max),
            _ => f32::INFINITY,
        };
        FailureFacts {
            success: env.metrics().success,
            end_reason: env.ended().unwrap_or(EndReason::StepLimit),
            agent_end: agent.end(),
            cross_floor: !env.goal_on_floor(trajectory.first().map_or(0, |p| p.floor)),
            trace,
            has_target: agent.has_target(),
            climbs: agent.stats().climbs,
            sightings: env.goal_sightings(),
            final_distance: env.distance_to_goal(),
            recent_spread,
        }
    }

    /// The cause, or `None` for a success.
    pub fn cause(&self) -> Option<FailureCause> {
        if self.success {
            return None;
        }
        if self.cross_floor && !self.trace.goal_floor_reached {
            return Some(if self.climbs > 0 {
                FailureCause::StairClimb
            } else {
                FailureCause::FloorSwitch
            });
        }
        let near = self.final_distance.is_some_and(|d| d <= NEAR_GOAL);
        if self.end_reason == EndReason::Stopped && self.agent_end == Some(AgentEnd::ReachedTarget) {
            return Some(if near {
                FailureCause::UnreachableViewpoint
            } else {
                FailureCause::WrongObject
            });
        }
        if self.end_reason == EndReason::StepLimit && self.recent_spread < STUCK_RADIUS {
            return Some(FailureCause::Stuck);
        }
        if self.has_target {
            return Some(if near || self.end_reason == EndReason::StepLimit {
                FailureCause::UnreachableViewpoint
            } else {
                FailureCause::WrongObject
            });
        }
        if self.sightings.seen() {
            return Some(FailureCause::SeenNotRecognised);
        }
        Some(if self.end_reason == EndReason::StepLimit {
            FailureCause::StepBudget
        } else {
            FailureCause::GoalNeverSeen
        })
    }
}

/// The run's SR and SPL and its failures by cause, overall and per floor
/// kind, as a Markdown table (what `pigeon eval --policy oracle` prints).
pub fn failure_table(summary: &SummaryFile) -> String {
    let groups: Vec<(&str, &GroupSummary)> = ["same_floor", "cross_floor"]
        .into_iter()
        .filter_map(|k| summary.per_floor_kind.get(k).map(|g| (k, g)))
        .chain(std::iter::once(("all", &summary.overall)))
        .collect();
    let mut out = format!("| {} |", summary.policy);
    for (name, _) in &groups {
        out += &format!(" {name} |");
    }
    out += "\n|---|";
    out += &"---:|".repeat(groups.len());
    out += "\n| episodes |";
    for (_, g) in &groups {
        out += &format!(" {} |", g.episodes);
    }
    out += "\n| SR / SPL |";
    for (_, g) in &groups {
        out += &format!(" {:.3} / {:.3} |", g.success_rate, g.spl);
    }
    for cause in FailureCause::ALL {
        out += &format!("\n| {} |", cause.as_str());
        for (_, g) in &groups {
            out += &format!(" {} |", g.failures.get(cause.as_str()).copied().unwrap_or(0));
        }
    }
    out + "\n"
}

#[cfg(test)]
mod tests {
    use super::*;

    fn failed() -> FailureFacts {
        FailureFacts {
            success: false,
            end_reason: EndReason::StepLimit,
            agent_end: None,
            cross_floor: false,
            trace: EpisodeTrace::default(),
            has_target: false,
            climbs: 0,
            sightings: GoalSightings::default(),
            final_distance: Some(6.0),
            recent_spread: 5.0,
        }
    }

    #[test]
    fn rollout_failure_a_success_has_no_cause() {
        let f = FailureFacts {
            success: true,
            ..failed()
        };
        assert_eq!(f.cause(), None);
    }

    #[test]
    fn rollout_failure_each_cause_from_its_facts() {
        let seen = GoalSightings {
            max_share: 0.01,
            first_seen_step: Some(40),
        };
        let stopped = |d: f32| FailureFacts {
            end_reason: EndReason::Stopped,
            agent_end: Some(AgentEnd::ReachedTarget),
            has_target: true,
            final_distance: Some(d),
            ..failed()
        };
        let cases = [
            (
                FailureFacts {
                    cross_floor: true,
                    ..failed()
                },
                FailureCause::FloorSwitch,
            ),
            (
                FailureFacts {
                    cross_floor: true,
                    climbs: 2,
                    ..failed()
                },
                FailureCause::StairClimb,
            ),
            (stopped(0.4), FailureCause::UnreachableViewpoint),
            (stopped(3.0), FailureCause::WrongObject),
            (
                FailureFacts {
                    recent_spread: 0.5,
                    ..failed()
                },
                FailureCause::Stuck,
            ),
            (
                FailureFacts {
                    has_target: true,
                    ..failed()
                },
                FailureCause::UnreachableViewpoint,
            ),
            (
                FailureFacts {
                    sightings: seen,
                    ..failed()
                },
                FailureCause::SeenNotRecognised,
            ),
            (failed(), FailureCause::StepBudget),
            (
                FailureFacts {
                    end_reason: EndReason::Stopped,
                    agent_end: Some(AgentEnd::NothingLeft),
                    ..failed()
                },
                FailureCause::GoalNeverSeen,
            ),
        ];
        for (facts, want) in cases {
            assert_eq!(facts.cause(), Some(want), "{facts:?}");
        }
    }

    #[test]
    fn rollout_failure_reaching_the_goal_floor_makes_it_a_same_floor_failure() {
        let f = FailureFacts {
            cross_floor: true,
            climbs: 1,
            trace: EpisodeTrace {
                ever_targeted: false,
                goal_floor_reached: true,
            },
            ..failed()
        };
        assert_eq!(f.cause(), Some(FailureCause::StepBudget));
    }

    #[test]
    fn rollout_failure_names_are_the_serde_names() {
        for c in FailureCause::ALL {
            assert_eq!(serde_json::to_string(&c).unwrap(), format!("\"{}\"", c.as_str()));
        }
    }
}
