//! Geodesic distance fields: distance from every navigable cell of every
//! floor to the nearest goal cell of a category.

use crate::scene::Category;

use super::graph::{DialResult, NavGraph};
use super::grid::GridGeometry;

/// Metres to the nearest goal for every cell of every floor, plus which
/// object instance that nearest goal belongs to. Built once per (scene,
/// category) by [`GroundTruth::distance_field`](super::GroundTruth::distance_field)
/// and shared behind an `Arc`.
#[derive(Debug, Clone)]
pub struct DistanceField {
    category: Option<Category>,
    geometry: GridGeometry,
    floors: usize,
    /// Metres; `NAN` off the navigable area, `INFINITY` navigable but cut off
    /// from every goal. Never leaves this type: queries answer `None`.
    metres: Vec<f32>,
    /// Object index (into `Scene::objects()`) + 1 of the nearest goal; 0 none.
    nearest: Vec<u32>,
    object_floors: Vec<usize>,
    goal_floors: Vec<bool>,
}

impl DistanceField {
    /// Turn a Dial run into metres. `labels` are object index + 1.
    pub(crate) fn from_dial(
        category: Option<Category>,
        graph: &NavGraph,
        run: DialResult,
        object_floors: Vec<usize>,
        goal_floors: Vec<bool>,
    ) -> DistanceField {
        let unit = graph.metres_per_unit();
        let metres = run
            .dist
            .iter()
            .enumerate()
            .map(|(i, &d)| {
                if !graph.is_navigable(i) {
                    f32::NAN
                } else if d == u32::MAX {
                    f32::INFINITY
                } else {
                    d as f32 * unit
                }
            })
            .collect();
        DistanceField {
            category,
            geometry: *graph.geometry(),
            floors: graph.floors(),
            metres,
            nearest: run.label,
            object_floors,
            goal_floors,
        }
    }

    /// The category whose goals this field measures to (`None` for a
    /// single-point field).
    pub fn category(&self) -> Option<Category> {
        self.category
    }

    /// The grid the field is laid on (the scene's BEV grid).
    pub fn geometry(&self) -> &GridGeometry {
        &self.geometry
    }

    /// Number of floors.
    pub fn floors(&self) -> usize {
        self.floors
    }

    /// Metres from cell `index` of `floor` to the nearest goal; `None` off the
    /// navigable area or where no goal can be reached.
    pub fn cell(&self, floor: usize, index: usize) -> Option<f32> {
        if floor >= self.floors || index >= self.geometry.len() {
            return None;
        }
        let v = self.metres[floor * self.geometry.len() + index];
        v.is_finite().then_some(v)
    }

    /// Is cell `index` of `floor` navigable (whether or not a goal is reachable)?
    pub fn cell_navigable(&self, floor: usize, index: usize) -> bool {
        floor < self.floors
            && index < self.geometry.len()
            && !self.metres[floor * self.geometry.len() + index].is_nan()
    }

    /// Metres from the cell holding plan point `p` on `floor`; no snapping.
    pub fn at(&self, floor: usize, p: [f32; 2]) -> Option<f32> {
        self.cell(floor, self.geometry.index_of(p)?)
    }

    /// Object index (position in `Scene::objects()`) of the goal nearest to
    /// cell `index` of `floor`.
    pub fn nearest_object(&self, floor: usize, index: usize) -> Option<usize> {
        self.cell(floor, index)?;
        match self.nearest[floor * self.geometry.len() + index] {
            0 => None,
            l => Some(l as usize - 1),
        }
    }

    /// Floor of the goal nearest to cell `index` of `floor`.
    pub fn nearest_goal_floor(&self, floor: usize, index: usize) -> Option<usize> {
        self.nearest_object(floor, index).and_then(|o| self.object_floors.get(o).copied())
    }

    /// Does `floor` hold at least one goal cell of this category?
    pub fn goal_on_floor(&self, floor: usize) -> bool {
        self.goal_floors.get(floor).copied().unwrap_or(false)
    }

    /// Does the field have any goal at all?
    pub fn has_goals(&self) -> bool {
        self.goal_floors.iter().any(|&b| b)
    }

    /// Raw metres of one floor (`NAN` off navigable, `INFINITY` unreachable),
    /// for drawing heat maps inside this module.
    pub(crate) fn floor_metres(&self, floor: usize) -> &[f32] {
        let n = self.geometry.len();
        &self.metres[floor * n..(floor + 1) * n]
    }
}
