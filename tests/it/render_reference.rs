//! The rasterizer against an independent reference: parry3d ray casts through
//! every pixel centre of the same triangles, and analytic answers for a box.

use crate::render_common;

use parry3d::math::Vector;
use parry3d::query::Ray;
use parry3d::shape::{CompositeShapeRef, TriMesh};
use pigeon::scene::{Category, Floor, Object, Scene, SceneSource, ShapeKind};
use pigeon::sim::render::{Camera, Layers, Pose, Renderer, SceneMesh, instance_pixel_counts, viewpoints};

/// The scene's triangles as a parry mesh, with each triangle's instance id.
fn reference(mesh: &SceneMesh) -> (TriMesh, Vec<u32>) {
    let mut verts = Vec::new();
    let mut tris = Vec::new();
    let mut ids = Vec::new();
    for (p, id) in mesh.triangles() {
        let base = verts.len() as u32;
        for q in p {
            verts.push(Vector::new(q.x, q.y, q.z));
        }
        tris.push([base, base + 1, base + 2]);
        ids.push(id);
    }
    (TriMesh::new(verts, tris).expect("reference mesh"), ids)
}

struct Agreement {
    pixels: usize,
    agree: usize,
}

/// Compare one frame pixel by pixel: same instance id and depth within 1 cm
/// (both "no surface" counts as agreement).
fn compare(
    camera: &Camera,
    renderer: &mut Renderer,
    mesh: &SceneMesh,
    oracle: &(TriMesh, Vec<u32>),
    pose: &Pose,
) -> Agreement {
    let frame = renderer.render(mesh, pose, Layers::ALL);
    let mut agree = 0;
    for row in 0..camera.height {
        for col in 0..camera.width {
            let (o, d) = camera.pixel_ray(pose, col, row);
            let ray = Ray::new(Vector::new(o.x, o.y, o.z), Vector::new(d.x, d.y, d.z));
            let hit = CompositeShapeRef(&oracle.0).cast_local_ray(&ray, 1000.0, true);
            let k = (row * camera.width + col) as usize;
            let (depth, id) = (frame.depth[k], frame.instance[k]);
            let ok = match hit {
                None => !depth.is_finite() && id == 0,
                Some((tri, toi)) => (depth - toi).abs() <= 0.01 && id == oracle.1[tri as usize],
            };
            agree += ok as usize;
        }
    }
    Agreement {
        pixels: (camera.width * camera.height) as usize,
        agree,
    }
}

fn check_poses(scene: &Scene, camera: &Camera, poses: &[Pose], min_per_pose: f64) {
    let mesh = SceneMesh::build(scene);
    let oracle = reference(&mesh);
    let mut renderer = Renderer::new(camera);
    let (mut pixels, mut agree) = (0usize, 0usize);
    for (i, pose) in poses.iter().enumerate() {
        let a = compare(camera, &mut renderer, &mesh, &oracle, pose);
        let frac = a.agree as f64 / a.pixels as f64;
        assert!(
            frac >= min_per_pose,
            "pose {i} {pose:?}: only {:.3}% of pixels agree",
            frac * 100.0
        );
        pixels += a.pixels;
        agree += a.agree;
    }
    let frac = agree as f64 / pixels as f64;
    eprintln!(
        "{} poses, {pixels} pixels: {} disagree, {:.4}% agree with the ray-cast reference",
        poses.len(),
        pixels - agree,
        frac * 100.0
    );
    assert!(frac >= 0.995, "only {:.3}% of pixels agree", frac * 100.0);
}

#[test]
fn render_hand_house_matches_ray_casts_over_50_poses() {
    let scene = render_common::hand_house();
    let poses = viewpoints(&scene, 50, 11);
    assert_eq!(poses.len(), 50);
    assert!(poses.iter().any(|p| p.floor == 1) && poses.iter().any(|p| p.floor == 0));
    let camera = Camera {
        width: 320,
        height: 240,
        ..Camera::default()
    };
    check_poses(&scene, &camera, &poses, 0.98);
}

#[test]
fn render_full_size_pitched_and_stair_views_match_ray_casts() {
    let scene = render_common::hand_house();
    let camera = Camera::default();
    let mut poses = viewpoints(&scene, 4, 5);
    for p in poses.iter_mut().take(2) {
        p.pitch = -30f32.to_radians();
    }
    poses[3].pitch = 30f32.to_radians();
    // half way up the stair, looking up it and back down into the hallway
    let mut up = Pose::standing(&scene, 0, 9.3, 6.0, std::f32::consts::FRAC_PI_2).unwrap();
    assert!((up.z - 1.5).abs() < 1e-4, "stair height {}", up.z);
    poses.push(up);
    up.yaw = -std::f32::consts::FRAC_PI_2;
    poses.push(up);
    check_poses(&scene, &camera, &poses, 0.98);
}

fn box_scene(object: Object) -> Scene {
    Scene {
        format_version: 1,
        id: "box".into(),
        source: SceneSource::Native,
        floors: vec![Floor {
            elevation: 0.0,
            ceiling_height: 2.5,
            rooms: vec![],
            walls: vec![],
            objects: vec![object],
        }],
        stairs: vec![],
    }
}

