//! Colour images drawn on request: the simulator's side of
//! [`Colour::OnRequest`](crate::agent::Colour).
//!
//! The agent keeps a view of every step but shows only a few to its policy
//! (about 2.5 images per decision, one decision per ~40 steps). Drawing the
//! full-size colour image of every step was most of a collection run's time;
//! drawing it when a decision asks for it gives the same pixels, since the
//! scene does not change and the view is drawn from the pose the
//! observation reported.
//!
//! A decision often shows a view an earlier one showed (the best views of a
//! frontier stay the best for a while): of 640 views drawn in a collection
//! piece, 181 had been drawn before, 170 of them within the last 8 draws.
//! The source keeps its last [`RECENT`] images, so those cost a copy.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex, PoisonError};

use glam::Vec3;

use crate::agent::{CameraPose, ColourSource, Intrinsics};
use crate::sim::render::{Camera, CameraFrame, Layers, Renderer, SceneMesh};

/// Images a [`SceneColour`] keeps (0.92 MB each at 640 x 480).
const RECENT: usize = 8;

/// A drawn view: its pose as bits (the same pose gives the same pixels).
type Drawn = ([u32; 5], Vec<u8>);

/// Draws a scene's colour images from observation poses, one at a time.
pub struct SceneColour {
    mesh: Arc<SceneMesh>,
    camera: Camera,
    intrinsics: Intrinsics,
    /// Made on the first request, then reused, with the last images drawn
    /// (newest last).
    renderer: Mutex<(Option<Renderer>, VecDeque<Drawn>)>,
}

impl std::fmt::Debug for SceneColour {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SceneColour")
            .field("width", &self.camera.width)
            .field("height", &self.camera.height)
            .finish()
    }
}

impl SceneColour {
    /// A source for `mesh` seen through `camera` (its full size).
    pub fn new(mesh: Arc<SceneMesh>, camera: &Camera) -> SceneColour {
        let c = camera;
        SceneColour {
            mesh,
            intrinsics: Intrinsics::from_hfov(c.width, c.height, c.hfov_deg, c.depth_min, c.depth_max),
            camera: camera.clone(),
            renderer: Mutex::new((None, VecDeque::with_capacity(RECENT))),
        }
    }
}

/// The camera frame of an observation's pose: the optical centre, heading and
/// full pitch (the pose's and the mount's), exactly as the env made them.
pub(crate) fn frame_of(pose: &CameraPose) -> CameraFrame {
    let [x, y, z] = pose.position;
    CameraFrame::looking(Vec3::new(x, y, z), pose.yaw, pose.pitch)
}

impl ColourSource for SceneColour {
    fn intrinsics(&self) -> Intrinsics {
        self.intrinsics
    }

    fn render(&self, pose: &CameraPose) -> Vec<u8> {
        let [x, y, z] = pose.position.map(f32::to_bits);
        let key = [x, y, z, pose.yaw.to_bits(), pose.pitch.to_bits()];
        let mut slot = self.renderer.lock().unwrap_or_else(PoisonError::into_inner);
        let (renderer, recent) = &mut *slot;
        if let Some(k) = recent.iter().position(|(pose, _)| *pose == key) {
            let drawn = recent.remove(k).expect("found above");
            let pixels = drawn.1.clone();
            recent.push_back(drawn);
            return pixels;
        }
        let renderer = renderer.get_or_insert_with(|| Renderer::new(&self.camera));
        let pixels = renderer
            .render_from(&self.mesh, &frame_of(pose), Layers::RGB)
            .rgb
            .to_vec();
        if recent.len() == RECENT {
            recent.pop_front();
        }
        recent.push_back((key, pixels.clone()));
        pixels
    }
}
