//! Geodesic distance fields: distance from every navigable cell of every
//! floor to the nearest goal cell of a category.

use crate::scene::Category;

use std::sync::Arc;

use super::graph::{DialResult, NavGraph, Packed, is_reached, packed_dist};
use crate::grid::GridGeometry;

/// Metres to the nearest goal for every cell of every floor, plus which
/// object instance that nearest goal belongs to. Built once per (scene,
/// category) by [`GroundTruth::distance_field`](super::GroundTruth::distance_field)
/// and shared behind an `Arc`.
#[derive(Clone)]
pub struct DistanceField {
    category: Option<Category>,
    geometry: GridGeometry,
    floors: usize,
    /// Dial state per node (distance in cost units and the last move of its
    /// shortest path); 0 off the navigable area, an unreached mark where no goal
    /// can be reached. Never leaves this type: queries answer `None`.
    state: Vec<Packed>,
    /// Source nodes, sorted, with their labels (object index + 1).
    sources: Vec<(u32, u32)>,
    graph: Arc<NavGraph>,
    metres_per_unit: f32,
    object_floors: Vec<usize>,
    goal_floors: Vec<bool>,
}

impl std::fmt::Debug for DistanceField {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DistanceField")
            .field("category", &self.category)
            .field("geometry", &self.geometry)
            .field("floors", &self.floors)
            .field("goal_floors", &self.goal_floors)
            .finish()
    }
}

impl DistanceField {
    /// Wrap a Dial run. Its labels are object index + 1.
    pub(crate) fn from_dial(
        category: Option<Category>,
        graph: &Arc<NavGraph>,
        run: DialResult,
        object_floors: Vec<usize>,
        goal_floors: Vec<bool>,
    ) -> DistanceField {
        DistanceField {
            category,
            geometry: *graph.geometry(),
            floors: graph.floors(),
            state: run.state,
            sources: run.sources,
            graph: graph.clone(),
            metres_per_unit: graph.metres_per_unit(),
            object_floors,
            goal_floors,
        }
    }

    fn state(&self, floor: usize, index: usize) -> Option<Packed> {
        if floor >= self.floors || index >= self.geometry.len() {
            return None;
        }
        Some(self.state[self.graph.node(floor, index)])
    }

    fn reached(&self, floor: usize, index: usize) -> Option<Packed> {
        self.state(floor, index).filter(|&p| is_reached(p))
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
        self.reached(floor, index)
            .map(|p| packed_dist(p) as f32 * self.metres_per_unit)
    }

    /// Is cell `index` of `floor` navigable (whether or not a goal is reachable)?
    pub fn cell_navigable(&self, floor: usize, index: usize) -> bool {
        self.state(floor, index).is_some_and(|p| p != 0)
    }

    /// Metres from the cell holding plan point `p` on `floor`; no snapping.
    pub fn at(&self, floor: usize, p: [f32; 2]) -> Option<f32> {
        self.cell(floor, self.geometry.index_of(p)?)
    }

    /// Object index (position in `Scene::objects()`) of the goal nearest to
    /// cell `index` of `floor`.
    pub fn nearest_object(&self, floor: usize, index: usize) -> Option<usize> {
        self.reached(floor, index)?;
        let node = self.graph.node(floor, index);
        let source = self.graph.source_of(&self.state, node)?;
        let k = self.sources.binary_search_by_key(&source, |&(s, _)| s).ok()?;
        match self.sources[k].1 {
            0 => None,
            l => Some(l as usize - 1),
        }
    }

    /// Floor of the goal nearest to cell `index` of `floor`.
    pub fn nearest_goal_floor(&self, floor: usize, index: usize) -> Option<usize> {
        self.nearest_object(floor, index)
            .and_then(|o| self.object_floors.get(o).copied())
    }

    /// Does `floor` hold at least one goal cell of this category?
    pub fn goal_on_floor(&self, floor: usize) -> bool {
        self.goal_floors.get(floor).copied().unwrap_or(false)
    }

    /// Does the field have any goal at all?
    pub fn has_goals(&self) -> bool {
        self.goal_floors.iter().any(|&b| b)
    }

    /// Largest finite distance over all floors (0 without any).
    pub fn max_distance(&self) -> f32 {
        let max_units = self
            .state
            .iter()
            .filter(|&&p| is_reached(p))
            .map(|&p| packed_dist(p))
            .max()
            .unwrap_or(0);
        max_units as f32 * self.metres_per_unit
    }
}
