//! A warmed-up renderer allocates nothing per frame: a counting global
//! allocator (per thread) proves it for every layer choice.

use crate::counting_alloc::allocations;
use crate::render_common;

use pigeon::sim::render::{Camera, Layers, Renderer, SceneMesh, instance_pixel_counts_into, viewpoints};

#[test]
fn render_warmed_renderer_allocates_nothing_per_frame() {
    let scene = render_common::hand_house();
    let mesh = SceneMesh::build(&scene);
    let poses = viewpoints(&scene, 16, 2);
    for (camera, layers) in [
        (Camera::default(), Layers::ALL),
        (Camera::default(), Layers::RGB_DEPTH),
        (
            Camera {
                width: 160,
                height: 120,
                ..Camera::default()
            },
            Layers::DEPTH,
        ),
    ] {
        let mut renderer = Renderer::new(&camera);
        let mut counts = Vec::new();
        for pose in &poses {
            let frame = renderer.render(&mesh, pose, layers);
            instance_pixel_counts_into(frame.instance, &mut counts);
        }
        let frames = 3 * poses.len();
        let before = allocations();
        for i in 0..frames {
            let frame = renderer.render(&mesh, &poses[i % poses.len()], layers);
            instance_pixel_counts_into(frame.instance, &mut counts);
        }
        let allocations = allocations() - before;
        eprintln!(
            "{layers:?} {}x{}: {allocations} allocations in {frames} frames",
            camera.width, camera.height
        );
        assert_eq!(
            allocations, 0,
            "{layers:?}: {allocations} allocations in {frames} warmed frames"
        );
    }
}
