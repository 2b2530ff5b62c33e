//! The motion model on hand-built maps: step geometry, turning and looking,
//! collisions without sliding, stairs up and down, the step limit.

use std::f32::consts::{FRAC_PI_2, FRAC_PI_6, PI};

use pigeon::scene::{Floor, Scene, SceneSource, Stair};
use pigeon::sim::Pose;
use pigeon::sim::metrics::{EpisodeMetrics, MetricsConfig};
use pigeon::sim::motion::{Action, EndReason, MotionConfig, MotionError, MotionModel, Walker, parse_actions};
use pigeon::sim::world::NavigableMap;

fn floor(elevation: f32) -> Floor {
    Floor {
        elevation,
        ceiling_height: 2.5,
        rooms: vec![],
        walls: vec![],
        objects: vec![],
    }
}

fn scene(floors: Vec<Floor>, stairs: Vec<Stair>) -> Scene {
    Scene {
        format_version: 1,
        id: "test".into(),
        source: SceneSource::Native,
        floors,
        stairs,
    }
}

/// A stair from x = 2 to x = 4 (climbing +x), 1 m wide, floor 0 (z 0) to floor 1 (z 2).
fn stair() -> Stair {
    Stair {
        id: "st".into(),
        lower_floor: 0,
        upper_floor: 1,
        bottom: [2.0, 0.0],
        yaw: 0.0,
        width: 1.0,
        run: 2.0,
        rise: 2.0,
        steps: 10,
    }
}

/// Floor 0: x in [0, 4], |y| <= 1 (the stair footprint included); floor 1:
/// x in [4, 6], |y| <= 1 (the stairwell x < 4 has no floor).
fn two_floors(floor: usize, p: [f32; 2]) -> bool {
    let [x, y] = p;
    match floor {
        0 => (0.0..=4.0).contains(&x) && y.abs() <= 1.0,
        1 => (4.0..=6.0).contains(&x) && y.abs() <= 1.0,
        _ => false,
    }
}

fn open(_: usize, p: [f32; 2]) -> bool {
    p[0].abs() <= 10.0 && p[1].abs() <= 10.0
}

fn close(a: f32, b: f32) -> bool {
    (a - b).abs() < 1e-4
}

fn run(model: &MotionModel, map: &dyn NavigableMap, start: Pose, actions: &str) -> Pose {
    let mut w = Walker::new(model, map, start);
    for a in parse_actions(actions).unwrap() {
        w.act(a).unwrap();
    }
    *w.state()
}

#[test]
fn forward_moves_a_quarter_metre_along_the_heading() {
    let model = MotionModel::new(&scene(vec![floor(0.0)], vec![]), MotionConfig::default()).unwrap();
    let s = model.start(&open, 0, 1.0, 1.0, 0.0).unwrap();
    let (n, hit) = model.apply(&open, &s, Action::MoveForward);
    assert!(!hit && close(n.x, 1.25) && close(n.y, 1.0));
    let s = model.start(&open, 0, 1.0, 1.0, FRAC_PI_2).unwrap();
    let (n, _) = model.apply(&open, &s, Action::MoveForward);
    assert!(close(n.x, 1.0) && close(n.y, 1.25));
}

#[test]
fn turns_are_counter_clockwise_for_left_and_wrap() {
    let model = MotionModel::new(&scene(vec![floor(0.0)], vec![]), MotionConfig::default()).unwrap();
    let s = model.start(&open, 0, 0.0, 0.0, 0.0).unwrap();
    let (l, _) = model.apply(&open, &s, Action::TurnLeft);
    assert!(close(l.yaw, FRAC_PI_6));
    let (r, _) = model.apply(&open, &s, Action::TurnRight);
    assert!(close(r.yaw, -FRAC_PI_6));
    // Left then forward moves towards +y (CCW from +x).
    let n = run(&model, &open, s, "3L,F");
    assert!(close(n.x, 0.0) && close(n.y, 0.25));
    // The model itself keeps the yaw in (-pi, pi]: the poses are compared
    // as they come out, never wrapped here.
    for (turns, want) in [
        ("12L", 0.0),
        ("7L", -5.0 * FRAC_PI_6),
        ("7R", 5.0 * FRAC_PI_6),
        ("13R", -FRAC_PI_6),
        ("25L", FRAC_PI_6),
    ] {
        let yaw = run(&model, &open, s, turns).yaw;
        assert!(close(yaw, want), "{turns}: yaw {yaw}, want {want}");
    }
    // A start yaw outside the range is wrapped too.
    assert!(close(model.start(&open, 0, 0.0, 0.0, 2.5 * PI).unwrap().yaw, FRAC_PI_2));
    assert!(close(
        model.start(&open, 0, 0.0, 0.0, -1.5 * PI).unwrap().yaw,
        FRAC_PI_2
    ));
}

