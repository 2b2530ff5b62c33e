//! The walking graph of a whole house: every floor's navigable cells as one
//! layer of a [`ChamferGraph`], stair cells in a cost class of their own
//! (their moves also climb), and the top row of each stair's cells linked to
//! the upper floor's cells past its top edge.
//!
//! Only the stair-specific wiring lives here; the graph layout and the
//! bucket-queue Dijkstra that measures every distance are `crate::grid`'s.

use std::ops::Deref;

use crate::grid::{ChamferGraph, GraphBuilder, MAX_COST_CLASSES};
use crate::scene::{Scene, Stair};

use super::layers::FloorLayers;

/// Most stairs a scene may have (each stair is one cost class).
pub(crate) const MAX_STAIRS: usize = MAX_COST_CLASSES;
/// Largest source label (object index + 1) a distance field may carry.
pub(crate) const MAX_LABEL: u32 = crate::grid::MAX_LABEL;

/// The house's walking graph and how many links each stair got.
pub(crate) struct NavGraph {
    graph: ChamferGraph,
    /// Number of top-edge links of each stair.
    stair_links: Vec<usize>,
}

impl Deref for NavGraph {
    type Target = ChamferGraph;

    fn deref(&self) -> &ChamferGraph {
        &self.graph
    }
}

impl NavGraph {
    /// Every floor's navigable cells as one layer each, each stair's steps
    /// in a cost class of its own, each stair's top joined to its landing.
    pub fn build(scene: &Scene, floors: &[FloorLayers]) -> NavGraph {
        let mut b = GraphBuilder::new(*floors[0].geometry(), all_navigable(floors));
        let mut stair_links = vec![0usize; scene.stairs.len()];
        for (si, s) in scene.stairs.iter().enumerate() {
            let Some(class) = b.add_cost_class(|dx, dy| s.step_length(dx, dy)) else {
                break; // layers::validate_scene refuses more stairs than classes
            };
            let steps = step_cells(&floors[s.lower_floor], si);
            for &i in &steps {
                b.set_class(s.lower_floor, i, class);
            }
            stair_links[si] = link_top_to_landing(&mut b, s, &steps, &floors[s.upper_floor]);
        }
        NavGraph {
            graph: b.build(),
            stair_links,
        }
    }

    /// The walking graph of one floor alone: its navigable cells, the steps
    /// of stairs starting on it at their climbing cost, and no links, so no
    /// path leaves the floor.
    pub fn floor_only(stairs: &[Stair], layers: &FloorLayers, floor: usize) -> ChamferGraph {
        let geometry = *layers.geometry();
        let mut b = GraphBuilder::new(geometry, layers.navigable().to_vec());
        for (si, s) in stairs.iter().enumerate().filter(|(_, s)| s.lower_floor == floor) {
            let Some(class) = b.add_cost_class(|dx, dy| s.step_length(dx, dy)) else {
                break;
            };
            for i in 0..geometry.len() {
                if layers.stairs()[i] as usize == si + 1 && layers.navigable()[i] {
                    b.set_class(0, i, class);
                }
            }
        }
        b.build()
    }

    /// Links joining stair `si`'s top to its upper floor.
    pub fn stair_links(&self, si: usize) -> usize {
        self.stair_links.get(si).copied().unwrap_or(0)
    }
}

/// Steps within this many cells of a stair's top are joined to the landing.
const TOP_ROW_CELLS: f32 = 2.0;
/// A step is joined to the landing cells within this many cells of it
/// (plan distance): past the longest grid move, so no landing cell next to
/// the top is left out.
const LINK_REACH_CELLS: f32 = 2.5;

/// The free cells of every floor, one floor after the other.
fn all_navigable(floors: &[FloorLayers]) -> Vec<bool> {
    let mut navigable = Vec::with_capacity(floors[0].geometry().len() * floors.len());
    for f in floors {
        navigable.extend_from_slice(f.navigable());
    }
    navigable
}

/// Navigable cells of stair `si`'s steps on its lower floor, in index order.
fn step_cells(lower: &FloorLayers, si: usize) -> Vec<usize> {
    (0..lower.geometry().len())
        .filter(|&i| lower.stairs()[i] as usize == si + 1 && lower.navigable()[i])
        .collect()
}

/// Join the top row of stair `s`'s steps to the navigable cells of the
/// upper floor past its top edge, each link as long as the walk (plan
/// distance and the climb left); the number of links made.
fn link_top_to_landing(b: &mut GraphBuilder, s: &Stair, steps: &[usize], upper: &FloorLayers) -> usize {
    let geometry = *upper.geometry();
    let cell = geometry.cell;
    let (run, slope) = (s.run, s.slope());
    let reach = LINK_REACH_CELLS * cell;
    let mut links = 0;
    for &i in steps {
        let p = geometry.center_of_index(i);
        let (along, _) = s.local(p);
        if along < run - TOP_ROW_CELLS * cell {
            continue;
        }
        let Some((c0, r0, c1, r1)) = geometry.cell_box([p[0] - reach, p[1] - reach], [p[0] + reach, p[1] + reach])
        else {
            continue;
        };
        for r in r0..=r1 {
            for c in c0..=c1 {
                let j = geometry.index(c, r);
                if !upper.navigable()[j] {
                    continue;
                }
                let q = geometry.center(c, r);
                let (q_along, _) = s.local(q);
                let plan = ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)).sqrt();
                if q_along < run || plan > reach {
                    continue;
                }
                let climb = (run - along).max(0.0) * slope;
                let metres = (plan * plan + climb * climb).sqrt();
                if b.link((s.lower_floor, i), (s.upper_floor, j), metres) {
                    links += 1;
                }
            }
        }
    }
    links
}
