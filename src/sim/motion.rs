//! Discrete motion (docs/simulator.md): the agent's six actions, collision against the
//! ground-truth navigable map without sliding, stairs climbed by walking onto
//! them, and the per-episode step limit.
//!
//! Geometry of a move: MOVE_FORWARD goes `forward_step` metres along the
//! heading. The segment is sampled every `collision_step` metres (the BEV cell
//! size by default) so a move can never jump over a wall thinner than a step;
//! every sample must be navigable on the floor the agent is on at that point,
//! and consecutive samples may differ in height by at most `max_climb`. If any
//! sample fails, the agent stays where it was and the step is a collision.
//!
//! Stairs (the scene conventions in BRIEF): a stair footprint belongs to its
//! lower floor's grid. On the footprint the walking surface rises linearly
//! with progress along the run from the lower floor's elevation to the upper
//! floor's. Leaving the footprint across its top edge puts the agent on the
//! upper floor; walking from the upper floor into the stairwell puts it back
//! on the stair (and so on the lower floor's grid). Stepping off a stair's
//! side high up, or onto it from its side or from under it, is a height jump
//! larger than `max_climb` and is blocked.
//!
//! Ground truth's cells straddle the top edge (a cell whose centre lies just
//! below the edge belongs to the stair, one just above to the landing), so
//! within `collision_step` of the top edge both grids are tried, the side the
//! point lies on first. Either way the height is continuous: the stair's
//! height at its top equals the upper floor's elevation.

use serde::{Deserialize, Serialize};

use crate::scene::{Scene, Stair};
use crate::sim::Pose;
use crate::sim::world::NavigableMap;

/// The agent's discrete actions. Serialised with Habitat's names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "SCREAMING_SNAKE_CASE")]
pub enum Action {
    MoveForward,
    TurnLeft,
    TurnRight,
    LookUp,
    LookDown,
    Stop,
}

impl Action {
    /// Every action, in the order of Habitat's action space.
    pub const ALL: [Action; 6] = [
        Action::Stop,
        Action::MoveForward,
        Action::TurnLeft,
        Action::TurnRight,
        Action::LookUp,
        Action::LookDown,
    ];

    /// Habitat's name, e.g. `MOVE_FORWARD`.
    pub fn name(self) -> &'static str {
        match self {
            Action::MoveForward => "MOVE_FORWARD",
            Action::TurnLeft => "TURN_LEFT",
            Action::TurnRight => "TURN_RIGHT",
            Action::LookUp => "LOOK_UP",
            Action::LookDown => "LOOK_DOWN",
            Action::Stop => "STOP",
        }
    }

    /// The one-letter code of the `--actions` syntax: F, L, R, U, D, S.
    pub fn letter(self) -> char {
        match self {
            Action::MoveForward => 'F',
            Action::TurnLeft => 'L',
            Action::TurnRight => 'R',
            Action::LookUp => 'U',
            Action::LookDown => 'D',
            Action::Stop => 'S',
        }
    }

    /// Parse a letter or a Habitat name, case-insensitively.
    pub fn from_token(token: &str) -> Option<Action> {
        let upper = token.trim().to_ascii_uppercase();
        Action::ALL
            .into_iter()
            .find(|a| upper == a.name() || (upper.len() == 1 && upper.starts_with(a.letter())))
    }
}

/// The agent's commands are the simulator's actions, one for one.
impl From<crate::agent::Command> for Action {
    fn from(c: crate::agent::Command) -> Action {
        use crate::agent::Command;
        match c {
            Command::MoveForward => Action::MoveForward,
            Command::TurnLeft => Action::TurnLeft,
            Command::TurnRight => Action::TurnRight,
            Command::LookUp => Action::LookUp,
            Command::LookDown => Action::LookDown,
            Command::Stop => Action::Stop,
        }
    }
}

