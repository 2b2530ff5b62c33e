//! The agent itself: what it keeps between steps, and the walk from one
//! Point of Interest to the next (docs/agent.md).
//!
//! Each step, [`Agent::act`] first takes the observation in (maps, objects,
//! memory, PoIs: `perceive.rs`), then follows its current mode to one
//! command. Decisions (`ask.rs`) are asked only at PoIs: after the opening
//! turn, on reaching a waypoint, when a waypoint stops being worth walking to,
//! and when a walk stalls.

use std::collections::{BTreeMap, HashSet};

use serde::Serialize;

use super::config::AgentConfig;
use super::decision::{Choice, PoiKind, Policy, Task};
use super::map::FloorMap;
use super::memory::Memory;
use super::objects::{ObjectMap, ObjectState};
use super::observation::{Body, Command, Observation};
use super::planner::{PlanStep, Planner};
use super::poi::{Poi, PoiSet, dist};
use super::prompts::Prompts;
use crate::scene::Category;

/// Turns of the opening full turn in place (12 x 30 degrees).
const OPENING_TURNS: u32 = 12;

/// How far the feet may be from a floor's level and still be on it, metres.
const LEVEL_TOLERANCE: f32 = 0.3;

/// Steps a floor-switch question waits before it is asked again on a floor.
const FLOOR_SWITCH_COOLDOWN: u32 = 40;

/// Within this distance of a target whose closer surroundings the map
/// blocks, the agent stops where it is (goals count 1 m around an object).
const CLOSE_ENOUGH: f32 = 0.85;

/// Blocked moves in a row before the agent turns away to recover.
const RECOVERY_AFTER: u32 = 3;

/// A goal confidence above this makes an object worth a last look before a
/// floor is given up (below it the detector has all but ruled it out).
const LAST_LOOK_MIN_CONFIDENCE: f32 = 0.05;

/// How far from a target the free cell to stop at may be, when nothing
/// navigable is within the planner's goal tolerance of it, metres.
const NEAR_SPOT_RADIUS: f32 = 1.0;

/// Within this of that cell the robot is there, metres.
const SPOT_REACH: f32 = 0.15;

/// A robot farther than this from the target's nearest seen point walks on
/// toward it when the planner stops short, metres: the seen footprint can
/// lie 0.3 m in front of the object (a tv's box takes in its stand), and the
/// goal region ends 1 m from the object.
const SPOT_FROM: f32 = 0.6;

/// That cell is worth walking to when it is this much nearer the object
/// than the robot is, metres.
const SPOT_GAIN: f32 = 0.15;

/// Steps a climb may take before the stair is given up.
const MAX_CLIMB_STEPS: u32 = 60;

/// Blocked moves after which a climb that has not left its level is given
/// up: the robot is against the stair's side or back, not on its treads.
const MAX_CLIMB_BLOCKS: u32 = 8;

/// A failed entry's run within this angle of a new entry's, radians, makes
/// the new one the same failure (20 degrees: the stair's side is about that
/// far off over a 1 m wide, 4 m long run).
const FAILED_ENTRY_ANGLE: f32 = 0.35;

/// After bumping into a stair's side, the run's centre line is taken to lie
/// this far inside it, metres: about half the walkable width of a 0.9-1.05 m
/// stair once the robot's own radius is taken off both sides.
const CLIMB_SIDE_MARGIN: f32 = 0.2;

/// On a stair the robot keeps within this distance of the run's centre
/// line, metres, before it turns to the other heading of its 30-degree
/// lattice that brackets the run (about one step's drift at 15 degrees off).
const CLIMB_BAND: f32 = 0.06;

/// A stair entry where a climb failed is not offered again within this
/// distance, metres (it would be placed at the same spot and fail the same way).
const FAILED_ENTRY_RADIUS: f32 = 1.0;

/// One floor as the agent knows it.
pub(super) struct Floor {
    pub map: FloorMap,
    /// Steps taken on this floor (t of the Stuck Degree).
    pub steps: u32,
    /// Step of the last floor-switch question here.
    pub last_switch_question: Option<u32>,
    /// The agent has turned around once more before giving this floor up.
    pub looked_again: bool,
    /// The floor's bans were lifted once before giving it up.
    pub bans_lifted: bool,
}

