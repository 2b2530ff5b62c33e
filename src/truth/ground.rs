//! `GroundTruth`: the layers, goal regions and cached distance fields of one scene.

use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

use crate::scene::{Category, Scene};

use super::config::{TruthConfig, TruthError};
use super::field::DistanceField;
use super::floor_field::FloorField;
use super::goals::{GoalRegion, WallSight, goal_region};
use super::graph::NavGraph;
use super::layers::{FloorLayers, build_floors};
use crate::grid::GridGeometry;

type FieldSlot = Arc<OnceLock<Arc<DistanceField>>>;
type FloorFieldSlot = Arc<OnceLock<Arc<FloorField>>>;

/// Everything ground truth knows about one scene. Build once per scene;
/// share it (`Send + Sync`, behind an `Arc`) across every episode and thread
/// of that scene: distance fields are computed on first use per category
/// (and single-floor fields per category and floor), cached, and reused by
/// every later query; two threads asking for the same field compute it once.
pub struct GroundTruth {
    scene_id: String,
    config: TruthConfig,
    geometry: GridGeometry,
    floors: Vec<FloorLayers>,
    goals: Vec<GoalRegion>,
    /// Per object, the cells just outside its goal region with the metres
    /// from each to the region's edge (see `goals::goal_region`).
    approaches: Vec<Vec<(u32, f32)>>,
    graph: Arc<NavGraph>,
    fields: Mutex<HashMap<Category, FieldSlot>>,
    /// The scene's stairs (one-floor graphs give their steps climbing costs).
    stairs: Vec<crate::scene::Stair>,
    /// One-floor walking graphs (no links to other floors), built on first use.
    floor_graphs: Vec<OnceLock<Arc<crate::grid::ChamferGraph>>>,
    floor_fields: Mutex<HashMap<(Category, usize), FloorFieldSlot>>,
}

impl std::fmt::Debug for GroundTruth {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GroundTruth")
            .field("scene_id", &self.scene_id)
            .field("geometry", &self.geometry)
            .field("floors", &self.floors.len())
            .field("objects", &self.goals.len())
            .finish()
    }
}

impl GroundTruth {
    /// Rasterise the scene's floors, erode, and compute every goal region.
    pub fn build(scene: &Scene, config: &TruthConfig) -> Result<GroundTruth, TruthError> {
        config.validate()?;
        let (geometry, floors) = build_floors(scene, config)?;
        let sight: Vec<WallSight> = floors.iter().map(WallSight::new).collect();
        let (goals, approaches) = scene
            .objects()
            .map(|(f, o)| goal_region(f, o, &floors[f], &sight[f], config.goal_radius))
            .unzip();
        let graph = Arc::new(NavGraph::build(scene, &floors));
        Ok(GroundTruth {
            scene_id: scene.id.clone(),
            config: config.clone(),
            geometry,
            floors,
            goals,
            approaches,
            graph,
            fields: Mutex::new(HashMap::new()),
            stairs: scene.stairs.clone(),
            floor_graphs: (0..scene.floors.len()).map(|_| OnceLock::new()).collect(),
            floor_fields: Mutex::new(HashMap::new()),
        })
    }

    /// Id of the scene this was built from.
    pub fn scene_id(&self) -> &str {
        &self.scene_id
    }

    /// The parameters it was built with.
    pub fn config(&self) -> &TruthConfig {
        &self.config
    }

    /// The grid shared by every floor.
    pub fn geometry(&self) -> &GridGeometry {
        &self.geometry
    }

    /// Number of floors.
    pub fn floor_count(&self) -> usize {
        self.floors.len()
    }

    /// BEV layers of floor `i`. Panics if `i` is not a floor of the scene.
    pub fn floor(&self, i: usize) -> &FloorLayers {
        &self.floors[i]
    }

    /// All floors' layers.
    pub fn floors(&self) -> &[FloorLayers] {
        &self.floors
    }