impl std::fmt::Display for Action {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Parse an action list: tokens separated by commas, whitespace or newlines,
/// each a letter (`F L R U D S`) or a Habitat name (`MOVE_FORWARD`), with an
/// optional repeat count in front (`4F` = four forward moves). `#` starts a
/// comment that runs to the end of the line, so a file can be annotated.
pub fn parse_actions(text: &str) -> Result<Vec<Action>, String> {
    let mut actions = Vec::new();
    for (line_no, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("");
        for token in line.split(|c: char| c == ',' || c.is_whitespace()) {
            if token.is_empty() {
                continue;
            }
            let digits = token.chars().take_while(|c| c.is_ascii_digit()).count();
            let (count, name) = token.split_at(digits);
            let count: usize = if count.is_empty() {
                1
            } else {
                count
                    .parse()
                    .map_err(|_| format!("line {}: bad repeat count in '{token}'", line_no + 1))?
            };
            let action = Action::from_token(name).ok_or_else(|| {
                format!(
                    "line {}: unknown action '{token}' (use F, L, R, U, D, S or MOVE_FORWARD, \
                     TURN_LEFT, TURN_RIGHT, LOOK_UP, LOOK_DOWN, STOP, optionally with a count \
                     like 4F)",
                    line_no + 1
                )
            })?;
            if count == 0 || count > 100_000 {
                return Err(format!(
                    "line {}: repeat count in '{token}' must be 1..=100000",
                    line_no + 1
                ));
            }
            actions.extend(std::iter::repeat_n(action, count));
        }
    }
    Ok(actions)
}

/// Step sizes and limits of the motion model, loadable from TOML. Angles are
/// in degrees here because people write config files.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MotionConfig {
    /// MOVE_FORWARD distance, metres.
    pub forward_step: f32,
    /// TURN_LEFT / TURN_RIGHT angle, degrees.
    pub turn_angle_deg: f32,
    /// LOOK_UP / LOOK_DOWN angle, degrees.
    pub tilt_angle_deg: f32,
    /// Lowest camera pitch, degrees (negative looks down).
    pub min_pitch_deg: f32,
    /// Highest camera pitch, degrees.
    pub max_pitch_deg: f32,
    /// Actions per episode, STOP included; the episode ends at this count.
    pub max_steps: u32,
    /// Largest height change between two collision samples of a move, metres
    /// (Habitat's agent `max_climb`, 0.2 m).
    pub max_climb: f32,
    /// Spacing of the collision samples along a move, metres (the 5 cm BEV
    /// cell by default).
    pub collision_step: f32,
}

impl Default for MotionConfig {
    fn default() -> Self {
        MotionConfig {
            forward_step: 0.25,
            turn_angle_deg: 30.0,
            tilt_angle_deg: 30.0,
            min_pitch_deg: -60.0,
            max_pitch_deg: 30.0,
            max_steps: 500,
            max_climb: 0.2,
            collision_step: 0.05,
        }
    }
}

impl MotionConfig {
    /// Check the values make sense, naming the bad field.
    pub fn validate(&self) -> Result<(), MotionError> {
        let bad = |field: &'static str, reason: &str| {
            Err(MotionError::Config {
                field,
                reason: reason.to_string(),
            })
        };
        let positive = [
            ("forward_step", self.forward_step),
            ("turn_angle_deg", self.turn_angle_deg),
            ("tilt_angle_deg", self.tilt_angle_deg),
            ("max_climb", self.max_climb),
            ("collision_step", self.collision_step),
        ];
        for (field, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return bad(field, "must be a positive number");
            }
        }
        if !(self.min_pitch_deg.is_finite() && (-90.0..=0.0).contains(&self.min_pitch_deg)) {
            return bad("min_pitch_deg", "must be in -90..=0");
        }
        if !(self.max_pitch_deg.is_finite() && (0.0..=90.0).contains(&self.max_pitch_deg)) {
            return bad("max_pitch_deg", "must be in 0..=90");
        }
        if self.max_steps == 0 {
            return bad("max_steps", "must be at least 1");
        }
        Ok(())
    }
}

/// Problems with a motion model, a start or an action.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MotionError {
    #[error("motion config field `{field}`: {reason}")]
    Config { field: &'static str, reason: String },
    #[error("stair `{stair}`: floor index {floor} does not exist (the scene has {floors} floors)")]
    StairFloor { stair: String, floor: usize, floors: usize },
    #[error("floor {floor} does not exist (the scene has {floors} floors)")]
    NoSuchFloor { floor: usize, floors: usize },
    #[error("start ({x:.3}, {y:.3}) on floor {floor} is not on navigable floor")]
    StartNotNavigable { x: f32, y: f32, floor: usize },
    #[error("action {index} ({action}) comes after the episode ended ({reason})")]
    EpisodeOver {
        index: u32,
        action: Action,
        reason: EndReason,
    },
}

