//! The simulator (SPEC §5): the agent's eyes (`render`) and legs
//! (`motion`), the one [`Pose`] both use, the episodes it runs (`episode`, `sampler`), the metrics that
//! score them (`metrics`) and what it asks of ground truth (`world`).

pub mod episode;
pub mod metrics;
pub mod motion;
mod pose;
pub mod render;
pub mod sampler;
pub mod world;

pub use pose::Pose;