#[test]
fn looking_is_clamped_to_the_pitch_limits() {
    let model = MotionModel::new(&scene(vec![floor(0.0)], vec![]), MotionConfig::default()).unwrap();
    let s = model.start(&open, 0, 0.0, 0.0, 0.0).unwrap();
    assert!(close(run(&model, &open, s, "U").pitch, 30f32.to_radians()));
    assert!(close(run(&model, &open, s, "3U").pitch, 30f32.to_radians()));
    assert!(close(run(&model, &open, s, "5D").pitch, -60f32.to_radians()));
    assert!(close(run(&model, &open, s, "U,D").pitch, 0.0));
    // Looking does not move the agent.
    let n = run(&model, &open, s, "U,D,D");
    assert_eq!((n.x, n.y, n.z, n.yaw), (s.x, s.y, s.z, s.yaw));
}

#[test]
fn a_blocked_move_stays_put_without_sliding() {
    // A wall band at 1.0 <= x <= 1.1; the agent faces it at an angle.
    let walled = |_: usize, p: [f32; 2]| !(1.0..=1.1).contains(&p[0]) && p[0] >= -5.0;
    let model = MotionModel::new(&scene(vec![floor(0.0)], vec![]), MotionConfig::default()).unwrap();
    let s = model.start(&walled, 0, 0.9, 0.0, 0.3).unwrap();
    let mut w = Walker::new(&model, &walled, s);
    let rec = w.act(Action::MoveForward).unwrap();
    assert!(rec.collided);
    assert_eq!(rec.state, s, "a blocked move must not slide along the wall");
    assert_eq!(w.collisions(), 1);
    assert_eq!(w.path_length(), 0.0);
}

#[test]
fn a_move_cannot_jump_over_a_thin_wall() {
    // 6 cm wall; start 10 cm before it: the end point (x = 1.15) is free but
    // the segment crosses the wall.
    let thin = |_: usize, p: [f32; 2]| !(1.0..=1.06).contains(&p[0]);
    let model = MotionModel::new(&scene(vec![floor(0.0)], vec![]), MotionConfig::default()).unwrap();
    let s = model.start(&thin, 0, 0.9, 0.0, 0.0).unwrap();
    assert!(thin(0, [1.15, 0.0]));
    let (n, hit) = model.apply(&thin, &s, Action::MoveForward);
    assert!(hit && n == s);
}

#[test]
fn start_must_be_navigable_and_on_an_existing_floor() {
    let model = MotionModel::new(&scene(vec![floor(0.0)], vec![]), MotionConfig::default()).unwrap();
    assert!(matches!(
        model.start(&two_floors, 0, -1.0, 0.0, 0.0),
        Err(MotionError::StartNotNavigable { .. })
    ));
    assert!(matches!(
        model.start(&two_floors, 3, 1.0, 0.0, 0.0),
        Err(MotionError::NoSuchFloor { .. })
    ));
}

#[test]
fn climbing_and_descending_a_stair_by_walking() {
    let model = MotionModel::new(
        &scene(vec![floor(0.0), floor(2.0)], vec![stair()]),
        MotionConfig::default(),
    )
    .unwrap();
    let s = model.start(&two_floors, 0, 1.0, 0.0, 0.0).unwrap();
    assert_eq!((s.floor, s.z), (0, 0.0));
    // 8 moves: x = 3, half way up the stair, still on floor 0's grid.
    let mid = run(&model, &two_floors, s, "8F");
    assert!(close(mid.x, 3.0) && close(mid.z, 1.0) && mid.floor == 0);
    // 13 moves: x = 4.25, off the top edge onto floor 1.
    let top = run(&model, &two_floors, s, "13F");
    assert!(close(top.x, 4.25));
    assert_eq!(top.floor, 1);
    assert!(close(top.z, 2.0));
    // Turn round and walk back down into the stairwell and off the bottom.
    let back = run(&model, &two_floors, top, "6L,5F");
    assert!(close(back.x, 3.0) && back.floor == 0 && close(back.z, 1.0));
    let down = run(&model, &two_floors, top, "6L,13F");
    assert!(close(down.x, 1.0) && down.floor == 0 && close(down.z, 0.0));
    // Path length counts the slope: 13 moves of which 8 on the 45-degree stair.
    let mut w = Walker::new(&model, &two_floors, s);
    for _ in 0..13 {
        w.act(Action::MoveForward).unwrap();
    }
    let expected = 1.0 + 2.0 * 2f32.sqrt() + 0.25;
    assert!((w.path_length() - expected).abs() < 1e-3, "{}", w.path_length());
}