#[test]
fn render_a_box_fills_exactly_its_analytic_image_region() {
    // camera at the origin 0.88 m up looking along +x; a box whose near face
    // is the plane x = 2.9, spanning y in [-0.61, 0.53] and z in [0.3, 1.7]
    let object = Object {
        id: "b".into(),
        category: Category::Other,
        center: [3.0, -0.04, 1.0],
        size: [0.2, 1.14, 1.4],
        yaw: 0.0,
        shape: Some(ShapeKind::Box),
        source_type: None,
    };
    let scene = box_scene(object);
    let camera = Camera::default();
    let pose = Pose {
        x: 0.0,
        y: 0.0,
        floor: 0,
        z: 0.0,
        yaw: 0.0,
        pitch: 0.0,
    };
    let mesh = SceneMesh::build(&scene);
    let mut renderer = Renderer::new(&camera);
    let frame = renderer.render(&mesh, &pose, Layers::ALL);

    // expected: pixel centres whose ray meets the face rectangle
    let f = camera.focal_px() as f64;
    let (w, h) = (camera.width, camera.height);
    let mut expected = 0u32;
    for row in 0..h {
        for col in 0..w {
            let u = (col as f64 + 0.5 - w as f64 / 2.0) / f; // to the right = -y
            let v = (row as f64 + 0.5 - h as f64 / 2.0) / f; // down = -z
            let (y, z) = (-u * 2.9, 0.88 - v * 2.9);
            let inside = (-0.61..=0.53).contains(&y) && (0.3..=1.7).contains(&z);
            let k = (row * w + col) as usize;
            if inside {
                expected += 1;
                assert_eq!(frame.instance[k], 1, "pixel ({col}, {row}) should see the box");
                assert!(
                    (frame.depth[k] - 2.9).abs() < 1e-4,
                    "depth {} at ({col}, {row})",
                    frame.depth[k]
                );
            } else {
                assert_eq!(frame.instance[k], 0, "pixel ({col}, {row}) should miss the box");
                assert!(frame.depth[k].is_infinite());
            }
        }
    }
    let counts = instance_pixel_counts(frame.instance);
    assert_eq!(counts.len(), 1);
    assert_eq!(counts[&1], expected);
    assert!(expected > 10_000, "the box should cover a large region, got {expected}");
    let rgb = frame.rgb;
    assert_eq!(rgb.len(), (w * h * 3) as usize);
}

#[test]
fn render_instance_counts_equal_counting_the_id_buffer() {
    let scene = render_common::hand_house();
    let mesh = SceneMesh::build(&scene);
    let camera = Camera::default();
    let mut renderer = Renderer::new(&camera);
    let n_objects = scene.objects().count() as u32;
    let mut seen = 0;
    for pose in viewpoints(&scene, 10, 3) {
        let frame = renderer.render(&mesh, &pose, Layers::ALL);
        let counts = instance_pixel_counts(frame.instance);
        for (&id, &n) in &counts {
            assert!(id >= 1 && id <= n_objects);
            assert_eq!(n as usize, frame.instance.iter().filter(|&&x| x == id).count());
        }
        let structure = frame.instance.iter().filter(|&&x| x == 0).count();
        assert_eq!(
            counts.values().map(|&n| n as usize).sum::<usize>() + structure,
            frame.instance.len()
        );
        seen += counts.len();
    }
    assert!(seen > 10, "the viewpoints should see objects");
}

#[test]
fn render_depth_only_frames_equal_the_depth_of_full_frames() {
    let scene = render_common::hand_house();
    let mesh = SceneMesh::build(&scene);
    let camera = Camera {
        width: 160,
        height: 120,
        ..Camera::default()
    };
    let mut a = Renderer::new(&camera);
    let mut b = Renderer::new(&camera);
    for pose in viewpoints(&scene, 8, 9) {
        let full = a.render(&mesh, &pose, Layers::ALL);
        let depth = b.render(&mesh, &pose, Layers::DEPTH);
        assert!(depth.rgb.is_empty() && depth.instance.is_empty());
        assert_eq!(full.depth.len(), depth.depth.len());
        assert!(
            full.depth
                .iter()
                .zip(depth.depth)
                .all(|(x, y)| x.to_bits() == y.to_bits())
        );
    }
}

#[test]
fn render_procedural_houses_match_ray_casts_over_50_poses() {
    use pigeon::scene::procedural::{CountRange, ProceduralConfig, generate};
    let cfg = ProceduralConfig {
        floors: Some(2),
        rooms: CountRange { min: 10, max: 10 },
        ..ProceduralConfig::default()
    };
    let camera = Camera {
        width: 320,
        height: 240,
        ..Camera::default()
    };
    for seed in [1u64, 2] {
        let scene = generate(seed, &cfg);
        let poses = viewpoints(&scene, 25, seed + 100);
        assert_eq!(poses.len(), 25, "seed {seed}");
        check_poses(&scene, &camera, &poses, 0.98);
    }
}
