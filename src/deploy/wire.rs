//! The messages of the step API, as they cross the wire
//! (`schemas/deploy-*.schema.json`). Requests are read strictly (an unknown
//! field is an error naming it); answers carry what an operator needs to
//! see why the robot goes where it goes.

use serde::{Deserialize, Serialize};

use crate::agent::{AgentView, Candidate, Choice, Command};

/// `POST /v1/sessions`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OpenSession {
    /// The category to find (`bed`, `tv_monitor`, ...).
    pub goal: String,
    /// The depth camera: its resolution and pinhole intrinsics (pixels).
    pub depth_camera: CameraSpec,
    /// The colour camera, when its resolution differs from the depth
    /// camera's (same pose: depth registered to colour or vice versa).
    #[serde(default)]
    pub rgb_camera: Option<CameraSpec>,
    /// Readings outside `[min_m, max_m]` are no reading.
    pub depth_range: DepthRange,
    pub mount: Mount,
    pub steps: StepSizes,
    /// A label for logs and recordings (a robot's name).
    #[serde(default)]
    pub label: Option<String>,
}

/// A pinhole camera.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraSpec {
    pub width: u32,
    pub height: u32,
    pub fx: f32,
    pub fy: f32,
    pub cx: f32,
    pub cy: f32,
}

/// The depth sensor's trusted range, metres.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DepthRange {
    pub min_m: f32,
    pub max_m: f32,
}

/// Where the camera sits on the robot.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mount {
    /// Height of the optical centre above the floor under the robot, metres.
    pub height_m: f32,
}

/// The motions the robot can execute when told a discrete action.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StepSizes {
    pub forward_m: f32,
    pub turn_deg: f32,
    /// LOOK_UP / LOOK_DOWN; a robot without a tilting camera gives any
    /// value (the agent does not ask for tilts by default).
    #[serde(default = "default_tilt")]
    pub tilt_deg: f32,
}

fn default_tilt() -> f32 {
    30.0
}

/// The answer to `POST /v1/sessions`.
#[derive(Debug, Clone, Serialize)]
pub struct SessionOpened {
    pub session: String,
    pub goal: String,
    /// The policy answering decisions (`vlm` or `random`).
    pub policy: &'static str,
    /// Where the session is recorded, when it is.
    pub recording: Option<String>,
}

/// `POST /v1/sessions/{id}/step`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StepRequest {
    /// Seconds (any epoch; never decreasing within a session).
    pub timestamp: f64,
    pub rgb: Image,
    pub depth: Image,
    pub pose: PoseIn,
    /// The robot's own detections, in depth-image pixels. Absent: the
    /// server's detector service is asked (or none is seen).
    #[serde(default)]
    pub detections: Option<Vec<DetectionIn>>,
}

/// An encoded image.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Image {
    /// `jpeg` or `png` (colour); `png16_mm` (16-bit grey PNG, millimetres,
    /// 0 = no reading) or `f32_m` (raw little-endian float32, metres, row-major).
    pub format: String,
    /// The bytes, base64 (standard alphabet, padded).
    pub data: String,
}

/// The camera's pose in the robot's odometry frame: metres, z up, yaw
/// counter-clockwise from +x, pitch positive looking up, radians.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseIn {
    pub x: f32,
    pub y: f32,
    pub z: f32,
    pub yaw: f32,
    #[serde(default)]
    pub pitch: f32,
}

/// One detection the robot's own detector made.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DetectionIn {
    /// A category name, or `stairs`.
    pub category: String,
    pub confidence: f32,
    /// `[x0, y0, width, height]` in pixels; the mask's frame when `rle` is given.
    #[serde(rename = "box")]
    pub bbox: [u32; 4],
    /// Run lengths over the box, row-major, alternating off and on, starting
    /// with off (a first run of 0 when the top-left pixel is on); absent,
    /// the whole box is the object.
    #[serde(default)]
    pub rle: Option<Vec<u32>>,
}

/// What the robot does next.
#[derive(Debug, Clone, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum CommandOut {
    /// Execute `action` (a robot with its own local planner may drive to
    /// `waypoint` instead, posting observations as it goes).
    Action {
        action: Command,
        waypoint: Option<Waypoint>,
        /// The step (observation index) this command answers.
        observation: u32,
    },
    /// Do not move; keep posting observations. A decision is in progress.
    Wait { reason: &'static str },
    /// The episode is over; the session takes no more steps.
    Stop {
        end: Option<crate::agent::AgentEnd>,
        observation: u32,
    },
}

/// A point in the odometry frame the agent walks to.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Waypoint {
    pub x: f32,
    pub y: f32,
    /// The agent's estimate of the floor's height there.
    pub floor_z: f32,
}

/// A decision the policy is answering now.
#[derive(Debug, Clone, Serialize)]
pub struct PendingOut {
    pub task: &'static str,
    pub step: u32,
    pub candidates: Vec<Candidate>,
    /// Milliseconds since it was asked.
    pub waiting_ms: f64,
}

/// A decision answered.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct DecisionOut {
    pub task: String,
    pub step: u32,
    pub candidates: Vec<Candidate>,
    pub prompt: String,
    pub choice: Choice,
    pub reply: Option<String>,
    pub unreadable: bool,
    pub latency_ms: Option<f64>,
    pub error: Option<String>,
}

/// The answer to a step.
#[derive(Debug, Clone, Serialize)]
pub struct StepResponse {
    pub session: String,
    pub command: CommandOut,
    /// The decision in progress, if any.
    pub pending: Option<PendingOut>,
    /// Decisions answered on the way to this command.
    pub decisions: Vec<DecisionOut>,
    pub agent: AgentView,
    /// Whether this step's observation was taken in: true for a fresh
    /// command and for the "wait" of the step that raised a decision; false
    /// for the steps posted while it is pending and for the one that gets
    /// its command.
    pub observation_used: bool,
    /// Milliseconds the server spent on this step's observation: decoding
    /// and checking it (and the detector service's call), and the agent's
    /// step (maps, PoIs, planning, and any decision answered at once); 0
    /// when it was not taken in now.
    pub decode_ms: f64,
    pub act_ms: f64,
}

/// `GET /v1/sessions/{id}`.
#[derive(Debug, Clone, Serialize)]
pub struct SessionState {
    pub session: String,
    pub goal: String,
    pub label: Option<String>,
    pub policy: &'static str,
    pub observations_posted: u64,
    pub observations_used: u64,
    pub stopped: bool,
    pub pending: Option<PendingOut>,
    pub last_command: Option<Command>,
    pub decisions: u32,
    pub agent: AgentView,
    pub idle_secs: f64,
}

/// The answer to `DELETE /v1/sessions/{id}`.
#[derive(Debug, Clone, Serialize)]
pub struct SessionClosed {
    pub session: String,
    pub observations_used: u64,
    pub decisions: u32,
    pub recording: Option<String>,
}