/// What the agent is doing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Mode {
    /// Turning in place; the count says how many turns remain.
    Spin(u32),
    /// Choose the next waypoint now.
    Choose,
    /// Walking to a PoI.
    GoTo { poi: u32 },
    /// At a suspect's viewpoint, turning to face it before confirming.
    Face { object: u32, turns_left: u32 },
    /// Walking to the target object.
    Approach { object: u32 },
    /// Walking up or down a stair along `heading`.
    Climb {
        poi: u32,
        heading: f32,
        origin: [f32; 2],
        start_z: f32,
        steps: u32,
        last_z: f32,
        settled: u32,
        blocked: u32,
    },
    /// Stopped.
    Done,
}

/// Why an episode ended, as the agent sees it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AgentEnd {
    /// Stopped next to a target object.
    ReachedTarget,
    /// Nothing left to explore and no target found.
    NothingLeft,
}

/// Counters the episode record reports.
#[derive(Debug, Clone, Default, Serialize)]
pub struct AgentStats {
    /// Decisions asked, by task name.
    pub decisions: BTreeMap<String, u32>,
    /// Selections the policy answered 0 or with a number not offered.
    pub unsure_selections: u32,
    /// Replies that could not be read.
    pub unreadable: u32,
    /// MOVE_FORWARD commands that did not move the robot.
    pub blocked_moves: u32,
    /// Floors the agent has stood on.
    pub floors_visited: u32,
    /// PoIs banned by a stagnation review, asked or not.
    pub bans: u32,
    /// Of `bans`, those made without asking: fewer than two views had ever
    /// reached the PoI's cell, so the robot was taken to be stuck.
    pub auto_bans: u32,
    /// Confirmations asked about the current view (passive), and after
    /// walking up to a suspect or an unconfirmed target (active).
    pub passive_confirmations: u32,
    pub active_confirmations: u32,
    pub frontier_pois_made: u32,
    pub suspect_pois_made: u32,
    pub stair_pois_made: u32,
    /// Climbs started at a Stair PoI, and of them those given up without
    /// reaching another level.
    pub climbs: u32,
    pub climbs_failed: u32,
}

/// The PIGEON agent: everything it has seen and decided in one episode.
pub struct Agent {
    pub(super) config: AgentConfig,
    pub(super) body: Body,
    pub(super) goal: Category,
    pub(super) prompts: Prompts,
    pub(super) floors: Vec<Floor>,
    pub(super) floor: usize,
    pub(super) objects: ObjectMap,
    pub(super) memory: Memory,
    pub(super) pois: PoiSet,
    pub(super) planner: Planner,
    pub(super) mode: Mode,
    /// Observations taken so far (the index of the current one).
    pub(super) step: u32,
    /// Plan position, heading, feet height and floor after each observation.
    pub(super) trajectory: Vec<([f32; 2], f32, f32, usize)>,
    pub(super) last_command: Option<Command>,
    /// The last view after a turn in place was left out of the floor map
    /// (every other one is: see `perceive`).
    pub(super) turn_view_skipped: bool,
    /// Confirmations asked (t_con) and active ones (t_acon).
    pub(super) confirmations: u32,
    pub(super) active_confirmations: u32,
    /// Steps walked toward the current PoI, and reviews already held for it.
    pub(super) steps_toward: u32,
    pub(super) reviews: u32,
    pub(super) target: Option<u32>,
    pub(super) stats: AgentStats,
    pub(super) end: Option<AgentEnd>,
    /// The plan point of the PoI last walked to (for pictures).
    pub(super) waypoint: Option<[f32; 2]>,
    /// Objects already put to the policy actively (never asked about twice).
    pub(super) reviewed: HashSet<u32>,
    /// Objects already in a passive confirmation (at most one each).
    pub(super) passively_checked: HashSet<u32>,
    /// Objects of the current view due for a passive confirmation.
    pub(super) passive_due: Vec<u32>,
    /// Targets the map found no way to (never chosen again).
    pub(super) unreachable: HashSet<u32>,
    /// 3D points seen on each stair (by fused object id).
    pub(super) treads: std::collections::HashMap<u32, Vec<[f32; 3]>>,
    /// Blocked MOVE_FORWARDs in a row, and turns left of a recovery.
    pub(super) blocked_streak: u32,
    pub(super) recovery_turns: u32,
    /// Stair entries (floor, plan point, heading) where a climb got nowhere.
    pub(super) failed_entries: Vec<(usize, [f32; 2], f32)>,
    /// Frontier points the planner found no way to (floor, plan point, step):
    /// no frontier PoI is made near one for a while, so the agent does not
    /// ask about the same unreachable frontier again at every step.
    pub(super) unreachable_frontiers: Vec<(usize, [f32; 2], u32)>,
    /// Step at which each stair (fused object id) last got no entry: its
    /// entry is looked for again only every few steps.
    pub(super) stair_entry_tried: std::collections::HashMap<u32, u32>,
}

