//! What a policy with ground truth may ask: the questions docs/rewards.md's targets
//! are made of. The simulator's `sim::Judge` answers them from ground truth;
//! tests answer them from small tables.

use crate::agent::CameraPose;
use crate::reward::StairWay;

use super::rules;

/// Ground-truth answers about candidates and views, for one episode's goal.
pub trait Verifier {
    /// Geodesic metres from a plan point on the floor at height `floor_z` to
    /// the nearest goal (through stairs if need be); `None` when unreachable.
    fn distance(&self, point: [f32; 2], floor_z: f32) -> Option<f32>;
    /// Can a goal be reached from `point` without leaving its floor?
    fn goal_reachable_on_floor(&self, point: [f32; 2], floor_z: f32) -> bool;
    /// Pixels of the goal category seen from this camera pose.
    fn goal_pixels(&self, pose: &CameraPose) -> u32;
    /// Pixels of one view (width x height).
    fn image_pixels(&self) -> u32;
    /// Index of the floor at height `floor_z`, for records a person or a
    /// checker reads; `None` when no floor is near or the verifier has no floors.
    fn floor_of(&self, _floor_z: f32) -> Option<usize> {
        None
    }
    /// What the stair object centred at `center` (world metres) really is,
    /// seen from the floor at height `floor_z`: a staircase of the scene
    /// going up or down from that floor, or none ([`rules::stair_way_at`]).
    fn stair_way(&self, center: [f32; 3], floor_z: f32) -> StairWay;
}

impl<V: Verifier + ?Sized> Verifier for &V {
    fn distance(&self, point: [f32; 2], floor_z: f32) -> Option<f32> {
        (**self).distance(point, floor_z)
    }
    fn goal_reachable_on_floor(&self, point: [f32; 2], floor_z: f32) -> bool {
        (**self).goal_reachable_on_floor(point, floor_z)
    }
    fn goal_pixels(&self, pose: &CameraPose) -> u32 {
        (**self).goal_pixels(pose)
    }
    fn image_pixels(&self) -> u32 {
        (**self).image_pixels()
    }
    fn floor_of(&self, floor_z: f32) -> Option<usize> {
        (**self).floor_of(floor_z)
    }
    fn stair_way(&self, center: [f32; 3], floor_z: f32) -> StairWay {
        (**self).stair_way(center, floor_z)
    }
}

/// The simulator's judge answers from the scene's ground truth.
impl Verifier for crate::sim::Judge {
    fn distance(&self, point: [f32; 2], floor_z: f32) -> Option<f32> {
        crate::sim::Judge::distance(self, point, floor_z)
    }
    fn goal_reachable_on_floor(&self, point: [f32; 2], floor_z: f32) -> bool {
        crate::sim::Judge::goal_reachable_on_floor(self, point, floor_z)
    }
    fn goal_pixels(&self, pose: &CameraPose) -> u32 {
        crate::sim::Judge::goal_pixels(self, pose)
    }
    fn image_pixels(&self) -> u32 {
        crate::sim::Judge::image_pixels(self)
    }
    fn floor_of(&self, floor_z: f32) -> Option<usize> {
        crate::sim::Judge::floor_of(self, floor_z)
    }
    fn stair_way(&self, center: [f32; 3], floor_z: f32) -> StairWay {
        let Some(floor) = crate::sim::Judge::floor_of(self, floor_z) else {
            return StairWay::NotStair;
        };
        let (stairs, elevations) = self.stairs();
        rules::stair_way_at(stairs, elevations, floor, center)
    }
}
