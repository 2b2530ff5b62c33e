//! Episode sampling: starts on navigable floor, goal categories present and
//! reachable, a minimum (and optional maximum) start-goal geodesic distance,
//! categories balanced, everything deterministic for a seed.
//!
//! Determinism: each episode's random draws come from a ChaCha8 stream seeded
//! from (run seed, scene id, episode index within the scene), so an episode
//! does not change when other scenes are added or removed before it. The
//! category of each episode is the least-used one so far (over the whole run)
//! among those the scene offers, ties broken by a seed-shuffled order; a
//! category for which no valid start is found within `attempts` draws is
//! dropped for that scene.

use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::scene::{Category, HM3D_GOALS, Object, Scene};
use crate::sim::episode::{EPISODE_FORMAT_VERSION, Episode, EpisodeInfo, StartPose};
use crate::sim::motion::MotionModel;
use crate::sim::world::World;

/// Sampler settings, loadable from TOML.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SamplerConfig {
    /// Smallest start-goal geodesic distance, metres.
    pub min_distance: f32,
    /// Largest start-goal geodesic distance, metres; none by default.
    pub max_distance: Option<f32>,
    /// Goal categories to draw from (those a scene has are used).
    pub categories: Vec<Category>,
    /// Random start draws per episode before its category is given up for
    /// the scene.
    pub attempts: u32,
    /// Where the goal may be relative to the start's floor (written only
    /// when not `any`, so configs and manifests that never set it stay as
    /// they were).
    #[serde(skip_serializing_if = "FloorKind::is_any")]
    pub floors: FloorKind,
}

/// Which episodes to draw by the goal's floor: `cross` draws only starts on
/// a floor without any instance of the goal category (the agent must change
/// floors), `same` only starts on a floor with one.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum FloorKind {
    #[default]
    Any,
    Same,
    Cross,
}

impl FloorKind {
    pub fn is_any(&self) -> bool {
        *self == FloorKind::Any
    }
}

impl Default for SamplerConfig {
    fn default() -> Self {
        SamplerConfig {
            min_distance: 1.0,
            max_distance: None,
            categories: HM3D_GOALS.to_vec(),
            attempts: 2000,
            floors: FloorKind::Any,
        }
    }
}

impl SamplerConfig {
    /// Check the values make sense, naming the bad field.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.min_distance.is_finite() && self.min_distance >= 0.0) {
            return Err("min_distance must be a non-negative number".into());
        }
        if let Some(max) = self.max_distance
            && !(max.is_finite() && max >= self.min_distance)
        {
            return Err(format!(
                "max_distance ({max}) must be at least min_distance ({})",
                self.min_distance
            ));
        }
        if self.categories.is_empty() {
            return Err("categories is empty".into());
        }
        if self.attempts == 0 {
            return Err("attempts must be at least 1".into());
        }
        Ok(())
    }
}

/// How many episodes of each category the run has produced so far, and the
/// seed-shuffled order that breaks ties between equally used categories.
#[derive(Debug, Clone)]
pub struct CategoryBalance {
    order: Vec<Category>,
    counts: Vec<usize>,
}

impl CategoryBalance {
    pub fn new(categories: &[Category], seed: u64) -> CategoryBalance {
        let mut order: Vec<Category> = Vec::new();
        for &c in categories {
            if !order.contains(&c) {
                order.push(c);
            }
        }
        order.shuffle(&mut ChaCha8Rng::seed_from_u64(mix(seed, 0x0ca7_e60e, 0)));
        let counts = vec![0; order.len()];
        CategoryBalance { order, counts }
    }

    /// The least-used category among `allowed`.
    fn pick(&self, allowed: &[Category]) -> Option<Category> {
        self.order
            .iter()
            .zip(&self.counts)
            .filter(|(c, _)| allowed.contains(c))
            .min_by_key(|(_, n)| **n)
            .map(|(c, _)| *c)
    }

