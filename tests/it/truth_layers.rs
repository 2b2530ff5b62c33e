//! BEV layers, goal regions, scene checks and input errors on hand-built scenes.

use crate::truth_fixtures;

use pigeon::scene::{Category, RoomType};
use pigeon::truth::{GroundTruth, Problem, TruthConfig, TruthError, check_scene};
use truth_fixtures::*;

fn gt(scene: &pigeon::scene::Scene) -> GroundTruth {
    GroundTruth::build(scene, &TruthConfig::default()).expect("ground truth builds")
}

/// Named `truth` so `cargo test truth` selects these tests.
mod truth {
    use super::*;

    #[test]
    fn walls_are_eroded_by_the_agent_radius_and_doors_let_through() {
        let g = gt(&two_rooms(true));
        // wall at x = 5 (0.1 thick): its face at 4.95, so the agent's centre
        // keeps 0.18 m off it
        assert!(g.is_navigable(0, [2.5, 3.0]));
        assert!(!g.is_navigable(0, [5.0, 3.0]));
        assert!(!g.is_navigable(0, [4.85, 3.0]));
        assert!(g.is_navigable(0, [4.7, 3.0]));
        // the door opening (y 1.5..2.4) is navigable in its middle
        assert!(g.is_navigable(0, [5.0, 1.95]));
        let layers = g.floor(0);
        let geo = layers.geometry();
        let door = geo.index_of([5.0, 1.95]).unwrap();
        assert!(layers.doors()[door] && !layers.walls()[door]);
        assert!(layers.walls()[geo.index_of([5.0, 3.0]).unwrap()]);
        assert_eq!(
            layers.room_type_at(geo.index_of([2.0, 2.0]).unwrap()),
            Some(RoomType::Bedroom)
        );
        assert_eq!(
            layers.room_type_at(geo.index_of([8.0, 2.0]).unwrap()),
            Some(RoomType::Bathroom)
        );
        // outside the house
        assert!(!g.is_navigable(0, [-0.3, 2.0]));
        assert!(!g.is_navigable(0, [100.0, 2.0]));
        assert!(!g.is_navigable(7, [2.0, 2.0]));
    }

    #[test]
    fn erosion_is_round_not_square() {
        // a 1 x 1 box obstacle centred at (5, 5) in an open room
        let mut s = open_room(10.0, 10.0, [1.5, 1.5]);
        s.floors[0]
            .objects
            .push(object("cab", Category::Cabinet, [5.0, 5.0, 0.45], [1.0, 1.0, 0.9], 0.0));
        let g = gt(&s);
        // 0.12 m straight off a side: blocked
        assert!(!g.is_navigable(0, [5.62, 5.0]));
        // 0.27 m diagonally off the corner (0.19 m along each axis): a square
        // kernel of half-width 0.18 + half a cell would block it, a disc does not
        assert!(g.is_navigable(0, [5.5 + 0.19, 5.5 + 0.19]));
        // the instance layer holds the box's 1-based id (the plant is 1)
        let layers = g.floor(0);
        let i = layers.geometry().index_of([5.0, 5.0]).unwrap();
        assert_eq!(layers.objects()[i], 2);
        assert!(!layers.navigable()[i]);
    }

    #[test]
    fn goal_regions_stay_within_the_radius_and_behind_no_wall() {
        let g = gt(&two_rooms(true));
        let region = g.goal_region(0).expect("the toilet");
        assert_eq!(region.category, Category::Toilet);
        assert!(!region.is_empty());
        let geo = *g.geometry();
        for &c in &region.cells {
            let p = geo.center_of_index(c as usize);
            // footprint x in [9.4, 9.8] (rotated by pi: still 0.7 x 0.4 about (9.6, 2))
            let dx = (9.25 - p[0]).max(p[0] - 9.95).max(0.0);
            let dy = (1.8 - p[1]).max(p[1] - 2.2).max(0.0);
            assert!((dx * dx + dy * dy).sqrt() <= 1.0 + 1e-4, "{p:?}");
            assert!(g.is_navigable(0, p));
        }
        // an object just behind the dividing wall sees nothing through it
        let mut s = two_rooms(false);
        s.floors[0]
            .objects
            .push(object("plant", Category::Plant, [5.3, 3.0, 0.5], [0.3, 0.3, 1.0], 0.0));
        let g = gt(&s);
        let region = g.goal_region(1).unwrap();
        assert!(!region.is_empty());
        for &c in &region.cells {
            assert!(
                geo.center_of_index(c as usize)[0] > 5.0,
                "goal cell seen through the wall"
            );
        }
    }

