//! Motion and the renderer agree on directions: after TURN_LEFT an object
//! ahead slides to the right of the picture, after MOVE_FORWARD it grows,
//! after LOOK_DOWN it rises in the picture. Checked on instance ids, so the
//! test reads the frames the way a person reads them.

use pigeon::scene::{Category, Floor, Object, Room, RoomType, Scene, SceneSource};
use pigeon::sim::motion::{Action, MotionConfig, MotionModel};
use pigeon::sim::render::{Camera, Layers, Pose, Renderer, SceneMesh};
use pigeon::truth::{GroundTruth, TruthConfig};

fn scene() -> Scene {
    Scene {
        format_version: 1,
        id: "view".into(),
        source: SceneSource::Native,
        floors: vec![Floor {
            elevation: 0.0,
            ceiling_height: 2.5,
            rooms: vec![Room {
                id: "r".into(),
                room_type: RoomType::LivingRoom,
                polygon: vec![[0.0, 0.0], [8.0, 0.0], [8.0, 6.0], [0.0, 6.0]],
            }],
            walls: vec![],
            objects: vec![Object {
                id: "sofa".into(),
                category: Category::Sofa,
                center: [5.0, 3.0, 0.425],
                size: [0.9, 2.0, 0.85],
                yaw: 0.0,
                shape: None,
                source_type: None,
            }],
        }],
        stairs: vec![],
    }
}

/// (pixel count, mean column, mean row) of instance 1 (the sofa).
fn sofa_in_view(renderer: &mut Renderer, mesh: &SceneMesh, s: &Pose) -> (usize, f32, f32) {
    let frame = renderer.render(mesh, s, Layers::ALL);
    let (w, mut n, mut cx, mut cy) = (frame.width as usize, 0usize, 0f32, 0f32);
    for (i, &id) in frame.instance.iter().enumerate() {
        if id == 1 {
            n += 1;
            cx += (i % w) as f32;
            cy += (i / w) as f32;
        }
    }
    assert!(n > 0, "the sofa is out of view at {s:?}");
    (n, cx / n as f32, cy / n as f32)
}

#[test]
fn turning_moving_and_looking_change_the_view_the_right_way() {
    let scene = scene();
    let truth = GroundTruth::build(&scene, &TruthConfig::default()).unwrap();
    let model = MotionModel::new(&scene, MotionConfig::default()).unwrap();
    let mesh = SceneMesh::build(&scene);
    let mut renderer = Renderer::new(&Camera::default());
    let start = model.start(&truth, 0, 1.5, 3.0, 0.0).unwrap();
    let (n0, x0, y0) = sofa_in_view(&mut renderer, &mesh, &start);
    assert!(
        (x0 - 320.0).abs() < 20.0,
        "sofa ahead should be centred, at column {x0}"
    );

    let (left, _) = model.apply(&truth, &start, Action::TurnLeft);
    let (_, xl, _) = sofa_in_view(&mut renderer, &mesh, &left);
    assert!(
        xl > x0 + 50.0,
        "after TURN_LEFT the sofa should move right: {x0} -> {xl}"
    );
    let (right, _) = model.apply(&truth, &start, Action::TurnRight);
    let (_, xr, _) = sofa_in_view(&mut renderer, &mesh, &right);
    assert!(
        xr < x0 - 50.0,
        "after TURN_RIGHT the sofa should move left: {x0} -> {xr}"
    );

    let (ahead, hit) = model.apply(&truth, &start, Action::MoveForward);
    assert!(!hit);
    let (n1, _, _) = sofa_in_view(&mut renderer, &mesh, &ahead);
    assert!(
        n1 > n0,
        "after MOVE_FORWARD the sofa should look bigger: {n0} -> {n1} pixels"
    );

    let (down, _) = model.apply(&truth, &start, Action::LookDown);
    let (_, _, yd) = sofa_in_view(&mut renderer, &mesh, &down);
    assert!(
        yd < y0 - 50.0,
        "after LOOK_DOWN the sofa should rise in the picture: row {y0} -> {yd}"
    );
}
