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
