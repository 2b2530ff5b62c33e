//! Neutral grid geometry and searches over any occupancy mask.
//!
//! Ground truth builds its BEV layers on these grids and the agent builds its
//! online maps and plans on them, so neither has to import the other: this
//! module knows nothing of scenes, ground truth or observations.

mod geometry;

pub use geometry::GridGeometry;