    /// Can the agent's centre stand at plan point `p` on `floor`? Collision
    /// test for motion: off the grid or an unknown floor is not navigable.
    pub fn is_navigable(&self, floor: usize, p: [f32; 2]) -> bool {
        self.floors.get(floor).is_some_and(|f| f.is_navigable(p))
    }

    /// Goal region of object `object_index` (position in `Scene::objects()`,
    /// i.e. instance id - 1).
    pub fn goal_region(&self, object_index: usize) -> Option<&GoalRegion> {
        self.goals.get(object_index)
    }

    /// Every object's goal region, in `Scene::objects()` order.
    pub fn goal_regions(&self) -> &[GoalRegion] {
        &self.goals
    }

    /// Number of stair-top links in the walking graph (0: floors not joined).
    pub fn stair_link_count(&self) -> usize {
        self.graph.link_count()
    }

    /// Does stair `si`'s top edge join navigable floor on its upper floor?
    pub fn stair_linked(&self, si: usize) -> bool {
        self.graph.stair_links(si) > 0
    }

    pub(crate) fn graph(&self) -> &NavGraph {
        &self.graph
    }

    /// The distance field to the nearest instance of `category`, computed on
    /// first request and cached. A category absent from the scene gets a
    /// field that answers `None` everywhere.
    pub fn distance_field(&self, category: Category) -> Arc<DistanceField> {
        let slot = {
            let mut map = self.fields.lock().unwrap_or_else(|e| e.into_inner());
            map.entry(category).or_default().clone()
        };
        slot.get_or_init(|| Arc::new(self.compute_distance_field(category)))
            .clone()
    }

    /// The distance field of `category` computed afresh, bypassing the cache
    /// (benchmarks; everyone else calls [`GroundTruth::distance_field`]).
    pub fn compute_distance_field(&self, category: Category) -> DistanceField {
        let mut seeds = Vec::new();
        let mut goal_floors = vec![false; self.floors.len()];
        for (k, g) in self.goals.iter().enumerate() {
            if g.category != category || g.cells.is_empty() {
                continue;
            }
            goal_floors[g.floor] = true;
            let node = |c: u32| self.graph.node(g.floor, c as usize) as u32;
            seeds.extend(self.seeds_of(k).map(|(c, units)| (node(c), k as u32 + 1, units)));
        }
        let run = self.graph.search_seeded(&seeds, None, true);
        let object_floors = self.goals.iter().map(|g| g.floor).collect();
        DistanceField::from_search(Some(category), &self.graph, run, object_floors, goal_floors)
    }

    /// The distance field to `category`'s goals on `floor`, walking on that
    /// floor only (stairs are not climbed); computed on first request per
    /// (category, floor) and cached. `None` if `floor` is not a floor.
    pub fn floor_field(&self, category: Category, floor: usize) -> Option<Arc<FloorField>> {
        let layers = self.floors.get(floor)?;
        let slot = {
            let mut map = self.floor_fields.lock().unwrap_or_else(|e| e.into_inner());
            map.entry((category, floor)).or_default().clone()
        };
        Some(
            slot.get_or_init(|| {
                let graph = self.floor_graphs[floor]
                    .get_or_init(|| Arc::new(NavGraph::floor_only(&self.stairs, layers, floor)))
                    .clone();
                let seeds: Vec<(u32, u32)> = (0..self.goals.len())
                    .filter(|&k| self.goals[k].category == category && self.goals[k].floor == floor)
                    .flat_map(|k| self.seeds_of(k))
                    .collect();
                Arc::new(FloorField::new(category, floor, graph, &seeds))
            })
            .clone(),
        )
    }