impl Agent {
    /// An agent for one episode looking for `goal`.
    pub fn new(config: AgentConfig, body: Body, goal: Category, prompts: Prompts) -> Agent {
        Agent {
            memory: Memory::new(),
            objects: ObjectMap::new(),
            config,
            body,
            goal,
            prompts,
            floors: Vec::new(),
            floor: 0,
            pois: PoiSet::default(),
            planner: Planner::for_body(&body),
            mode: Mode::Spin(OPENING_TURNS),
            step: 0,
            trajectory: Vec::new(),
            last_command: None,
            turn_view_skipped: false,
            confirmations: 0,
            active_confirmations: 0,
            steps_toward: 0,
            reviews: 0,
            target: None,
            stats: AgentStats::default(),
            end: None,
            waypoint: None,
            reviewed: HashSet::new(),
            passively_checked: HashSet::new(),
            passive_due: Vec::new(),
            unreachable: HashSet::new(),
            treads: std::collections::HashMap::new(),
            blocked_streak: 0,
            recovery_turns: 0,
            failed_entries: Vec::new(),
            unreachable_frontiers: Vec::new(),
            stair_entry_tried: std::collections::HashMap::new(),
        }
    }

    /// Take one observation in and say what to do next. Asks `policy` when a
    /// decision is due. After the agent has stopped it keeps answering STOP.
    pub fn act(&mut self, obs: &Observation, policy: &mut dyn Policy) -> Command {
        self.perceive(obs);
        self.ask_stair_types(policy);
        if !self.passive_due.is_empty() {
            self.ask_passive_confirm(policy);
        }
        let command = self.next_command(policy);
        let (here, yaw) = self.here();
        tracing::debug!(
            step = self.step,
            x = here[0],
            y = here[1],
            yaw_deg = yaw.to_degrees(),
            mode = ?self.mode,
            ?command,
            "agent step"
        );
        if command == Command::Stop {
            self.mode = Mode::Done;
        }
        self.last_command = Some(command);
        self.step += 1;
        if let Some(f) = self.floors.get_mut(self.floor) {
            f.steps += 1;
        }
        command
    }

    pub fn stats(&self) -> &AgentStats {
        &self.stats
    }

    /// Why the agent stopped, once it has.
    pub fn end(&self) -> Option<AgentEnd> {
        self.end
    }

    pub fn goal(&self) -> Category {
        self.goal
    }

    /// Has the agent settled on an object it is sure is the goal? From then
    /// on it walks there and stops, asking nothing unless the way fails.
    /// The objects the agent has fused from its detections, with their
    /// scores and confirmation states: its beliefs, for tools that compare
    /// them with ground truth.
    pub fn objects(&self) -> &ObjectMap {
        &self.objects
    }

    pub fn has_target(&self) -> bool {
        self.target.is_some()
    }

    /// The current robot position (plan point) and heading.
    pub(super) fn here(&self) -> ([f32; 2], f32) {
        self.trajectory.last().map(|t| (t.0, t.1)).unwrap_or(([0.0, 0.0], 0.0))
    }

    pub(super) fn feet_z(&self) -> f32 {
        self.trajectory.last().map(|t| t.2).unwrap_or(0.0)
    }

    pub(super) fn map(&self) -> &FloorMap {
        &self.floors[self.floor].map
    }

    /// Follow the mode to a command; a mode that finishes hands over to the
    /// next within the same step (a bounded number of times).
    fn next_command(&mut self, policy: &mut dyn Policy) -> Command {
        // Blocked again and again where the map sees no obstacle: turn away
        // a quarter turn, then let the planner try again from the new view.
        if self.blocked_streak >= RECOVERY_AFTER && !matches!(self.mode, Mode::Climb { .. } | Mode::Done) {
            self.blocked_streak = 0;
            self.recovery_turns = 3;
        }
        if self.recovery_turns > 0 {
            self.recovery_turns -= 1;
            return Command::TurnLeft;
        }
        for _ in 0..8 {
            match self.mode {
                Mode::Done => return Command::Stop,
                Mode::Spin(0) => self.mode = Mode::Choose,
                Mode::Spin(left) => {
                    self.mode = Mode::Spin(left - 1);
                    return Command::TurnLeft;
                }
                Mode::Choose => self.choose(policy),
                Mode::GoTo { poi } => {
                    if let Some(c) = self.go_to(poi, policy) {
                        return c;
                    }
                }
                Mode::Face { object, turns_left } => {
                    if let Some(c) = self.face(object, turns_left, policy) {
                        return c;
                    }
                }
                Mode::Approach { object } => {
                    if let Some(c) = self.approach(object) {
                        return c;
                    }
                }
                Mode::Climb { .. } => {
                    if let Some(c) = self.climb() {
                        return c;
                    }
                }
            }
        }
        // Every mode handed over without a command: look around, which is
        // always safe and shows the maps something new.
        Command::TurnLeft
    }

