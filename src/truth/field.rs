//! Geodesic distance fields: distance from every navigable cell of every
//! floor to the nearest goal cell of a category.

use crate::scene::Category;

use std::sync::Arc;

use super::graph::NavGraph;
use crate::grid::{GridGeometry, Search};

/// Metres to the nearest goal for every cell of every floor, plus which
/// object instance that nearest goal belongs to. Built once per (scene,
/// category) by [`GroundTruth::distance_field`](super::GroundTruth::distance_field)
/// and shared behind an `Arc`.
#[derive(Clone)]
pub struct DistanceField {
    category: Option<Category>,
    geometry: GridGeometry,
    floors: usize,
    /// The search over the house's walking graph (distance in cost units
    /// and the last move of each node's shortest path; sources labelled
    /// object index + 1). Never leaves this type: queries answer `None`
    /// off the navigable area or where no goal can be reached.
    run: Search,
    graph: Arc<NavGraph>,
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
    /// Wrap a search. Its labels are object index + 1.
    pub(crate) fn from_search(
        category: Option<Category>,
        graph: &Arc<NavGraph>,
        run: Search,
        object_floors: Vec<usize>,
        goal_floors: Vec<bool>,
    ) -> DistanceField {
        DistanceField {
            category,
            geometry: *graph.geometry(),
            floors: graph.layers(),
            run,
            graph: graph.clone(),
            object_floors,
            goal_floors,
        }
    }

    /// The graph node of a cell, `None` off the floors or the grid.
    fn node(&self, floor: usize, index: usize) -> Option<usize> {
        (floor < self.floors && index < self.geometry.len()).then(|| self.graph.node(floor, index))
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
        self.run.metres(self.node(floor, index)?)
    }

    /// Is cell `index` of `floor` navigable (whether or not a goal is reachable)?
    pub fn cell_navigable(&self, floor: usize, index: usize) -> bool {
        self.node(floor, index).is_some_and(|n| self.run.is_navigable(n))
    }

    /// Metres from the cell holding plan point `p` on `floor`; no snapping.
    pub fn at(&self, floor: usize, p: [f32; 2]) -> Option<f32> {
        self.cell(floor, self.geometry.index_of(p)?)
    }

    /// The distance at plan point `p` given its snap to cell `index`
    /// (`extra` metres away): interpolated where `p` is on the navigable
    /// area, else the snapped cell's value plus the snap. The one reading
    /// every caller uses, so the labeller, the oracle, the metrics and
    /// `pigeon scene distance` agree to the bit.
    pub fn at_snapped(&self, floor: usize, p: [f32; 2], index: usize, extra: f32) -> Option<f32> {
        if extra == 0.0
            && let Some(d) = self.interpolated(floor, p)
        {
            return Some(d);
        }
        self.cell(floor, index).map(|d| d + extra)
    }

    /// Metres at plan point `p` on `floor`, interpolated bilinearly between
    /// the centres of the four cells round it; `None` unless all four are
    /// reached. A cell's value holds at its centre only (up to 3.5 cm off
    /// elsewhere in the cell); the distance is close to linear over two
    /// cells away from goals and ridges, so this is exact to a fraction of a
    /// millimetre there.
    pub fn interpolated(&self, floor: usize, p: [f32; 2]) -> Option<f32> {
        let g = &self.geometry;
        let fx = (p[0] - g.origin[0]) / g.cell - 0.5;
        let fy = (p[1] - g.origin[1]) / g.cell - 0.5;
        let (c0, r0) = (fx.floor(), fy.floor());
        if !(c0 >= 0.0 && r0 >= 0.0) || c0 as usize + 1 >= g.width || r0 as usize + 1 >= g.height {
            return None;
        }
        let (tx, ty) = (fx - c0, fy - r0);
        let (c, r) = (c0 as usize, r0 as usize);
        let v = |dc: usize, dr: usize| self.cell(floor, g.index(c + dc, r + dr));
        let (a, b, d, e) = (v(0, 0)?, v(1, 0)?, v(0, 1)?, v(1, 1)?);
        let low = a + (b - a) * tx;
        let high = d + (e - d) * tx;
        Some(low + (high - low) * ty)
    }

    /// Object index (position in `Scene::objects()`) of the goal nearest to
    /// cell `index` of `floor`.
    pub fn nearest_object(&self, floor: usize, index: usize) -> Option<usize> {
        let node = self.node(floor, index)?;
        self.run.units(node)?;
        match self.run.label_of(&self.graph, node)? {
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
        self.run.max_units() as f32 * self.run.metres_per_unit()
    }
}
