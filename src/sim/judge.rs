//! The judge: ground truth's answers for those allowed to have them (oracle
//! policies, the labeller, metrics), never for the agent.
//!
//! A [`Judge`] is a cheap handle (a few `Arc`s): clone it freely. It follows
//! the [`super::Env`] it came from: its goal is the goal of the episode the
//! env is running (set by each `reset`), so one judge serves every episode
//! of that env. Points arrive as the agent gives them: a plan point and the
//! height of the floor the agent believes it is on; the judge resolves the
//! floor from the height and, since an agent's map points often sit next to
//! walls, snaps a point off the eroded navigable grid to the nearest
//! navigable cell within [`Judge::SNAP_RADIUS`].
//!
//! That snap is the one rule for judged distances: [`Judge::snap`] and
//! [`Judge::truth_distance`] take ground truth and a floor index, so
//! `pigeon scene distance` answers through the very same functions and
//! agrees with every label to the bit (an unreachable label there is an
//! unreachable label here).

use std::sync::{Arc, Mutex, PoisonError};

use crate::agent::CameraPose;
use crate::scene::{Category, Scene, Stair};
use crate::sim::Pose;
use crate::sim::render::{Camera, Layers, Renderer, SceneMesh};
use crate::truth::GroundTruth;

/// State shared by an env and every judge it handed out.
struct Shared {
    truth: Arc<GroundTruth>,
    mesh: Arc<SceneMesh>,
    camera: Camera,
    /// Category of each object, by instance id - 1.
    categories: Vec<Category>,
    elevations: Vec<f32>,
    stairs: Vec<Stair>,
    goal: Mutex<Option<Category>>,
    /// Made on the first pixel count, then reused (one count at a time).
    renderer: Mutex<Option<Renderer>>,
}

/// Ground-truth answers about the running episode's goal.
#[derive(Clone)]
pub struct Judge {
    shared: Arc<Shared>,
}

impl std::fmt::Debug for Judge {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Judge")
            .field("scene", &self.shared.truth.scene_id())
            .field("goal", &self.goal())
            .finish()
    }
}

impl Judge {
    /// A map point off the navigable grid snaps to the nearest navigable
    /// cell within this many metres. Half a metre, not the walking agent's
    /// 0.1 m (`TruthConfig::snap_radius`): a frontier or stair marker is
    /// drawn where the agent's own map ends, often just inside a wall's
    /// eroded margin (the agent radius plus half the wall), and should
    /// still be judged from the floor beside it.
    pub const SNAP_RADIUS: f32 = 0.5;
    /// A floor height resolves to the floor whose elevation is nearest, if
    /// within this many metres.
    pub const FLOOR_TOLERANCE: f32 = 0.5;

    pub(crate) fn new(scene: &Scene, truth: Arc<GroundTruth>, mesh: Arc<SceneMesh>, camera: &Camera) -> Judge {
        Judge {
            shared: Arc::new(Shared {
                truth,
                mesh,
                camera: camera.clone(),
                categories: scene.objects().map(|(_, o)| o.category).collect(),
                elevations: scene.floors.iter().map(|f| f.elevation).collect(),
                stairs: scene.stairs.clone(),
                goal: Mutex::new(None),
                renderer: Mutex::new(None),
            }),
        }
    }

    pub(crate) fn set_goal(&self, goal: Option<Category>) {
        *self.shared.goal.lock().unwrap_or_else(PoisonError::into_inner) = goal;
    }

    /// The running episode's goal category; `None` before the env's first
    /// reset (or for an episode without a goal).
    pub fn goal(&self) -> Option<Category> {
        *self.shared.goal.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// The floor whose elevation is nearest `floor_z`, if within
    /// [`Judge::FLOOR_TOLERANCE`].
    pub fn floor_of(&self, floor_z: f32) -> Option<usize> {
        self.shared
            .elevations
            .iter()
            .enumerate()
            .map(|(i, &e)| (i, (e - floor_z).abs()))
            .filter(|&(_, d)| d <= Self::FLOOR_TOLERANCE)
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| i)
    }