    /// Pick the next waypoint: the target if there is one, else a suspect's
    /// viewpoint, else a floor switch or a frontier (decisions).
    fn choose(&mut self, policy: &mut dyn Policy) {
        self.waypoint = None;
        self.steps_toward = 0;
        self.reviews = 0;
        if let Some(object) = self.target {
            self.mode = Mode::Approach { object };
            return;
        }
        let (here, _) = self.here();
        if let Some(p) = self.pois.nearest(PoiKind::SuspectObject, self.floor, here, 1).first() {
            self.mode = Mode::GoTo { poi: p.id };
            return;
        }
        if self.floor_switch_due()
            && self.ask_floor_switch(policy)
            && let Some(poi) = self.ask_stair_select(policy)
        {
            self.mode = Mode::GoTo { poi };
            return;
        }
        if let Some(poi) = self.ask_frontier_select(policy) {
            self.mode = Mode::GoTo { poi };
            return;
        }
        // No frontier left: a stair is the only way on, else give up.
        if let Some(poi) = self.ask_stair_select(policy) {
            self.mode = Mode::GoTo { poi };
            return;
        }
        // Before giving up on a floor, look all around once more: a stair or
        // a frontier behind the robot may not have been in view yet.
        if !self.floors[self.floor].looked_again {
            self.floors[self.floor].looked_again = true;
            self.mode = Mode::Spin(OPENING_TURNS);
            return;
        }
        // The best guess at the goal not yet looked at from near.
        if let Some(poi) = self.last_look() {
            self.mode = Mode::GoTo { poi };
            return;
        }
        // A ban is a judgement made while stuck; with nothing else left, the
        // banned part of the floor is explored after all.
        let floor = &mut self.floors[self.floor];
        if !floor.bans_lifted && !floor.map.bans().is_empty() {
            floor.bans_lifted = true;
            floor.looked_again = false;
            floor.map.clear_bans();
            self.mode = Mode::Spin(OPENING_TURNS);
            return;
        }
        let map = self.map();
        tracing::debug!(
            step = self.step,
            frontiers = map.frontiers().len(),
            frontier_cells = map.frontier_cells(),
            sizes = ?map.frontiers().iter().map(|f| (f.cells, f.point)).collect::<Vec<_>>(),
            pois = self.pois.iter().count(),
            feet = self.feet_z(),
            level = self.map().level_z(),
            "nothing left to explore"
        );
        self.end = Some(AgentEnd::NothingLeft);
        self.mode = Mode::Done;
    }

