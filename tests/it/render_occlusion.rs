//! Occlusion culling changes the cost of a frame, not the frame: over many
//! viewpoints of procedural two-floor houses, depth is identical with and
//! without it, and instance ids differ only where two surfaces lie at
//! exactly the same depth (a handful of pixels).

use pigeon::scene::procedural::{CountRange, ProceduralConfig, generate};
use pigeon::sim::render::{Camera, Layers, Renderer, SceneMesh, viewpoints};

#[test]
fn render_occlusion_culling_leaves_the_frame_as_it_was() {
    let cfg = ProceduralConfig {
        floors: Some(2),
        rooms: CountRange { min: 8, max: 10 },
        ..ProceduralConfig::default()
    };
    let camera = Camera {
        width: 320,
        height: 240,
        ..Camera::default()
    };
    let layers = Layers {
        rgb: true,
        depth: true,
        instance: true,
        stairs: true,
    };
    let (mut pixels, mut id_mismatches, mut frames) = (0usize, 0usize, 0usize);
    for seed in [3, 11, 29] {
        let scene = generate(seed, &cfg);
        let mesh = SceneMesh::build(&scene);
        let mut culled = Renderer::new(&camera);
        let mut plain = Renderer::new(&camera);
        plain.set_occlusion_culling(false);
        for pose in viewpoints(&scene, 40, seed) {
            let a = culled.render(&mesh, &pose, layers);
            let b = plain.render(&mesh, &pose, layers);
            for (i, (da, db)) in a.depth.iter().zip(b.depth).enumerate() {
                assert!(
                    da.to_bits() == db.to_bits(),
                    "house {seed}, pose {pose:?}: depth at pixel {i} is {da} culled, {db} plain"
                );
            }
            id_mismatches += a.instance.iter().zip(b.instance).filter(|(x, y)| x != y).count();
            id_mismatches += a.stairs.iter().zip(b.stairs).filter(|(x, y)| x != y).count();
            pixels += a.instance.len();
            frames += 1;
        }
    }
    assert!(frames >= 60, "only {frames} viewpoints");
    let share = id_mismatches as f64 / pixels as f64;
    assert!(share < 1e-3, "ids differ at {id_mismatches} of {pixels} pixels");
}
