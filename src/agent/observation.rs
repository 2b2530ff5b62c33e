//! What crosses into the agent and out of it: the boundary of docs/agent.md.
//!
//! An [`Observation`] holds only what a robot has: an RGB image, a depth
//! image, the camera's pose in its odometry frame, the camera intrinsics and a
//! detector's output. The colour image may come at another resolution than
//! the depth image (as from an RGB-D camera whose depth is aligned to its
//! colour), and a simulator may hand it over as a promise ([`Colour::OnRequest`])
//! that renders the pixels only if a decision ever shows that view. Nothing here can name a scene, an instance id or a
//! distance field, so an agent built on these types cannot peek at ground
//! truth. A [`Command`] is all the agent says back.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::scene::Category;

/// Pinhole intrinsics of the camera, with the depth sensor's valid range.
/// Pixel `(col, row)` has its centre at `(col + 0.5, row + 0.5)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    pub width: u32,
    pub height: u32,
    /// Focal lengths in pixels.
    pub fx: f32,
    pub fy: f32,
    /// Principal point in pixels (continuous coordinates).
    pub cx: f32,
    pub cy: f32,
    /// Depth readings outside `[depth_min, depth_max]` (metres) are not trusted.
    pub depth_min: f32,
    pub depth_max: f32,
}

impl Intrinsics {
    /// Square pixels, principal point at the image centre.
    pub fn from_hfov(width: u32, height: u32, hfov_deg: f32, depth_min: f32, depth_max: f32) -> Intrinsics {
        let f = width as f32 * 0.5 / (hfov_deg.to_radians() * 0.5).tan();
        Intrinsics {
            width,
            height,
            fx: f,
            fy: f,
            cx: width as f32 * 0.5,
            cy: height as f32 * 0.5,
            depth_min,
            depth_max,
        }
    }

    /// Horizontal field of view, radians.
    pub fn hfov(&self) -> f32 {
        2.0 * (self.width as f32 * 0.5 / self.fx).atan()
    }

    /// Project a world point: `(col, row, planar depth)` in continuous pixel
    /// coordinates, or `None` behind the camera (depth below 1 cm). The point
    /// may land outside the image.
    pub fn project(&self, pose: &CameraPose, world: [f32; 3]) -> Option<(f32, f32, f32)> {
        let c = pose.to_camera(world);
        if c[2] < 0.01 {
            return None;
        }
        Some((self.cx + self.fx * c[0] / c[2], self.cy + self.fy * c[1] / c[2], c[2]))
    }

    /// The world point seen at pixel `(col, row)` (its centre) with planar
    /// depth `depth`.
    pub fn back_project(&self, pose: &CameraPose, col: u32, row: u32, depth: f32) -> [f32; 3] {
        let u = (col as f32 + 0.5 - self.cx) / self.fx;
        let v = (row as f32 + 0.5 - self.cy) / self.fy;
        let a = pose.axes();
        std::array::from_fn(|k| pose.position[k] + depth * (a.forward[k] + a.right[k] * u + a.down[k] * v))
    }
}

/// The camera's pose in the world (odometry) frame: metres, z up, yaw
/// counter-clockwise from +x, pitch positive looking up. `position` is the
/// optical centre, not the robot's feet; the mount height (see
/// [`Body`]) relates the two.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CameraPose {
    pub position: [f32; 3],
    pub yaw: f32,
    pub pitch: f32,
}

/// Unit axes of a camera in world coordinates: x right, y down, z forward.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraAxes {
    pub right: [f32; 3],
    pub down: [f32; 3],
    pub forward: [f32; 3],
}

impl CameraPose {
    pub fn axes(&self) -> CameraAxes {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        CameraAxes {
            right: [sy, -cy, 0.0],
            down: [cy * sp, sy * sp, -cp],
            forward: [cy * cp, sy * cp, sp],
        }
    }

    /// World point to camera space (x right, y down, z forward).
    pub fn to_camera(&self, p: [f32; 3]) -> [f32; 3] {
        let a = self.axes();
        let d = [
            p[0] - self.position[0],
            p[1] - self.position[1],
            p[2] - self.position[2],
        ];
        let dot = |v: [f32; 3]| d[0] * v[0] + d[1] * v[1] + d[2] * v[2];
        [dot(a.right), dot(a.down), dot(a.forward)]
    }
}

/// What the agent knows of the robot it drives: fixed for an episode.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Body {
    /// Height of the camera's optical centre above the floor under the robot, metres.
    pub camera_height: f32,
    /// Distance of one MOVE_FORWARD, metres.
    pub forward_step: f32,
    /// Angle of one TURN_LEFT / TURN_RIGHT, degrees.
    pub turn_angle_deg: f32,
    /// Angle of one LOOK_UP / LOOK_DOWN, degrees.
    pub tilt_angle_deg: f32,
}

impl Default for Body {
    /// The HM3D ObjectNav robot (docs/simulator.md).
    fn default() -> Self {
        Body {
            camera_height: 0.88,
            forward_step: 0.25,
            turn_angle_deg: 30.0,
            tilt_angle_deg: 30.0,
        }
    }
}

/// A detector's segmentation mask: a bounding box and one bit per pixel of it.
#[derive(Debug, Clone, PartialEq)]
pub struct Mask {
    /// Top-left pixel of the box.
    pub x0: u32,
    pub y0: u32,
    /// Box size in pixels.
    pub width: u32,
    pub height: u32,
    /// Row-major, `width * height` entries: is pixel `(x0 + i, y0 + j)` the object?
    pub bits: Vec<bool>,
}

