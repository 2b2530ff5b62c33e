//! The simulator (docs/simulator.md): the agent's eyes (`render`), legs (`motion`)
//! and object detector (`detector`), the one [`Pose`] they share, the
//! episodes it runs (`episode`, `sampler`), the metrics that score them
//! (`metrics`) and what it asks of ground truth (`world`). [`Env`] puts them
//! together behind the agent boundary; [`Judge`] answers ground-truth
//! questions for those allowed to ask.

pub mod colour;
pub mod detector;
pub mod env;
pub mod episode;
pub mod judge;
pub mod metrics;
pub mod motion;
mod pose;
pub mod render;
pub mod sampler;
pub mod world;

pub use detector::{Detector, DetectorConfig};
pub use env::{Env, EnvConfig, EnvError, EpisodeStart};
pub use judge::Judge;
pub use pose::Pose;