    /// A Suspect Object PoI for the object of this floor most likely to be
    /// the goal though below tau_sus (never rejected, confirmed or reviewed,
    /// the goal among its labels), so that an active confirmation from near
    /// has the last word before the floor is given up. `None` when there is
    /// none, or no confirmation is left to ask.
    fn last_look(&mut self) -> Option<u32> {
        if self.confirmations >= self.config.t_con || self.active_confirmations >= self.config.t_acon {
            return None;
        }
        let goal = crate::agent::Label::Object(self.goal);
        let level = self.map().level_z();
        let best = self
            .objects
            .objects()
            .filter(|o| !o.is_stairs() && (o.level_z() - level).abs() < Self::level_tolerance())
            .filter(|o| o.state() == ObjectState::Candidate && o.confirm_count() == 0)
            .filter(|o| !self.unreachable.contains(&o.id()) && !self.reviewed.contains(&o.id()))
            .filter(|o| self.pois.for_object(PoiKind::SuspectObject, o.id()).is_none())
            .map(|o| (o.id(), o.confidence(goal)))
            .filter(|&(_, c)| c > LAST_LOOK_MIN_CONFIDENCE)
            .max_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0)))?;
        let id = self.add_suspect_poi(best.0)?;
        self.reviewed.insert(best.0);
        Some(id)
    }

    /// Is it time to ask whether to leave this floor (docs/agent.md's two degrees)?
    fn floor_switch_due(&self) -> bool {
        let f = &self.floors[self.floor];
        if self.pois.of(PoiKind::Stair, self.floor).next().is_none() {
            return false;
        }
        if f.last_switch_question
            .is_some_and(|s| self.step < s + FLOOR_SWITCH_COOLDOWN)
        {
            return false;
        }
        let s = f.map.explored_cells() as f32;
        let l = f.map.frontier_cells() as f32;
        if s <= 0.0 {
            return false;
        }
        let exploration = if l > 0.0 { s / l } else { f32::INFINITY };
        let stuck = f.steps as f32 / s;
        exploration > self.config.alpha_exp || stuck > self.config.alpha_stuck
    }

    /// Walk toward a PoI; `None` hands over to the next mode.
    pub(super) fn go_to(&mut self, id: u32, policy: &mut dyn Policy) -> Option<Command> {
        if self.target.is_some() {
            self.mode = Mode::Choose;
            return None;
        }
        let Some(poi) = self.pois.get(id).cloned() else {
            // dropped (no longer a frontier): choose again
            self.mode = Mode::Choose;
            return None;
        };
        if poi.floor != self.floor {
            self.mode = Mode::Choose;
            return None;
        }
        self.waypoint = Some(poi.point);
        let (here, yaw) = self.here();
        let step = self.planner.next(
            &self.floors[self.floor].map,
            here,
            yaw,
            poi.point,
            self.config.reach_radius,
        );
        match step {
            PlanStep::Reached => {
                self.reached(poi);
                None
            }
            PlanStep::Unreachable => {
                tracing::debug!(
                    step = self.step,
                    poi = id,
                    x = poi.point[0],
                    y = poi.point[1],
                    "PoI unreachable"
                );
                if poi.kind == PoiKind::Frontier {
                    self.unreachable_frontiers.push((poi.floor, poi.point, self.step));
                }
                self.pois.remove(id);
                self.mode = Mode::Choose;
                None
            }
            PlanStep::Command(c) => {
                self.steps_toward += 1;
                if self.review_due() {
                    self.reviews += 1;
                    if self.ask_stagnation_ban(&poi, policy) {
                        self.mode = Mode::Choose;
                        return None;
                    }
                }
                Some(c)
            }
        }
    }

    /// Arrived at a PoI: what happens depends on its kind.
    fn reached(&mut self, poi: Poi) {
        match poi.kind {
            PoiKind::Frontier | PoiKind::FloorSummary => {
                self.pois.remove(poi.id);
                self.mode = Mode::Choose;
            }
            PoiKind::SuspectObject => {
                self.pois.remove(poi.id);
                self.mode = match poi.object {
                    Some(object) => Mode::Face { object, turns_left: 6 },
                    None => Mode::Choose,
                };
            }
            PoiKind::Stair => {
                self.stats.climbs += 1;
                self.mode = Mode::Climb {
                    poi: poi.id,
                    heading: poi.heading,
                    origin: poi.axis_origin,
                    start_z: self.feet_z(),
                    steps: 0,
                    last_z: self.feet_z(),
                    settled: 0,
                    blocked: 0,
                };
            }
        }
    }

    /// Turn to face a suspect object, then ask to confirm it.
    fn face(&mut self, object: u32, turns_left: u32, policy: &mut dyn Policy) -> Option<Command> {
        let Some(center) = self.objects.get(object).map(|o| o.center()) else {
            self.mode = Mode::Choose;
            return None;
        };
        let (here, yaw) = self.here();
        let want = (center[1] - here[1]).atan2(center[0] - here[0]);
        let err = wrap(want - yaw);
        let half_turn = self.body.turn_angle_deg.to_radians() * 0.5;
        if err.abs() > half_turn && turns_left > 0 {
            self.mode = Mode::Face {
                object,
                turns_left: turns_left - 1,
            };
            return Some(if err > 0.0 {
                Command::TurnLeft
            } else {
                Command::TurnRight
            });
        }
        self.ask_object_confirm(object, true, policy);
        self.mode = Mode::Choose;
        None
    }

    /// Walk to the target and stop beside it.
    fn approach(&mut self, object: u32) -> Option<Command> {
        let Some(obj) = self.objects.get(object) else {
            self.target = None;
            self.mode = Mode::Choose;
            return None;
        };
        let (here, yaw) = self.here();
        let nearest = obj
            .footprint()
            .iter()
            .copied()
            .min_by(|a, b| dist(*a, here).total_cmp(&dist(*b, here)))
            .unwrap_or([obj.center()[0], obj.center()[1]]);
        if dist(nearest, here) <= self.config.stop_radius {
            if self.confirm_on_arrival(object) {
                return None;
            }
            self.end = Some(AgentEnd::ReachedTarget);
            return Some(Command::Stop);
        }
        self.waypoint = Some(nearest);
        let reach = (self.config.stop_radius - 0.1).max(0.2);
        let close = dist(nearest, here) <= CLOSE_ENOUGH;
        let map = &self.floors[self.floor].map;
        let mut step = self.planner.next(map, here, yaw, nearest, reach);
        if !matches!(step, PlanStep::Command(_))
            && dist(here, nearest) > SPOT_FROM
            && let Some(spot) = nearest_free(map, nearest, here, NEAR_SPOT_RADIUS)
            && dist(spot, nearest) + SPOT_GAIN < dist(here, nearest)
            && dist(spot, here) > SPOT_REACH
        {
            // The planner has brought the robot as near as its goal
            // tolerance asks, or finds nothing navigable within it (a tv at
            // the back of its stand): walk on to the free cell nearest to the
            // object, then stop there.
            self.waypoint = Some(spot);
            step = match self.planner.next(map, here, yaw, spot, SPOT_REACH) {
                PlanStep::Command(c) => PlanStep::Command(c),
                _ => PlanStep::Unreachable,
            };
        }
        let close =
            close || nearest_free(map, nearest, here, NEAR_SPOT_RADIUS).is_some_and(|s| dist(s, here) <= SPOT_REACH);
        match step {
            PlanStep::Command(c) => Some(c),
            PlanStep::Reached if self.confirm_on_arrival(object) => None,
            PlanStep::Unreachable if close && self.confirm_on_arrival(object) => None,
            PlanStep::Reached => {
                self.end = Some(AgentEnd::ReachedTarget);
                Some(Command::Stop)
            }
            // no closer spot on the map, but already within a goal's reach
            PlanStep::Unreachable if close => {
                self.end = Some(AgentEnd::ReachedTarget);
                Some(Command::Stop)
            }
            PlanStep::Unreachable => {
                // the map says no way there: forget this target
                self.unreachable.insert(object);
                self.target = None;
                self.mode = Mode::Choose;
                None
            }
        }
    }

    /// At a target the detector alone made (never confirmed): turn to it
    /// and confirm before stopping, while the t_con and t_acon budgets last.
    /// A look-alike can score above tau_target; the paper's agent would stop
    /// at it, ours looks first. True when a confirmation is under way.
    fn confirm_on_arrival(&mut self, object: u32) -> bool {
        let unconfirmed = self
            .objects
            .get(object)
            .is_some_and(|o| o.state() != super::objects::ObjectState::Confirmed);
        let budget = self.confirmations < self.config.t_con && self.active_confirmations < self.config.t_acon;
        if !unconfirmed || !budget || self.reviewed.contains(&object) {
            return false;
        }
        self.mode = Mode::Face { object, turns_left: 6 };
        true
    }

    /// Walk onto the stair and along it until the feet settle on another level.
    fn climb(&mut self) -> Option<Command> {
        let Mode::Climb {
            poi,
            heading,
            origin,
            start_z,
            steps,
            last_z,
            settled,
            blocked,
        } = self.mode
        else {
            return None;
        };
        let z = self.feet_z();
        let moved_level = (z - start_z).abs() > 1.0;
        // level ground under a step that moved: a blocked step on the stair
        // also keeps z, and must not count as arriving
        let walked = self.last_command == Some(Command::MoveForward) && !self.last_move_blocked();
        let settled = if (z - last_z).abs() < 0.01 && walked {
            settled + 1
        } else if (z - last_z).abs() < 0.01 {
            settled
        } else {
            0
        };
        if moved_level && settled >= 1 {
            self.arrive_on_level(z);
            self.pois.remove(poi);
            self.mode = Mode::Spin(OPENING_TURNS);
            return None;
        }
        let bumped = self.last_command == Some(Command::MoveForward) && self.last_move_blocked();
        let blocked = blocked + u32::from(bumped);
        let nowhere = (z - start_z).abs() < 0.1 && blocked >= MAX_CLIMB_BLOCKS;
        if steps >= MAX_CLIMB_STEPS || nowhere {
            // the stair did not take us anywhere: stop trying it here
            tracing::debug!(step = self.step, poi, steps, blocked, z, "climb given up");
            self.stats.climbs_failed += 1;
            if let Some(p) = self.pois.get(poi) {
                self.failed_entries.push((p.floor, p.point, p.heading));
            }
            self.pois.remove(poi);
            self.mode = Mode::Choose;
            return None;
        }
        let (here, yaw) = self.here();
        let dir = [heading.cos(), heading.sin()];
        let normal = [-dir[1], dir[0]];
        let lateral = |o: [f32; 2]| (here[0] - o[0]) * normal[0] + (here[1] - o[1]) * normal[1];
        let mut origin = origin;
        if bumped {
            // Against one of the stair's sides: the one the heading drifts
            // toward (or, walking straight along the run, the one the robot
            // is nearer). The centre line seen from the floor was only a
            // guess from the part of the stair in view; this side is known.
            let drift = wrap(yaw - heading).sin();
            let u = lateral(origin);
            let side = if drift.abs() > 0.05 {
                drift.signum()
            } else if u < 0.0 {
                -1.0
            } else {
                1.0
            };
            let shift = u - side * CLIMB_SIDE_MARGIN;
            origin = [origin[0] + normal[0] * shift, origin[1] + normal[1] * shift];
        }
        let command = climb_command(
            lateral(origin),
            wrap(yaw - heading),
            self.body.forward_step,
            self.body.turn_angle_deg.to_radians(),
        );
        self.mode = Mode::Climb {
            poi,
            heading,
            origin,
            start_z,
            steps: steps + 1,
            last_z: z,
            settled,
            blocked,
        };
        Some(command)
    }

    /// Did the last MOVE_FORWARD leave the robot where it was?
    pub(super) fn last_move_blocked(&self) -> bool {
        let n = self.trajectory.len();
        n >= 2 && dist(self.trajectory[n - 1].0, self.trajectory[n - 2].0) < 0.02
    }

    /// The feet are on a new level: find its floor, or make one.
    pub(super) fn arrive_on_level(&mut self, z: f32) {
        let here = self.here().0;
        self.floor = match self
            .floors
            .iter()
            .position(|f| (f.map.level_z() - z).abs() < LEVEL_TOLERANCE)
        {
            Some(i) => i,
            None => {
                self.floors.push(Floor {
                    map: FloorMap::new(z, here, &self.config),
                    steps: 0,
                    last_switch_question: None,
                    looked_again: false,
                    bans_lifted: false,
                });
                self.stats.floors_visited += 1;
                self.floors.len() - 1
            }
        };
        self.planner = Planner::for_body(&self.body);
    }

    /// Count a decision of `task` in the stats.
    pub(super) fn count(&mut self, task: Task) {
        *self.stats.decisions.entry(task.as_str().to_string()).or_insert(0) += 1;
    }

    /// A selection reply as a candidate index, or `None` for 0 / not offered.
    pub(super) fn selected(&mut self, choice: Choice, markers: &[u32]) -> Option<usize> {
        match choice {
            Choice::Select(m) if m > 0 => match markers.iter().position(|&k| k == m) {
                Some(i) => Some(i),
                None => {
                    self.stats.unsure_selections += 1;
                    None
                }
            },
            _ => {
                self.stats.unsure_selections += 1;
                None
            }
        }
    }

    pub(super) fn level_tolerance() -> f32 {
        LEVEL_TOLERANCE
    }

    /// Whether a stair entry at `point` on `floor`, walking along `heading`,
    /// is where a climb failed. The same spot with a run far from the failed
    /// one's is a new guess (the first one came from a partial view), and is
    /// offered again.
    pub(super) fn entry_failed(&self, floor: usize, point: [f32; 2], heading: f32) -> bool {
        self.failed_entries.iter().any(|&(f, p, h)| {
            f == floor && dist(p, point) < FAILED_ENTRY_RADIUS && wrap(h - heading).abs() < FAILED_ENTRY_ANGLE
        })
    }
}