impl Mask {
    /// A mask that is its whole box (a detector that only gives boxes).
    pub fn full_box(x0: u32, y0: u32, width: u32, height: u32) -> Mask {
        Mask {
            x0,
            y0,
            width,
            height,
            bits: vec![true; (width * height) as usize],
        }
    }

    /// Number of pixels set.
    pub fn area(&self) -> u32 {
        self.bits.iter().filter(|&&b| b).count() as u32
    }

    /// Image pixels `(col, row)` that are set.
    pub fn pixels(&self) -> impl Iterator<Item = (u32, u32)> + '_ {
        let w = self.width.max(1);
        self.bits.iter().enumerate().filter(|(_, b)| **b).map(move |(i, _)| {
            let i = i as u32;
            (self.x0 + i % w, self.y0 + i / w)
        })
    }
}

/// What a detector says it sees: an object category, or stairs (a detector
/// class of their own, as in the paper, though no object is a stair).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Label {
    Object(Category),
    Stairs,
}

/// One object a detector reports in an image.
#[derive(Debug, Clone, PartialEq)]
pub struct Detection {
    /// What the detector thinks it is (possibly wrong: a sofa may be called a bed).
    pub label: Label,
    /// Detector confidence in `[0, 1]`.
    pub confidence: f32,
    pub mask: Mask,
}

/// Everything the agent gets in one step. Borrowed, so a simulator can hand
/// out its render buffers without copying them.
#[derive(Debug, Clone, Copy)]
pub struct Observation<'a> {
    /// The colour image, taken from the same pose as the depth image.
    pub rgb: Colour<'a>,
    /// Planar depth in metres, `width * height` of [`Observation::intrinsics`],
    /// row-major; values outside the intrinsics' range (or not finite) are no
    /// reading.
    pub depth: &'a [f32],
    pub pose: CameraPose,
    /// Intrinsics of the depth image; detection masks are in its pixels too.
    pub intrinsics: Intrinsics,
    pub detections: &'a [Detection],
}

/// A step's colour image: its pixels, or a way to get them later.
///
/// The agent keeps every step's view (docs/agent.md's memory) but shows only a few
/// of them to its policy. A robot has the pixels anyway; a simulator would
/// spend most of its time drawing colour images nobody looks at, so it may
/// hand out [`Colour::OnRequest`] instead and draw a view when it is asked
/// for (the scene does not change, so the pixels are the ones it would have
/// drawn at that step).
#[derive(Debug, Clone, Copy)]
pub enum Colour<'a> {
    /// `intrinsics.width * intrinsics.height * 3` bytes, row-major, top row first.
    Pixels { rgb: &'a [u8], intrinsics: Intrinsics },
    /// Drawn on request from the observation's pose.
    OnRequest(&'a Arc<dyn ColourSource>),
}

impl Colour<'_> {
    /// Intrinsics of the colour image (same pose and depth range as the
    /// depth image; its own resolution).
    pub fn intrinsics(&self) -> Intrinsics {
        match self {
            Colour::Pixels { intrinsics, .. } => *intrinsics,
            Colour::OnRequest(source) => source.intrinsics(),
        }
    }

    /// The pixels seen from `pose` (the observation's pose), drawing them if
    /// they were only promised.
    pub fn pixels(&self, pose: &CameraPose) -> Vec<u8> {
        match self {
            Colour::Pixels { rgb, .. } => rgb.to_vec(),
            Colour::OnRequest(source) => source.render(pose),
        }
    }
}

/// Draws colour images of a scene on request: what a simulator hands the
/// agent in [`Colour::OnRequest`]. It can draw only what its camera would
/// see from a pose the agent was at; it tells nothing else of the scene.
pub trait ColourSource: Send + Sync + std::fmt::Debug {
    /// Intrinsics of the images it draws.
    fn intrinsics(&self) -> Intrinsics;
    /// `width * height * 3` bytes, row-major, top row first: the view from `pose`.
    fn render(&self, pose: &CameraPose) -> Vec<u8>;
}

/// What the agent tells the robot to do next: one discrete action, or stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "SCREAMING_SNAKE_CASE")]
pub enum Command {
    MoveForward,
    TurnLeft,
    TurnRight,
    LookUp,
    LookDown,
    Stop,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn agent_back_projected_pixel_projects_back_onto_itself() {
        let k = Intrinsics::from_hfov(640, 480, 79.0, 0.5, 5.0);
        let pose = CameraPose {
            position: [1.0, 2.0, 0.88],
            yaw: 0.7,
            pitch: -0.3,
        };
        let p = k.back_project(&pose, 100, 400, 3.0);
        let (c, r, z) = k.project(&pose, p).unwrap();
        assert!((c - 100.5).abs() < 1e-3 && (r - 400.5).abs() < 1e-3 && (z - 3.0).abs() < 1e-4);
    }

    #[test]
    fn agent_mask_pixels_are_its_set_bits() {
        let mut m = Mask::full_box(10, 20, 3, 2);
        m.bits[4] = false;
        let px: Vec<_> = m.pixels().collect();
        assert_eq!(m.area(), 5);
        assert!(px.contains(&(12, 20)) && !px.contains(&(11, 21)) && px.contains(&(10, 21)));
    }
}