/// Why an episode ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EndReason {
    /// The agent called STOP.
    Stopped,
    /// The agent used all `max_steps` actions without STOP.
    StepLimit,
}

impl std::fmt::Display for EndReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            EndReason::Stopped => "STOP was called",
            EndReason::StepLimit => "the step limit was reached",
        })
    }
}

/// A stair with its floors' elevations resolved, and the tolerances motion
/// adds around the stair's own geometry ([`Stair::local`], [`Stair::contains`],
/// [`Stair::height_at`]).
#[derive(Debug, Clone)]
struct StairRamp {
    stair: Stair,
    lower: usize,
    upper: usize,
    lower_z: f32,
    upper_z: f32,
}

impl StairRamp {
    fn local(&self, p: [f32; 2]) -> (f32, f32) {
        self.stair.local(p)
    }

    fn run(&self) -> f32 {
        self.stair.run
    }

    fn contains(&self, p: [f32; 2]) -> bool {
        self.stair.contains(p)
    }

    /// On the footprint, or past its top edge by at most `tol`.
    fn on_ramp(&self, p: [f32; 2], tol: f32) -> bool {
        let (along, lateral) = self.local(p);
        along >= 0.0 && along - self.run() <= tol && lateral.abs() <= self.stair.half_width()
    }

    /// Within `tol` of the top edge, on either side, inside the stair's width.
    fn in_top_band(&self, p: [f32; 2], tol: f32) -> bool {
        let (along, lateral) = self.local(p);
        (along - self.run()).abs() <= tol && lateral.abs() <= self.stair.half_width()
    }

    /// Past the top edge by more than `tol`, inside the stair's width.
    fn beyond_top(&self, p: [f32; 2], tol: f32) -> bool {
        let (along, lateral) = self.local(p);
        // `along - run` as in `in_top_band`, so in floats no point is in neither
        along - self.run() > tol && lateral.abs() <= self.stair.half_width()
    }

    fn z_at(&self, p: [f32; 2]) -> f32 {
        self.stair.height_at(p, self.lower_z, self.upper_z)
    }
}

/// Where a plan point puts the agent: floor grid, surface height, stair.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Place {
    floor: usize,
    z: f32,
    stair: Option<usize>,
}

/// The motion model of one scene: config plus the scene's floors and stairs.
#[derive(Debug, Clone)]
pub struct MotionModel {
    config: MotionConfig,
    elevations: Vec<f32>,
    stairs: Vec<StairRamp>,
}

impl MotionModel {
    /// Build the model for `scene`; fails on a bad config or a stair naming a
    /// floor the scene does not have.
    pub fn new(scene: &Scene, config: MotionConfig) -> Result<MotionModel, MotionError> {
        config.validate()?;
        let elevations: Vec<f32> = scene.floors.iter().map(|f| f.elevation).collect();
        let stairs = scene
            .stairs
            .iter()
            .map(|s| ramp(s, &elevations))
            .collect::<Result<_, _>>()?;
        Ok(MotionModel {
            config,
            elevations,
            stairs,
        })
    }

    pub fn config(&self) -> &MotionConfig {
        &self.config
    }

    /// The agent standing at `(x, y)` of `floor` (a stair footprint reached
    /// from either of its floors counts as on the stair), level, facing `yaw`.
    pub fn start(&self, map: &dyn NavigableMap, floor: usize, x: f32, y: f32, yaw: f32) -> Result<Pose, MotionError> {
        if floor >= self.elevations.len() {
            return Err(MotionError::NoSuchFloor {
                floor,
                floors: self.elevations.len(),
            });
        }
        let from = Place {
            floor,
            z: self.elevations[floor],
            stair: None,
        };
        let place = self
            .candidates(from, [x, y])
            .into_iter()
            .flatten()
            .find(|p| map.is_navigable(p.floor, [x, y]))
            .ok_or(MotionError::StartNotNavigable { x, y, floor })?;
        Ok(Pose {
            x,
            y,
            floor: place.floor,
            z: place.z,
            yaw: wrap_angle(yaw),
            pitch: 0.0,
        })
    }