/// The command that keeps a robot `lateral` metres left of a stair's centre
/// line, heading `off` radians left of the run, on the line.
///
/// The robot can face only the headings of its turn lattice, which in
/// general miss the run's by up to half a turn, and 15 degrees off drifts a
/// metre sideways over a 4 m run: more than the walkable half width of a
/// stair. So it walks along the nearest lattice heading while the next step
/// stays within `CLIMB_BAND` of the line (or gets closer to it), and
/// otherwise turns toward the lattice heading, at most 45 degrees off the
/// run, whose next step lands nearest the line.
/// The centre of the navigable cell of `map` nearest to `point` within
/// `radius` on the side of `point` that `from` is on (so not behind the wall
/// a tv hangs on), if any.
fn nearest_free(map: &FloorMap, point: [f32; 2], from: [f32; 2], radius: f32) -> Option<[f32; 2]> {
    let g = map.geometry();
    let side = [from[0] - point[0], from[1] - point[1]];
    let (c0, r0, c1, r1) = g.cell_box(
        [point[0] - radius, point[1] - radius],
        [point[0] + radius, point[1] + radius],
    )?;
    (r0..=r1)
        .flat_map(|row| (c0..=c1).map(move |col| (col, row)))
        .map(|(col, row)| (g.index(col, row), g.center(col, row)))
        .filter(|&(i, c)| map.is_navigable(i) && dist(c, point) <= radius)
        .filter(|&(_, c)| (c[0] - point[0]) * side[0] + (c[1] - point[1]) * side[1] > 0.0)
        .map(|(_, c)| c)
        .min_by(|a, b| dist(*a, point).total_cmp(&dist(*b, point)))
}