    /// Where a search from object `k`'s goal region starts: its goal cells
    /// at 0 and its approach cells at their distance to the region's edge,
    /// as `(cell, cost units)`.
    fn seeds_of(&self, k: usize) -> impl Iterator<Item = (u32, u32)> + '_ {
        let per_unit = self.graph.metres_per_unit();
        let goals = self.goals[k].cells.iter().map(|&c| (c, 0));
        let approach = self.approaches[k]
            .iter()
            .map(move |&(c, metres)| (c, (metres / per_unit).round() as u32));
        goals.chain(approach)
    }

    /// Geodesic distance (metres) from `(floor, [x, y])` to the nearest
    /// instance of `category`; `None` when none can be reached. On the
    /// navigable area the field is interpolated between the four cell
    /// centres round the point (where all four are reached); a point just
    /// off it snaps to the nearest navigable cell within `snap_radius`.
    pub fn distance_to(&self, category: Category, floor: usize, p: [f32; 2]) -> Option<f32> {
        let field = self.distance_field(category);
        let (index, extra) = self.snap(floor, p)?;
        field.at_snapped(floor, p, index, extra)
    }

    /// Floor of the instance of `category` nearest (geodesically) to the point.
    pub fn nearest_goal_floor(&self, category: Category, floor: usize, p: [f32; 2]) -> Option<usize> {
        let (index, _) = self.snap(floor, p)?;
        self.distance_field(category).nearest_goal_floor(floor, index)
    }

    /// Object index (position in `Scene::objects()`) of the instance of
    /// `category` nearest (geodesically) to the point.
    pub fn nearest_object(&self, category: Category, floor: usize, p: [f32; 2]) -> Option<usize> {
        let (index, _) = self.snap(floor, p)?;
        self.distance_field(category).nearest_object(floor, index)
    }

    /// Point-to-point geodesic distance in metres; `None` if either point is
    /// off the navigable area (after snapping) or they are not connected.
    pub fn geodesic(&self, from: (usize, [f32; 2]), to: (usize, [f32; 2])) -> Option<f32> {
        let (fi, fe) = self.snap(from.0, from.1)?;
        let (ti, te) = self.snap(to.0, to.1)?;
        let a = self.graph.node(from.0, fi) as u32;
        let b = self.graph.node(to.0, ti) as u32;
        let run = self.graph.search(&[(a, 1)], Some(b));
        run.metres(b as usize).map(|d| d + fe + te)
    }

    /// Single-source distance field from one point (for the oracle and
    /// metrics that need many distances from the same start).
    pub fn field_from(&self, floor: usize, p: [f32; 2]) -> Option<DistanceField> {
        let (i, _) = self.snap(floor, p)?;
        let node = self.graph.node(floor, i) as u32;
        let run = self.graph.search(&[(node, 1)], None);
        let mut goal_floors = vec![false; self.floors.len()];
        goal_floors[floor] = true;
        Some(DistanceField::from_search(
            None,
            &self.graph,
            run,
            Vec::new(),
            goal_floors,
        ))
    }

    /// The navigable cell (flat index) a point stands on, or the nearest
    /// one within `snap_radius`, with the plan distance to its centre (0 when
    /// the point's own cell is navigable).
    pub fn nearest_navigable(&self, floor: usize, p: [f32; 2]) -> Option<(usize, f32)> {
        self.snap(floor, p)
    }

    /// [`GroundTruth::nearest_navigable`] with a snap radius of the
    /// caller's choosing (a map point an agent drew next to a wall may lie
    /// farther off the eroded area than a walking agent ever does).
    pub fn nearest_navigable_within(&self, floor: usize, p: [f32; 2], radius: f32) -> Option<(usize, f32)> {
        let layers = self.floors.get(floor)?;
        let g = &self.geometry;
        let nav = layers.navigable();
        if let Some(i) = g.index_of(p)
            && nav[i]
        {
            return Some((i, 0.0));
        }
        let r = radius;
        if !(r.is_finite() && r >= 0.0) {
            return None;
        }
        let (c0, r0, c1, r1) = g.cell_box([p[0] - r, p[1] - r], [p[0] + r, p[1] + r])?;
        let mut best: Option<(usize, f32)> = None;
        for row in r0..=r1 {
            for col in c0..=c1 {
                let i = g.index(col, row);
                if !nav[i] {
                    continue;
                }
                let c = g.center(col, row);
                let d = ((c[0] - p[0]).powi(2) + (c[1] - p[1]).powi(2)).sqrt();
                if d <= r && best.is_none_or(|(_, bd)| d < bd) {
                    best = Some((i, d));
                }
            }
        }
        best
    }

    fn snap(&self, floor: usize, p: [f32; 2]) -> Option<(usize, f32)> {
        self.nearest_navigable_within(floor, p, self.config.snap_radius)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::procedural::{ProceduralConfig, generate};

    /// Single-floor fields never beat the house-wide field (their paths are
    /// a subset), equal it where the nearest goal is on the same floor and
    /// no stair shortcut exists, and answer `None` on a floor without goals.
    #[test]
    fn truth_floor_fields_walk_one_floor_only() {
        let cfg = ProceduralConfig {
            floors: Some(2),
            ..ProceduralConfig::default()
        };
        let scene = generate(2, &cfg);
        let gt = GroundTruth::build(&scene, &TruthConfig::default()).unwrap();
        assert!(gt.floor_field(Category::Bed, 7).is_none());
        let mut equal = 0usize;
        for cat in [Category::Bed, Category::Toilet, Category::Sofa] {
            let all = gt.distance_field(cat);
            for floor in 0..gt.floor_count() {
                let one = gt.floor_field(cat, floor).unwrap();
                assert!(Arc::ptr_eq(&one, &gt.floor_field(cat, floor).unwrap()), "cached");
                assert_eq!(one.has_goals(), all.goal_on_floor(floor));
                for i in 0..gt.geometry().len() {
                    match (one.cell(i), all.cell(floor, i)) {
                        (Some(a), Some(b)) => {
                            assert!(a >= b - 1e-4, "{cat} floor {floor} cell {i}: {a} < {b}");
                            equal += usize::from((a - b).abs() < 1e-4);
                        }
                        (Some(_), None) => panic!("{cat} floor {floor} cell {i}: reachable on one floor only"),
                        (None, _) => {
                            assert!(!one.has_goals() || !gt.floor(floor).navigable()[i] || all.cell(floor, i).is_some())
                        }
                    }
                }
            }
        }
        assert!(equal > 10_000, "{equal}");
    }

    /// The open-space pruning of the Dial changes no distance: compare it
    /// with the plain 32-move relaxation on procedural houses (one, two and
    /// three floors), from every category's goals.
    #[test]
    fn pruned_dial_equals_the_plain_one() {
        let mut compared = 0usize;
        for (seed, floors) in [(1u64, 1u32), (2, 2), (3, 3), (4, 2), (5, 1)] {
            let cfg = ProceduralConfig {
                floors: Some(floors),
                ..ProceduralConfig::default()
            };
            let scene = generate(seed, &cfg);
            let gt = GroundTruth::build(&scene, &TruthConfig::default()).unwrap();
            for cat in [Category::Bed, Category::Chair, Category::Toilet, Category::Plant] {
                let mut sources = Vec::new();
                for (k, g) in gt.goals.iter().enumerate() {
                    if g.category == cat {
                        sources.extend(
                            g.cells
                                .iter()
                                .map(|&c| (gt.graph.node(g.floor, c as usize) as u32, k as u32 + 1)),
                        );
                    }
                }
                let fast = gt.graph.search_with(&sources, None, true);
                let full = gt.graph.search_with(&sources, None, false);
                for i in 0..gt.graph.node_count() {
                    assert_eq!(fast.units(i), full.units(i), "seed {seed} {cat} node {i}");
                }
                compared += gt.graph.node_count();
            }
        }
        assert!(compared > 100_000);
    }
}
