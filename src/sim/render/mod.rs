//! First-person rendering (docs/simulator.md): RGB, planar depth and instance ids of a
//! scene from an agent pose, by a CPU scanline z-buffer rasterizer.
//!
//! Build a [`SceneMesh`] once per scene, a [`Renderer`] once per camera, then
//! call [`Renderer::render`] per frame; it allocates nothing once warmed up.
//! [`picture`] turns frames into PNG-ready images. Decisions (depth
//! convention, shapes, colours) are written up in `docs/rendering.md`.

mod camera;
mod frame;
mod mesh;
mod occlusion;
mod palette;
pub mod picture;
mod polygon;
mod raster;
mod shapes;
mod structure;
mod viewpoints;

pub use camera::{Camera, CameraFrame, Pose};
pub use frame::{FrameRef, Layers, instance_pixel_counts, instance_pixel_counts_into};
pub use mesh::SceneMesh;
pub use polygon::contains as room_contains;
pub use raster::Renderer;
pub use viewpoints::{is_clear, looking_at, viewpoints, wander};