fn climb_command(lateral: f32, off: f32, step: f32, turn: f32) -> Command {
    use std::f32::consts::FRAC_PI_4;
    let along_run = |o: f32| o.abs() <= FRAC_PI_4 + 1e-3;
    // how far off the line the next step lands, with a slight preference
    // for headings nearer the run's
    let cost = |o: f32| (lateral + step * o.sin()).abs() + 0.01 * o.abs();
    // the best of the other lattice headings within 45 degrees of the run,
    // as turns from here
    let best = (-6i32..=6)
        .filter(|&k| k != 0)
        .map(|k| (k, wrap(off + k as f32 * turn)))
        .filter(|&(_, o)| along_run(o))
        .min_by(|a, b| cost(a.1).total_cmp(&cost(b.1)));
    // A turn costs a step, so the current heading is kept unless another
    // one's next step lands clearly nearer the line. Both lattice headings
    // may overshoot the band from where the robot is; comparing them (not
    // each with the band) keeps it from turning back and forth for ever.
    let keep = along_run(off)
        && ((lateral + step * off.sin()).abs() <= CLIMB_BAND || best.is_none_or(|(_, o)| cost(off) <= cost(o) + 0.01));
    match best {
        _ if keep => Command::MoveForward,
        Some((k, _)) if k > 0 => Command::TurnLeft,
        Some(_) => Command::TurnRight,
        // no heading of the lattice comes within 45 degrees of the run
        None => Command::MoveForward,
    }
}