    /// Apply one action. Returns the new state and whether the action was a
    /// blocked move (then the state is unchanged). STOP changes nothing; the
    /// caller ends the episode.
    pub fn apply(&self, map: &dyn NavigableMap, state: &Pose, action: Action) -> (Pose, bool) {
        let c = &self.config;
        let mut next = *state;
        match action {
            Action::MoveForward => match self.forward(map, state) {
                Some(moved) => next = moved,
                None => return (*state, true),
            },
            Action::TurnLeft => next.yaw = wrap_angle(state.yaw + c.turn_angle_deg.to_radians()),
            Action::TurnRight => next.yaw = wrap_angle(state.yaw - c.turn_angle_deg.to_radians()),
            Action::LookUp => next.pitch = self.clamp_pitch(state.pitch + c.tilt_angle_deg.to_radians()),
            Action::LookDown => next.pitch = self.clamp_pitch(state.pitch - c.tilt_angle_deg.to_radians()),
            Action::Stop => {}
        }
        (next, false)
    }

    fn clamp_pitch(&self, pitch: f32) -> f32 {
        let lo = self.config.min_pitch_deg.to_radians();
        let hi = self.config.max_pitch_deg.to_radians();
        pitch.clamp(lo, hi)
    }

    /// The forward move, or `None` when it is blocked.
    fn forward(&self, map: &dyn NavigableMap, state: &Pose) -> Option<Pose> {
        let step = self.config.forward_step;
        let (s, c) = state.yaw.sin_cos();
        let start = [state.x, state.y];
        let end = [start[0] + c * step, start[1] + s * step];
        let samples = (step / self.config.collision_step).ceil().max(1.0) as usize;
        let mut place = Place {
            floor: state.floor,
            z: state.z,
            stair: self.stair_under(state),
        };
        for k in 1..=samples {
            let t = k as f32 / samples as f32;
            let q = [start[0] + (end[0] - start[0]) * t, start[1] + (end[1] - start[1]) * t];
            let next = self
                .candidates(place, q)
                .into_iter()
                .flatten()
                .find(|n| (n.z - place.z).abs() <= self.config.max_climb && map.is_navigable(n.floor, q))?;
            place = next;
        }
        Some(Pose {
            x: end[0],
            y: end[1],
            floor: place.floor,
            z: place.z,
            ..*state
        })
    }

    /// Is plan point `p` on a stair reached from `floor` (its lower or upper
    /// floor)? Episode starts avoid stairs.
    pub fn on_stair(&self, floor: usize, p: [f32; 2]) -> bool {
        self.stairs
            .iter()
            .any(|s| (s.lower == floor || s.upper == floor) && s.contains(p))
    }

    /// The stair the agent stands on, if any (the footprint plus the top-edge
    /// tolerance, on the stair's lower floor).
    fn stair_under(&self, state: &Pose) -> Option<usize> {
        let p = [state.x, state.y];
        let tol = self.config.collision_step;
        self.stairs
            .iter()
            .position(|s| s.lower == state.floor && s.on_ramp(p, tol))
    }

    /// Where the agent may be at `q` coming from `from` (one sample away),
    /// most likely first. Near a stair's top edge both the stair (lower
    /// floor's grid) and the landing (upper floor's grid) are offered, the
    /// side of the edge `q` lies on first: the grids' cells straddle the
    /// edge, so the other one answers where the preferred one has no cell.
    fn candidates(&self, from: Place, q: [f32; 2]) -> [Option<Place>; 2] {
        let tol = self.config.collision_step;
        let on = |i: usize, s: &StairRamp| Place {
            floor: s.lower,
            z: s.z_at(q),
            stair: Some(i),
        };
        let landing = |s: &StairRamp| Place {
            floor: s.upper,
            z: s.upper_z,
            stair: None,
        };
        let plain = |floor: usize| Place {
            floor,
            z: self.elevations[floor],
            stair: None,
        };
        // Near the top edge: the side q is on first, the other as fallback.
        let top_edge = |i: usize, s: &StairRamp| {
            let (t, _) = s.local(q);
            if t > s.run() {
                [Some(landing(s)), s.on_ramp(q, tol).then(|| on(i, s))]
            } else {
                [Some(on(i, s)), Some(landing(s))]
            }
        };
        if let Some(i) = from.stair {
            let s = &self.stairs[i];
            return if s.in_top_band(q, tol) {
                top_edge(i, s)
            } else if s.beyond_top(q, tol) {
                [Some(landing(s)), None]
            } else if s.on_ramp(q, tol) {
                [Some(on(i, s)), None]
            } else {
                // off the bottom or a side, onto the lower floor
                [Some(plain(s.lower)), None]
            };
        }
        for (i, s) in self.stairs.iter().enumerate() {
            if s.lower == from.floor && s.contains(q) {
                return [Some(on(i, s)), None];
            }
            if s.upper == from.floor && s.in_top_band(q, tol) {
                return top_edge(i, s);
            }
            if s.upper == from.floor && s.contains(q) {
                // into the stairwell other than across the top edge: the
                // height drop stops it (and ground truth fences it off)
                return [Some(on(i, s)), None];
            }
        }
        [Some(plain(from.floor)), None]
    }
}