#[test]
fn the_top_edge_works_whichever_grid_holds_the_edge_cells() {
    // Grid cells straddle the edge: the lower grid's stair ends (and the
    // upper grid's landing starts) half a cell before or after x = 4.
    for boundary in [3.975f32, 4.0, 4.025] {
        let map = move |floor: usize, p: [f32; 2]| match floor {
            0 => (0.0..boundary).contains(&p[0]) && p[1].abs() <= 1.0,
            1 => (boundary..=6.0).contains(&p[0]) && p[1].abs() <= 1.0,
            _ => false,
        };
        let model = MotionModel::new(
            &scene(vec![floor(0.0), floor(2.0)], vec![stair()]),
            MotionConfig::default(),
        )
        .unwrap();
        // Start at x = 1.01 so samples never land exactly on the boundary.
        let s = model.start(&map, 0, 1.01, 0.0, 0.0).unwrap();
        let top = run(&model, &map, s, "14F");
        assert!(
            close(top.x, 4.51) && top.floor == 1 && close(top.z, 2.0),
            "boundary {boundary}: {top:?}"
        );
        let down = run(&model, &map, top, "6L,14F");
        assert!(
            close(down.x, 1.01) && down.floor == 0 && close(down.z, 0.0),
            "boundary {boundary}: {down:?}"
        );
    }
}

/// Walk straight from `(x, y)` on `floor` along `yaw` until the floor
/// changes or a move is blocked (at most 60 moves): the pose reached.
fn walk_straight(model: &MotionModel, map: &dyn NavigableMap, floor: usize, p: [f32; 2], yaw: f32) -> Option<Pose> {
    let mut pose = model.start(map, floor, p[0], p[1], yaw).ok()?;
    for _ in 0..60 {
        let (next, blocked) = model.apply(map, &pose, Action::MoveForward);
        if blocked || next.floor != floor {
            return Some(next);
        }
        pose = next;
    }
    Some(pose)
}

#[test]
fn every_procedural_stair_is_walked_up_and_down_its_centre_line() {
    // Real houses and their ground truth: a stair's top edge can fall on
    // a grid cell's centre, and a sample of a move can land a float's
    // width past the band around the edge; neither may wall the stair off.
    use pigeon::scene::procedural::{ProceduralConfig, generate};
    use pigeon::truth::{GroundTruth, TruthConfig};
    let config = ProceduralConfig {
        floors: Some(2),
        ..ProceduralConfig::default()
    };
    let mut walked = 0;
    for seed in 0..12 {
        let scene = generate(seed, &config);
        let truth = GroundTruth::build(&scene, &TruthConfig::default()).unwrap();
        let model = MotionModel::new(&scene, MotionConfig::default()).unwrap();
        for st in &scene.stairs {
            let dir = [st.yaw.cos(), st.yaw.sin()];
            let at = |t: f32| [st.bottom[0] + dir[0] * t, st.bottom[1] + dir[1] * t];
            let up = walk_straight(&model, &truth, st.lower_floor, at(-0.5), st.yaw)
                .unwrap_or_else(|| panic!("seed {seed} {}: no start below the stair", st.id));
            assert_eq!(
                up.floor, st.upper_floor,
                "seed {seed} {}: walking up stopped at {up:?}",
                st.id
            );
            let down = walk_straight(&model, &truth, st.upper_floor, at(st.run + 0.6), st.yaw + PI)
                .unwrap_or_else(|| panic!("seed {seed} {}: no start above the stair", st.id));
            assert_eq!(
                down.floor, st.lower_floor,
                "seed {seed} {}: walking down stopped at {down:?}",
                st.id
            );
            walked += 1;
        }
    }
    assert!(walked >= 10, "only {walked} stairs");
}

#[test]
fn stepping_off_the_side_of_a_stair_high_up_is_blocked() {
    let model = MotionModel::new(
        &scene(vec![floor(0.0), floor(2.0)], vec![stair()]),
        MotionConfig::default(),
    )
    .unwrap();
    let s = model.start(&two_floors, 0, 1.0, 0.0, 0.0).unwrap();
    let mid = run(&model, &two_floors, s, "8F,3L");
    let edge = run(&model, &two_floors, mid, "2F");
    assert!(close(edge.y, 0.5) && close(edge.z, 1.0), "{edge:?}");
    let (n, hit) = model.apply(&two_floors, &edge, Action::MoveForward);
    assert!(hit, "fell off the stair's side: {n:?}");
    // Near the bottom the step down is small and allowed.
    let low = run(&model, &two_floors, s, "4F,3L,3F");
    assert!(close(low.y, 0.75) && close(low.z, 0.0) && low.floor == 0);
}