/// Wrap an angle into (-pi, pi].
pub(super) fn wrap(a: f32) -> f32 {
    use std::f32::consts::{PI, TAU};
    let w = a.rem_euclid(TAU);
    if w > PI { w - TAU } else { w }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Walk `climb_command` along a 4.5 m run whose heading is `offset`
    /// off the robot's turn lattice, starting `lateral` metres off the
    /// centre line; the largest lateral error once on the line and the
    /// distance made along the run.
    fn walk(offset_deg: f32, lateral: f32) -> (f32, f32) {
        let (step, turn) = (0.25f32, 30f32.to_radians());
        let (mut u, mut t, mut off) = (lateral, 0.0f32, offset_deg.to_radians());
        let mut worst = 0.0f32;
        let mut on_line = lateral.abs() <= CLIMB_BAND;
        for _ in 0..40 {
            match climb_command(u, off, step, turn) {
                Command::MoveForward => {
                    u += step * off.sin();
                    t += step * off.cos();
                }
                Command::TurnLeft => off = wrap(off + turn),
                Command::TurnRight => off = wrap(off - turn),
                c => panic!("{c:?}"),
            }
            on_line |= u.abs() <= CLIMB_BAND;
            if on_line {
                worst = worst.max(u.abs());
            }
            if t >= 4.5 {
                break;
            }
        }
        (worst, t)
    }

    #[test]
    fn agent_climb_keeps_to_the_centre_line_off_the_turn_lattice() {
        for offset in [0.0f32, 7.3, -7.3, 14.9, -14.9, 40.0, -100.0, 180.0] {
            let (worst, along) = walk(offset, 0.0);
            assert!(along >= 4.5, "offset {offset}: only {along} m along the run");
            // a 0.9 m stair leaves about +-0.25 m to the robot's centre
            assert!(worst <= 0.12, "offset {offset}: {worst} m off the centre line");
        }
        // starting beside the line, it comes back to it and stays there
        let (worst, along) = walk(12.0, -0.25);
        assert!(along >= 4.5 && worst <= 0.12, "{worst} {along}");
    }
}
