//! A warmed-up renderer allocates nothing per frame: a counting global
//! allocator (this test binary only) proves it for every layer choice.

mod counting_alloc;
mod render_common;

use std::sync::atomic::Ordering;

use counting_alloc::ALLOCATIONS;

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
        let before = ALLOCATIONS.load(Ordering::Relaxed);
        for i in 0..frames {
            let frame = renderer.render(&mesh, &poses[i % poses.len()], layers);
            instance_pixel_counts_into(frame.instance, &mut counts);
        }
        let allocations = ALLOCATIONS.load(Ordering::Relaxed) - before;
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