#[test]
fn the_episode_ends_at_stop_or_the_step_limit() {
    let config = MotionConfig {
        max_steps: 3,
        ..MotionConfig::default()
    };
    let model = MotionModel::new(&scene(vec![floor(0.0)], vec![]), config).unwrap();
    let s = model.start(&open, 0, 0.0, 0.0, 0.0).unwrap();
    let mut w = Walker::new(&model, &open, s);
    assert_eq!(w.act(Action::MoveForward).unwrap().ended, None);
    w.act(Action::TurnLeft).unwrap();
    assert_eq!(w.act(Action::MoveForward).unwrap().ended, Some(EndReason::StepLimit));
    assert!(matches!(
        w.act(Action::Stop),
        Err(MotionError::EpisodeOver { index: 4, .. })
    ));
    let m = EpisodeMetrics::compute(&w.summary(Some(1.0), Some(0.0)), &MetricsConfig::default());
    assert!(!m.success && !m.stopped && m.steps == 3);

    let model = MotionModel::new(&scene(vec![floor(0.0)], vec![]), MotionConfig::default()).unwrap();
    let mut w = Walker::new(&model, &open, s);
    assert_eq!(w.act(Action::Stop).unwrap().ended, Some(EndReason::Stopped));
    assert!(w.act(Action::MoveForward).is_err());
    assert_eq!(w.steps(), 1);
}

#[test]
fn default_limit_is_500_steps() {
    let model = MotionModel::new(&scene(vec![floor(0.0)], vec![]), MotionConfig::default()).unwrap();
    let s = model.start(&open, 0, 0.0, 0.0, 0.0).unwrap();
    let mut w = Walker::new(&model, &open, s);
    for _ in 0..499 {
        assert!(w.act(Action::TurnLeft).unwrap().ended.is_none());
    }
    assert_eq!(w.act(Action::TurnLeft).unwrap().ended, Some(EndReason::StepLimit));
}

#[test]
fn a_walked_trajectory_scores_as_expected() {
    // Goal region: x >= 3 (distance = 3 - x). Start at x = 1: d0 = 2.
    let model = MotionModel::new(&scene(vec![floor(0.0)], vec![]), MotionConfig::default()).unwrap();
    let s = model.start(&open, 0, 1.0, 0.0, 0.0).unwrap();
    let dist = |st: &Pose| Some((3.0 - st.x).max(0.0));
    let mut w = Walker::new(&model, &open, s);
    for a in parse_actions("8F,S").unwrap() {
        w.act(a).unwrap();
    }
    let m = EpisodeMetrics::compute(&w.summary(dist(&s), dist(w.state())), &MetricsConfig::default());
    assert!(m.success && close(m.spl, 1.0) && m.steps == 9);
    // A detour: 2 moves back, turn round, 10 moves: L = 3 m.
    let mut w = Walker::new(&model, &open, s);
    for a in parse_actions("6L,2F,6L,10F,S").unwrap() {
        w.act(a).unwrap();
    }
    let m = EpisodeMetrics::compute(&w.summary(dist(&s), dist(w.state())), &MetricsConfig::default());
    assert!(m.success && close(m.spl, 2.0 / 3.0), "{m:?}");
}

#[test]
fn action_syntax() {
    use Action::*;
    assert_eq!(
        parse_actions("F,F,L,R,U,D,S").unwrap(),
        vec![MoveForward, MoveForward, TurnLeft, TurnRight, LookUp, LookDown, Stop]
    );
    assert_eq!(
        parse_actions("2f 1L\nmove_forward # go\nSTOP").unwrap(),
        vec![MoveForward, MoveForward, TurnLeft, MoveForward, Stop]
    );
    assert!(parse_actions("F,X").unwrap_err().contains("unknown action 'X'"));
    assert!(parse_actions("0F").is_err());
    assert!(parse_actions("").unwrap().is_empty());
    let json = serde_json::to_string(&TurnLeft).unwrap();
    assert_eq!(json, "\"TURN_LEFT\"");
}

#[test]
fn config_from_toml_and_validation() {
    let c: MotionConfig = toml::from_str("forward_step = 0.5\nmax_steps = 100").unwrap();
    assert_eq!((c.forward_step, c.max_steps, c.turn_angle_deg), (0.5, 100, 30.0));
    assert!(toml::from_str::<MotionConfig>("forward = 1").is_err());
    let bad = MotionConfig {
        forward_step: -1.0,
        ..MotionConfig::default()
    };
    let err = MotionModel::new(&scene(vec![floor(0.0)], vec![]), bad).unwrap_err();
    assert!(err.to_string().contains("forward_step"));
    let mut st = stair();
    st.upper_floor = 5;
    let err = MotionModel::new(&scene(vec![floor(0.0)], vec![st]), MotionConfig::default()).unwrap_err();
    assert!(err.to_string().contains("stair `st`"));
}
