//! Neutral grid geometry and searches over any occupancy mask.
//!
//! Ground truth builds its BEV layers on these grids and the agent builds its
//! online maps and plans on them, so neither has to import the other: this
//! module knows nothing of scenes, ground truth or observations.
//!
//! - [`GridGeometry`]: where cells are in the world.
//! - [`erode`] / [`squared_distance_to`]: shrink free space by a body radius.
//! - [`SummedArea`]: count set cells in any box in O(1).
//! - [`ChamferGraph`] / [`GraphBuilder`]: a 32-neighbour walking graph over
//!   one or more layers (with costlier cells and extra links), searched by
//!   a bucket-queue Dijkstra ([`ChamferGraph::search`]);
//!   [`geodesic_distances`] is the one-call form for a single mask.

mod chamfer;
mod dial;
mod erode;
mod geometry;
mod graph;
mod summed;

pub use dial::{Search, geodesic_distances};
pub use erode::{erode, squared_distance_to};
pub use geometry::GridGeometry;
pub use graph::{ChamferGraph, GraphBuilder, MAX_COST_CLASSES, MAX_LABEL};
pub use summed::SummedArea;
