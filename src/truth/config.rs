//! Ground-truth parameters and errors.

use serde::{Deserialize, Serialize};

/// Parameters of the BEV grid, navigability and goal regions. The defaults
/// are the HM3D ObjectNav setting (docs/ground-truth.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TruthConfig {
    /// Cell edge, metres.
    pub cell: f32,
    /// Free space is eroded by this radius so the agent's body fits.
    pub agent_radius: f32,
    /// Objects whose bottom is at least this high above the floor do not
    /// block walking (pictures, wall-mounted TVs, wall shelves).
    pub agent_height: f32,
    /// A goal region holds navigable cells within this horizontal distance
    /// of the object's footprint.
    pub goal_radius: f32,
    /// Empty border around the scene's bounds, metres.
    pub margin: f32,
    /// A query point off the navigable area snaps to the nearest navigable
    /// cell within this distance (the walked distance to it is added).
    pub snap_radius: f32,
    /// Refuse grids with more cells than this per floor (bad input guard).
    pub max_cells_per_floor: usize,
}

impl Default for TruthConfig {
    fn default() -> Self {
        TruthConfig {
            cell: 0.05,
            agent_radius: 0.18,
            agent_height: 0.88,
            goal_radius: 1.0,
            margin: 0.5,
            snap_radius: 0.1,
            max_cells_per_floor: 16_000_000,
        }
    }
}

impl TruthConfig {
    pub(crate) fn validate(&self) -> Result<(), TruthError> {
        let bad = |field: &'static str, reason: &str| {
            Err(TruthError::Config {
                field,
                reason: reason.to_string(),
            })
        };
        if !(self.cell.is_finite() && self.cell >= 0.005 && self.cell <= 1.0) {
            return bad("cell", "must be between 0.005 and 1.0 metres");
        }
        if !(self.agent_radius.is_finite() && self.agent_radius >= 0.0 && self.agent_radius < 2.0) {
            return bad("agent_radius", "must be in [0, 2) metres");
        }
        if !(self.agent_height.is_finite() && self.agent_height > 0.0) {
            return bad("agent_height", "must be positive");
        }
        if !(self.goal_radius.is_finite() && self.goal_radius >= 0.0 && self.goal_radius < 10.0) {
            return bad("goal_radius", "must be in [0, 10) metres");
        }
        if !(self.margin.is_finite() && self.margin >= 3.0 * self.cell) {
            return bad("margin", "must be at least three cells");
        }
        if !(self.snap_radius.is_finite() && self.snap_radius >= 0.0 && self.snap_radius <= 1.0) {
            return bad("snap_radius", "must be in [0, 1] metres");
        }
        Ok(())
    }
}

/// Why ground truth could not be built for a scene.
#[derive(Debug, thiserror::Error)]
pub enum TruthError {
    #[error("ground-truth config field `{field}`: {reason}")]
    Config { field: &'static str, reason: String },
    #[error("scene '{scene}': {item}: field `{field}`: {reason}")]
    Scene {
        scene: String,
        item: String,
        field: &'static str,
        reason: String,
    },
}