fn ramp(s: &Stair, elevations: &[f32]) -> Result<StairRamp, MotionError> {
    for floor in [s.lower_floor, s.upper_floor] {
        if floor >= elevations.len() {
            return Err(MotionError::StairFloor {
                stair: s.id.clone(),
                floor,
                floors: elevations.len(),
            });
        }
    }
    Ok(StairRamp {
        stair: s.clone(),
        lower: s.lower_floor,
        upper: s.upper_floor,
        lower_z: elevations[s.lower_floor],
        upper_z: elevations[s.upper_floor],
    })
}

/// Wrap an angle into (-pi, pi].
pub fn wrap_angle(a: f32) -> f32 {
    use std::f32::consts::{PI, TAU};
    let mut w = a.rem_euclid(TAU);
    if w > PI {
        w -= TAU;
    }
    w
}

/// One action taken by a [`Walker`], for logs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepRecord {
    /// 1-based index of the action in the episode.
    pub step: u32,
    pub action: Action,
    /// The state after the action.
    pub state: Pose,
    /// The action was a blocked MOVE_FORWARD.
    pub collided: bool,
    /// Set on the action that ended the episode.
    pub ended: Option<EndReason>,
}

/// An episode in progress: the state plus the counters the metrics need.
/// The episode ends at STOP or after `max_steps` actions.
pub struct Walker<'a> {
    model: &'a MotionModel,
    map: &'a dyn NavigableMap,
    state: Pose,
    steps: u32,
    path_length: f32,
    collisions: u32,
    end: Option<EndReason>,
}

impl<'a> Walker<'a> {
    pub fn new(model: &'a MotionModel, map: &'a dyn NavigableMap, start: Pose) -> Walker<'a> {
        Walker {
            model,
            map,
            state: start,
            steps: 0,
            path_length: 0.0,
            collisions: 0,
            end: None,
        }
    }

    /// Take one action; an action after the end is an error.
    pub fn act(&mut self, action: Action) -> Result<StepRecord, MotionError> {
        if let Some(reason) = self.end {
            return Err(MotionError::EpisodeOver {
                index: self.steps + 1,
                action,
                reason,
            });
        }
        let (next, collided) = self.model.apply(self.map, &self.state, action);
        self.path_length += crate::sim::metrics::path_length(&[self.state.position(), next.position()]);
        self.state = next;
        self.steps += 1;
        self.collisions += u32::from(collided);
        if action == Action::Stop {
            self.end = Some(EndReason::Stopped);
        } else if self.steps >= self.model.config.max_steps {
            self.end = Some(EndReason::StepLimit);
        }
        Ok(StepRecord {
            step: self.steps,
            action,
            state: next,
            collided,
            ended: self.end,
        })
    }

    pub fn state(&self) -> &Pose {
        &self.state
    }

    pub fn steps(&self) -> u32 {
        self.steps
    }

    /// Metres walked so far (3D, so a stair counts its slope).
    pub fn path_length(&self) -> f32 {
        self.path_length
    }

    pub fn collisions(&self) -> u32 {
        self.collisions
    }

    /// `None` while the episode runs.
    pub fn end(&self) -> Option<EndReason> {
        self.end
    }

    /// The trajectory's summary for the metrics, given `d0` and the final
    /// distance to the goal.
    pub fn summary(
        &self,
        start_goal_distance: Option<f32>,
        final_distance: Option<f32>,
    ) -> crate::sim::metrics::TrajectorySummary {
        crate::sim::metrics::TrajectorySummary {
            stopped: self.end == Some(EndReason::Stopped),
            path_length: self.path_length,
            steps: self.steps,
            collisions: self.collisions,
            start_goal_distance,
            final_distance,
        }
    }
}