    #[test]
    fn stairs_sit_on_the_lower_floor_and_hole_the_upper_one() {
        let g = gt(&two_floors());
        let geo = *g.geometry();
        let mid = geo.index_of([3.5, 3.0]).unwrap();
        assert_eq!(g.floor(0).stairs()[mid], 1);
        assert!(g.floor(0).navigable()[mid]);
        assert_eq!(g.floor(1).stairwell()[mid], 1);
        assert!(!g.floor(1).navigable()[mid]);
        // the lower floor past the stair's top is fenced off from the steps
        assert!(!g.is_navigable(0, [5.05, 3.0]));
        assert!(g.is_navigable(1, [5.3, 3.0]));
        assert!((g.floor(1).elevation() - 2.5).abs() < 1e-6);
    }

    #[test]
    fn good_scenes_pass_the_checks() {
        for s in [two_rooms(true), two_floors(), open_room(6.0, 4.0, [3.0, 2.0])] {
            let g = gt(&s);
            let report = check_scene(&s, &g);
            assert!(report.is_ok(), "{}: {report}", s.id);
            assert!(report.main_component_cells > 0 && report.main_component_cells <= report.navigable_cells);
        }
    }

    #[test]
    fn checks_find_cut_off_rooms_objects_and_floors() {
        let s = two_rooms(false);
        let report = check_scene(&s, &gt(&s));
        assert!(
            report.problems.contains(&Problem::RoomUnreachable {
                floor: 0,
                room: "right".into()
            }),
            "{report}"
        );
        assert!(
            report.problems.contains(&Problem::ObjectUnreachable {
                floor: 0,
                object: "toilet".into()
            }),
            "{report}"
        );

        let mut s = two_floors();
        s.stairs.clear();
        let report = check_scene(&s, &gt(&s));
        assert!(
            report
                .problems
                .iter()
                .any(|p| matches!(p, Problem::FloorNotJoined { .. })),
            "{report}"
        );

        let mut s = two_rooms(true);
        s.floors[0]
            .rooms
            .push(room("closet", RoomType::Storage, 20.0, 20.0, 20.3, 20.3));
        s.floors[0]
            .objects
            .push(object("lost", Category::Vase, [30.0, 30.0, 0.2], [0.2, 0.2, 0.35], 0.0));
        let report = check_scene(&s, &gt(&s));
        assert!(
            report.problems.contains(&Problem::RoomNotNavigable {
                floor: 0,
                room: "closet".into()
            }),
            "{report}"
        );
        assert!(
            report.problems.contains(&Problem::ObjectGoalEmpty {
                floor: 0,
                object: "lost".into()
            }),
            "{report}"
        );
    }

    #[test]
    fn bad_input_is_an_error_naming_the_item_and_field() {
        let mut s = two_floors();
        s.stairs[0].upper_floor = 5;
        let err = GroundTruth::build(&s, &TruthConfig::default()).unwrap_err();
        let msg = err.to_string();
        assert!(matches!(err, TruthError::Scene { .. }));
        assert!(msg.contains("stair 'stair'") && msg.contains("upper_floor"), "{msg}");

        let mut s = two_rooms(true);
        s.floors[0].rooms[1].polygon.truncate(2);
        let msg = GroundTruth::build(&s, &TruthConfig::default()).unwrap_err().to_string();
        assert!(msg.contains("room 'right'") && msg.contains("polygon"), "{msg}");

        let mut s = two_rooms(true);
        s.floors[0].objects[0].center[0] = f32::NAN;
        let msg = GroundTruth::build(&s, &TruthConfig::default()).unwrap_err().to_string();
        assert!(msg.contains("object 'toilet'"), "{msg}");

        let cfg = TruthConfig {
            cell: 0.0,
            ..TruthConfig::default()
        };
        let msg = GroundTruth::build(&two_rooms(true), &cfg).unwrap_err().to_string();
        assert!(msg.contains("`cell`"), "{msg}");

        let mut s = two_rooms(true);
        s.floors[0].rooms[0].polygon[2] = [1.0e6, 1.0e6];
        let msg = GroundTruth::build(&s, &TruthConfig::default()).unwrap_err().to_string();
        assert!(msg.contains("cells"), "{msg}");
    }
}
