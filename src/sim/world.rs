//! What the simulator asks of the world: where the agent may stand and how
//! far the goal is. Ground truth answers both; tests answer with closures or
//! small hand-built maps, so motion, sampling and metrics are testable without
//! building a scene's BEV layers.

use crate::scene::Category;

/// Where the walkable floor is. Ground truth implements it with its eroded
/// navigable grid.
pub trait NavigableMap {
    /// Can the agent's centre stand at plan point `p` of floor `floor`?
    /// On a stair footprint the question is asked of the stair's lower floor.
    fn is_navigable(&self, floor: usize, p: [f32; 2]) -> bool;
}

impl<F: Fn(usize, [f32; 2]) -> bool> NavigableMap for F {
    fn is_navigable(&self, floor: usize, p: [f32; 2]) -> bool {
        self(floor, p)
    }
}

/// Geodesic distance to a category's goal region (all goal cells of all its
/// instances), metres; `None` when unreachable from `p` or absent.
pub trait GoalDistance {
    fn distance_to(&self, category: Category, floor: usize, p: [f32; 2]) -> Option<f32>;
}

/// Both questions: what the sampler and `sim walk` need.
pub trait World: NavigableMap + GoalDistance {}

impl<T: NavigableMap + GoalDistance> World for T {}

/// Ground truth answers with its eroded navigable grid.
impl NavigableMap for crate::truth::GroundTruth {
    fn is_navigable(&self, floor: usize, p: [f32; 2]) -> bool {
        crate::truth::GroundTruth::is_navigable(self, floor, p)
    }
}

/// Ground truth answers with the category's cached multi-source distance
/// field, whose sources are the goal cells of every instance: the value is
/// the geodesic distance to the goal region (0 inside it).
impl GoalDistance for crate::truth::GroundTruth {
    fn distance_to(&self, category: Category, floor: usize, p: [f32; 2]) -> Option<f32> {
        crate::truth::GroundTruth::distance_to(self, category, floor, p)
    }
}
