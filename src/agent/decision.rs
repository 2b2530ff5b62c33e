//! A decision the agent asks of its policy (docs/rewards.md), and the reply.
//!
//! The images in a [`Decision`] are exactly what a VLM gets (markers drawn)
//! and what the collector stores; the prompt holds one `<image>` tag per
//! image, in order. The candidates carry their map points so a policy or a
//! labeller with ground truth can judge them; a VLM sees only the numbers.

use image::RgbImage;
use serde::{Deserialize, Serialize};

use super::observation::CameraPose;
use crate::scene::Category;

pub use crate::reward::answer::{StairWay, Task};

/// What kind of Point of Interest a candidate is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PoiKind {
    Frontier,
    SuspectObject,
    Stair,
    FloorSummary,
}

/// One numbered option of a decision.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Candidate {
    /// The number drawn on the marker, 1-based (0 means "unsure" in a reply).
    pub marker: u32,
    pub kind: PoiKind,
    /// Plan point the agent would walk to, world metres.
    pub point: [f32; 2],
    /// Height of the floor that point is on (the agent's estimate of the
    /// floor level, world metres). Ground truth resolves its floor from this.
    pub floor_z: f32,
    /// For a stair candidate: +1 leads up, -1 down; 0 otherwise.
    pub stair_direction: i8,
}

/// Where an image of a decision came from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum ImageSource {
    /// A camera view captured at this step of the episode, from this pose.
    View { step: u32, pose: CameraPose },
    /// The agent's own bird's-eye map (stagnation review).
    Map,
}

/// One question to the policy.
#[derive(Debug, Clone)]
pub struct Decision {
    pub task: Task,
    pub goal: Category,
    /// Episode step at which the agent asks (0-based count of actions taken).
    pub step: u32,
    /// Images as the policy sees them, markers drawn.
    pub images: Vec<RgbImage>,
    /// Where each image came from, one per image.
    pub sources: Vec<ImageSource>,
    /// The prompt text, one `<image>` tag per image in order.
    pub prompt: String,
    /// Numbered options (selections); for `stagnation_ban` the PoI under review
    /// and the best other one; for `object_confirm` the suspect object's
    /// viewpoint; for `stair_type` the stair object's plan centre (marker 1,
    /// outlined in the view); empty for `floor_switch`.
    pub candidates: Vec<Candidate>,
    /// `object_confirm`: the suspect object's estimated centre; `stair_type`:
    /// the stair object's (world metres).
    pub object_center: Option<[f32; 3]>,
    /// Height of the floor the agent stands on (its estimate), world metres.
    pub floor_z: f32,
    /// The agent's own position (plan point) when it asks.
    pub agent_point: [f32; 2],
}

/// A confirmation answer (docs/rewards.md's four words).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Confirm {
    True,
    False,
    Unconfirmed,
    Outdoor,
}

/// What the policy answered, already read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Choice {
    /// A marker number; 0 when the policy is unsure.
    Select(u32),
    Confirm(Confirm),
    /// `floor_switch` (true = go to another floor) and `stagnation_ban` (true = ban).
    YesNo(bool),
    /// `stair_type`: what the outlined stair is, seen from this floor.
    Stair(StairWay),
}

/// A policy's reply with what the records need to know about how it was made.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Reply {
    pub choice: Choice,
    /// The raw text of a model's response, when there was one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub text: Option<String>,
    /// The collection policy: the probability of a greedy pick it used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub greedy_probability: Option<f32>,
    /// The collection policy: whether this pick was the greedy one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub greedy: Option<bool>,
    /// The response could not be read (then `choice` is the fallback).
    #[serde(default)]
    pub unreadable: bool,
}

impl Reply {
    pub fn of(choice: Choice) -> Reply {
        Reply {
            choice,
            text: None,
            greedy_probability: None,
            greedy: None,
            unreadable: false,
        }
    }
}

/// Anything that answers the agent's decisions: an oracle with ground truth,
/// the collection policy, a random one, or a served VLM.
pub trait Policy {
    fn decide(&mut self, decision: &Decision) -> Reply;
}
