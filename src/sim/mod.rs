//! The simulator (SPEC §5): the agent's eyes (`render`) and legs
//! (`motion`), the episodes it runs (`episode`, `sampler`), the metrics that
//! score them (`metrics`) and what it asks of ground truth (`world`).

pub mod episode;
pub mod metrics;
pub mod motion;
pub mod render;
pub mod sampler;
pub mod world;
