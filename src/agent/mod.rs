//! The PIGEON agent (docs/agent.md): online maps from depth, Points of Interest,
//! memory, markers and decisions, driving a robot through [`Observation`]s in
//! and [`Command`]s out.
//!
//! The agent sees only what a robot sees. It must not name ground truth or
//! scene geometry; `tests/it/agent_boundary.rs` fails the build if a file here
//! does. Its grids come from the neutral [`crate::grid`] module.

mod ask;
pub mod config;
pub mod decision;
pub mod frontier;
pub mod map;
pub mod markers;
pub mod memory;
mod navigator;
pub mod objects;
mod observation;
mod perceive;
mod picture;
pub mod planner;
mod poi;
pub mod prompts;
mod stagnation;
mod stairs;
mod view;

pub use config::AgentConfig;
pub use decision::{Candidate, Choice, Confirm, Decision, ImageSource, PoiKind, Policy, Reply, Task};
pub use frontier::Frontier;
pub use map::{CellBox, FloorMap, MapUpdate, Traversal};
pub use navigator::{Agent, AgentEnd, AgentStats};
pub use observation::{
    Body, CameraAxes, CameraPose, Colour, ColourSource, Command, Detection, Intrinsics, Label, Mask, Observation,
};
pub use planner::{PlanStep, Planner};
pub use view::{AgentView, PoiView, TargetView};

#[cfg(test)]
mod tests;
