//! Ground truth (docs/ground-truth.md): everything a verifiable target is computed from.
//!
//! From a [`Scene`](crate::scene::Scene) we build, per floor, bird's-eye
//! layers on one shared 5 cm grid (navigable, walls, doors, object instances,
//! rooms, stairs), a goal region per object instance, and on demand geodesic
//! distance fields per category (multi-source, across floors through stairs,
//! cached). `check` turns these into a list of problems with a scene; `bev`
//! draws them as pictures. This module reads `scene` only.

pub mod bev;
pub mod check;
mod config;
mod field;
mod floor_field;
mod goals;
mod graph;

mod ground;
mod layers;
mod raster;
mod walls;

pub use crate::grid::GridGeometry;
pub use check::{CheckReport, Problem, check_scene};
pub use config::{TruthConfig, TruthError};
pub use field::DistanceField;
pub use floor_field::FloorField;
pub use goals::GoalRegion;
pub use ground::GroundTruth;
pub use layers::FloorLayers;
