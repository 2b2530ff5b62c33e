//! The agent's pose: the one type motion produces, the renderer draws from,
//! logs record and trajectories hold.
//!
//! The camera's mount (its height above the feet and a fixed pitch) is not
//! part of the pose: it is a fixed transform of [`super::render::Camera`].

use serde::{Deserialize, Serialize};

use crate::scene::Scene;

/// Where the agent stands and looks. `z` is the world z of the surface under
/// the agent (its floor's elevation, or the stair's height when on a stair),
/// so the camera sits at `z + Camera::height_m`; `yaw` is radians
/// counter-clockwise from +x, in (-pi, pi] when motion produced it, and
/// `pitch` radians, positive looking up (added to the camera's mounting
/// pitch).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pose {
    pub x: f32,
    pub y: f32,
    /// Floor index; on a stair, the stair's lower floor (whose grid holds it).
    pub floor: usize,
    /// z of the walking surface under the agent.
    pub z: f32,
    pub yaw: f32,
    pub pitch: f32,
}

impl Pose {
    /// Position `[x, y, z]` of the agent's feet.
    pub fn position(&self) -> [f32; 3] {
        [self.x, self.y, self.z]
    }

    /// Plan point `[x, y]`.
    pub fn plan(&self) -> [f32; 2] {
        [self.x, self.y]
    }

    /// A level pose standing on `floor` at plan point `(x, y)`: `z` is the
    /// floor's elevation, or the stair's surface height there
    /// ([`crate::scene::Stair::height_at`], the height motion uses) when
    /// `(x, y)` lies on a stair that starts on this floor. `None` if the
    /// floor index does not exist.
    pub fn standing(scene: &Scene, floor: usize, x: f32, y: f32, yaw: f32) -> Option<Pose> {
        let elevation = scene.floors.get(floor)?.elevation;
        let mut z = elevation;
        for stair in scene.stairs.iter().filter(|s| s.lower_floor == floor) {
            if stair.contains([x, y]) {
                let upper = scene
                    .floors
                    .get(stair.upper_floor)
                    .map_or(elevation + stair.rise, |f| f.elevation);
                z = stair.height_at([x, y], elevation, upper);
            }
        }
        Some(Pose {
            x,
            y,
            floor,
            z,
            yaw,
            pitch: 0.0,
        })
    }
}