    fn record(&mut self, c: Category) {
        if let Some(i) = self.order.iter().position(|&o| o == c) {
            self.counts[i] += 1;
        }
    }

    /// Episodes per category so far, in tie-break order.
    pub fn counts(&self) -> impl Iterator<Item = (Category, usize)> + '_ {
        self.order.iter().copied().zip(self.counts.iter().copied())
    }
}

/// What sampling one scene produced.
#[derive(Debug, Clone)]
pub struct SceneEpisodes {
    pub episodes: Vec<Episode>,
    /// Categories present in the scene for which no valid start was found.
    pub dropped: Vec<Category>,
}

/// One scene to sample from, with its ground truth and motion model.
pub struct SceneSampler<'a> {
    pub scene: &'a Scene,
    /// Written into each episode's `scene_path`.
    pub scene_path: Option<String>,
    pub world: &'a dyn World,
    pub motion: &'a MotionModel,
}

impl SceneSampler<'_> {
    /// Sample up to `count` episodes. Fewer come back only when the scene
    /// runs out of usable categories. `on_episode` is called after each one
    /// (for progress bars).
    pub fn sample(
        &self,
        count: usize,
        config: &SamplerConfig,
        run_seed: u64,
        balance: &mut CategoryBalance,
        mut on_episode: impl FnMut(),
    ) -> SceneEpisodes {
        let mut allowed: Vec<Category> = config
            .categories
            .iter()
            .copied()
            .filter(|&c| self.scene.objects().any(|(_, o)| o.category == c))
            .collect();
        let mut dropped = Vec::new();
        let mut episodes = Vec::with_capacity(count);
        let mut index = 0u64;
        while episodes.len() < count {
            let Some(category) = balance.pick(&allowed) else { break };
            let seed = mix(run_seed, fnv1a(self.scene.id.as_bytes()), index) & ((1u64 << 53) - 1);
            match self.sample_one(category, seed, index, config) {
                Some(episode) => {
                    balance.record(category);
                    episodes.push(episode);
                    index += 1;
                    on_episode();
                }
                None => {
                    allowed.retain(|&c| c != category);
                    dropped.push(category);
                }
            }
        }
        SceneEpisodes { episodes, dropped }
    }

    fn sample_one(&self, category: Category, seed: u64, index: u64, config: &SamplerConfig) -> Option<Episode> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let areas = floor_boxes(self.scene);
        let total: f32 = areas.iter().map(|b| b.area()).sum();
        if total <= 0.0 {
            return None;
        }
        for _ in 0..config.attempts {
            let mut pick = rng.random_range(0.0..total);
            let (floor, bbox) = areas
                .iter()
                .enumerate()
                .find(|(_, b)| {
                    let hit = pick < b.area();
                    pick -= b.area();
                    hit
                })
                .unwrap_or((areas.len() - 1, &areas[areas.len() - 1]));
            let p = [
                rng.random_range(bbox.min[0]..=bbox.max[0]),
                rng.random_range(bbox.min[1]..=bbox.max[1]),
            ];
            let yaw = rng.random_range(-std::f32::consts::PI..std::f32::consts::PI);
            if !self.world.is_navigable(floor, p) || self.motion.on_stair(floor, p) {
                continue;
            }
            let goal_here = self.scene.floors[floor].objects.iter().any(|o| o.category == category);
            match config.floors {
                FloorKind::Same if !goal_here => continue,
                FloorKind::Cross if goal_here => continue,
                _ => {}
            }
            let Some(d0) = self.world.distance_to(category, floor, p) else {
                continue;
            };
            if d0 < config.min_distance || config.max_distance.is_some_and(|m| d0 > m) {
                continue;
            }
            let goals: Vec<(usize, &Object)> = self.scene.objects().filter(|(_, o)| o.category == category).collect();
            return Some(Episode {
                format_version: EPISODE_FORMAT_VERSION,
                episode_id: format!("{}_{index:04}", self.scene.id),
                scene_id: self.scene.id.clone(),
                scene_path: self.scene_path.clone(),
                start: StartPose {
                    x: p[0],
                    y: p[1],
                    floor,
                    yaw,
                },
                goal_category: category,
                seed,
                info: EpisodeInfo {
                    geodesic_distance: d0,
                    object_euclidean_distance: nearest_footprint_distance(self.scene, floor, p, &goals),
                    goal_object_ids: goals.iter().map(|(_, o)| o.id.clone()).collect(),
                    start_room_type: self.scene.floors[floor]
                        .rooms
                        .iter()
                        .find(|r| point_in_polygon(p, &r.polygon))
                        .map(|r| r.room_type),
                },
            });
        }
        None
    }
}

