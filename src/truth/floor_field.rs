//! Distances to a category's goals on one floor, walking on that floor only
//! (no stairs): "can the goal be reached without changing floors?".

use std::sync::Arc;

use crate::grid::{ChamferGraph, Search};
use crate::scene::Category;

/// Metres from every navigable cell of one floor to the nearest goal cell of
/// a category on the same floor, over that floor's own grid: the steps of
/// stairs starting on it cost their climb as in the house-wide graph, but no
/// path reaches another floor, so it is never shorter than the house-wide
/// field. Built on request by
/// [`GroundTruth::floor_field`](super::GroundTruth::floor_field) and cached.
#[derive(Debug, Clone)]
pub struct FloorField {
    category: Category,
    floor: usize,
    graph: Arc<ChamferGraph>,
    run: Search,
    has_goals: bool,
}

impl FloorField {
    /// The field from `seeds`, `(cell, cost units)`: goal cells at 0 and
    /// the cells just outside the goal regions at their distance to the edge.
    pub(crate) fn new(category: Category, floor: usize, graph: Arc<ChamferGraph>, seeds: &[(u32, u32)]) -> FloorField {
        let seeds: Vec<(u32, u32, u32)> = seeds
            .iter()
            .map(|&(c, units)| (graph.node(0, c as usize) as u32, 1, units))
            .collect();
        let run = graph.search_seeded(&seeds, None, true);
        FloorField {
            category,
            floor,
            has_goals: !run.sources().is_empty(),
            graph,
            run,
        }
    }

    /// The category measured to.
    pub fn category(&self) -> Category {
        self.category
    }

    /// The floor it covers.
    pub fn floor(&self) -> usize {
        self.floor
    }

    /// Does the floor hold any goal cell of the category?
    pub fn has_goals(&self) -> bool {
        self.has_goals
    }

    /// Metres from cell `index` of the floor to its nearest goal on the same
    /// floor; `None` off the navigable area or where none is reachable.
    pub fn cell(&self, index: usize) -> Option<f32> {
        if index >= self.graph.geometry().len() {
            return None;
        }
        self.run.metres(self.graph.node(0, index))
    }
}