    /// The one snap rule of judged points: the navigable cell (flat index)
    /// `point` stands on on `floor`, else the nearest one within
    /// [`Judge::SNAP_RADIUS`], with the plan distance to its centre (0 on
    /// the cell itself); `None` when there is none that near.
    pub fn snap(truth: &GroundTruth, floor: usize, point: [f32; 2]) -> Option<(usize, f32)> {
        truth.nearest_navigable_within(floor, point, Self::SNAP_RADIUS)
    }

    /// The judged geodesic distance from `point` on floor index `floor` to
    /// the nearest goal region of `category`: the point snapped by
    /// [`Judge::snap`], the field read there (interpolated on the navigable
    /// area, else the snapped cell's value plus the snap length). What
    /// [`Judge::distance_to`] answers once the floor is resolved, and what
    /// `pigeon scene distance` prints.
    pub fn truth_distance(truth: &GroundTruth, category: Category, floor: usize, point: [f32; 2]) -> Option<f32> {
        let (index, extra) = Self::snap(truth, floor, point)?;
        truth.distance_field(category).at_snapped(floor, point, index, extra)
    }

    /// The navigable cell a point stands on (or snaps to) and the snap length.
    fn cell(&self, point: [f32; 2], floor_z: f32) -> Option<(usize, usize, f32)> {
        let floor = self.floor_of(floor_z)?;
        let (index, extra) = Self::snap(&self.shared.truth, floor, point)?;
        Some((floor, index, extra))
    }

    /// Geodesic metres from a plan point on the floor at height `floor_z` to
    /// the goal region of the goal category (through stairs if need be; the
    /// snap length is added); `None` when unreachable, off any floor or
    /// before the first episode.
    pub fn distance(&self, point: [f32; 2], floor_z: f32) -> Option<f32> {
        self.distance_to(self.goal()?, point, floor_z)
    }

    /// [`Judge::distance`] to any category's goal region.
    pub fn distance_to(&self, category: Category, point: [f32; 2], floor_z: f32) -> Option<f32> {
        let floor = self.floor_of(floor_z)?;
        Self::truth_distance(&self.shared.truth, category, floor, point)
    }

    /// Can a goal cell of the goal category be reached from `point` without
    /// leaving its floor (no stairs)?
    pub fn goal_reachable_on_floor(&self, point: [f32; 2], floor_z: f32) -> bool {
        let Some(goal) = self.goal() else { return false };
        let Some((floor, index, _)) = self.cell(point, floor_z) else {
            return false;
        };
        self.shared
            .truth
            .floor_field(goal, floor)
            .is_some_and(|f| f.cell(index).is_some())
    }

    /// Pixels showing an instance of the goal category from this camera
    /// pose (the optical centre and full pitch, as in an observation).
    pub fn goal_pixels(&self, pose: &CameraPose) -> u32 {
        self.goal().map_or(0, |goal| self.category_pixels(pose, goal))
    }

    /// Pixels showing an instance of `category` from this camera pose: the
    /// instance layer is rendered again, exactly, at that pose.
    pub fn category_pixels(&self, pose: &CameraPose, category: Category) -> u32 {
        let s = &*self.shared;
        let feet = Pose {
            x: pose.position[0],
            y: pose.position[1],
            floor: 0,
            z: pose.position[2] - s.camera.height_m,
            yaw: pose.yaw,
            pitch: pose.pitch - s.camera.pitch_deg.to_radians(),
        };
        let mut slot = s.renderer.lock().unwrap_or_else(PoisonError::into_inner);
        let renderer = slot.get_or_insert_with(|| Renderer::new(&s.camera));
        let frame = renderer.render(&s.mesh, &feet, Layers::INSTANCE);
        let wanted: Vec<bool> = std::iter::once(false)
            .chain(s.categories.iter().map(|&c| c == category))
            .collect();
        frame
            .instance
            .iter()
            .filter(|&&id| wanted.get(id as usize).copied().unwrap_or(false))
            .count() as u32
    }

    /// The scene's staircases (each joins its lower floor to its upper one)
    /// and the floors' elevations, for ground-truth answers about stairs.
    pub fn stairs(&self) -> (&[Stair], &[f32]) {
        (&self.shared.stairs, &self.shared.elevations)
    }

    /// Pixels of one view (width x height).
    pub fn image_pixels(&self) -> u32 {
        self.shared.camera.width * self.shared.camera.height
    }
}
