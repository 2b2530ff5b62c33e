//! The simulator (SPEC §5): the agent's eyes (renderer) and legs (motion),
//! the episodes it runs and the metrics that score them.

pub mod episode;
pub mod metrics;
pub mod motion;
pub mod sampler;
pub mod world;