/// Axis-aligned plan box.
#[derive(Debug, Clone, Copy)]
struct PlanBox {
    min: [f32; 2],
    max: [f32; 2],
}

impl PlanBox {
    fn area(&self) -> f32 {
        (self.max[0] - self.min[0]).max(0.0) * (self.max[1] - self.min[1]).max(0.0)
    }
}

/// Bounding box of each floor's rooms (empty box for a floor without rooms),
/// so drawing a floor by box area and a point in its box is uniform over the
/// boxes' union, and rejection keeps it uniform over navigable floor.
fn floor_boxes(scene: &Scene) -> Vec<PlanBox> {
    scene
        .floors
        .iter()
        .map(|f| {
            let mut b = PlanBox {
                min: [f32::INFINITY; 2],
                max: [f32::NEG_INFINITY; 2],
            };
            for v in f.rooms.iter().flat_map(|r| r.polygon.iter()) {
                b.min = [b.min[0].min(v[0]), b.min[1].min(v[1])];
                b.max = [b.max[0].max(v[0]), b.max[1].max(v[1])];
            }
            if b.min[0] > b.max[0] {
                PlanBox {
                    min: [0.0; 2],
                    max: [0.0; 2],
                }
            } else {
                b
            }
        })
        .collect()
}

/// Straight-line 3D distance from `p` on `floor` to the nearest goal footprint.
fn nearest_footprint_distance(scene: &Scene, floor: usize, p: [f32; 2], goals: &[(usize, &Object)]) -> f32 {
    let z = scene.floors[floor].elevation;
    goals
        .iter()
        .map(|(f, o)| {
            let dz = scene.floors[*f].elevation - z;
            let (s, c) = o.yaw.sin_cos();
            let d = [p[0] - o.center[0], p[1] - o.center[1]];
            let local = [d[0] * c + d[1] * s, -d[0] * s + d[1] * c];
            let ex = (local[0].abs() - o.size[0] * 0.5).max(0.0);
            let ey = (local[1].abs() - o.size[1] * 0.5).max(0.0);
            (ex * ex + ey * ey + dz * dz).sqrt()
        })
        .fold(f32::INFINITY, f32::min)
}

/// Even-odd point-in-polygon test.
fn point_in_polygon(p: [f32; 2], poly: &[[f32; 2]]) -> bool {
    let mut inside = false;
    let n = poly.len();
    for i in 0..n {
        let a = poly[i];
        let b = poly[(i + n - 1) % n];
        if (a[1] > p[1]) != (b[1] > p[1]) && p[0] < (b[0] - a[0]) * (p[1] - a[1]) / (b[1] - a[1]) + a[0] {
            inside = !inside;
        }
    }
    inside
}

/// FNV-1a hash of bytes (stable across runs and platforms, unlike std's).
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// Mix three words into one seed (SplitMix64 finaliser over a combination).
fn mix(a: u64, b: u64, c: u64) -> u64 {
    let mut z = a
        .wrapping_mul(0x9e37_79b9_7f4a_7c15)
        .wrapping_add(b.rotate_left(21))
        .wrapping_add(c.wrapping_mul(0xd1b5_4a32_d192_ed03));
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}
