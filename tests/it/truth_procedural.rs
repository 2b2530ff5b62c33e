//! Ground truth on procedural houses: they build, pass the checks, and their
//! HM3D goal categories are reachable from every room.

use pigeon::scene::HM3D_GOALS;
use pigeon::scene::procedural::{ProceduralConfig, generate};
use pigeon::truth::{GroundTruth, TruthConfig, check_scene};

/// Named `truth` so `cargo test truth` selects these tests.
mod truth {
    use super::*;

    #[test]
    fn procedural_houses_pass_the_ground_truth_checks() {
        let cfg = ProceduralConfig::default();
        let mut failures = Vec::new();
        for seed in 0..40u64 {
            let scene = generate(seed, &cfg);
            let gt = GroundTruth::build(&scene, &TruthConfig::default()).expect("builds");
            let report = check_scene(&scene, &gt);
            if !report.is_ok() {
                failures.push(format!("seed {seed}: {report}"));
            }
        }
        assert!(failures.is_empty(), "{}", failures.join("\n"));
    }

    #[test]
    fn every_hm3d_goal_is_reachable_in_a_two_floor_house() {
        let cfg = ProceduralConfig {
            floors: Some(2),
            ..ProceduralConfig::default()
        };
        let scene = generate(7, &cfg);
        let gt = GroundTruth::build(&scene, &TruthConfig::default()).unwrap();
        assert_eq!(gt.floor_count(), 2);
        assert!(check_scene(&scene, &gt).is_ok());
        // start on a floor-0 cell from which the chairs downstairs can be
        // reached (small pockets behind furniture are cut off from everything)
        let chairs = gt.distance_field(pigeon::scene::Category::Chair);
        let start = (0..gt.geometry().len())
            .find(|&i| chairs.cell(0, i).is_some_and(|d| d > 2.0))
            .expect("walkable");
        let p = gt.geometry().center_of_index(start);
        for c in HM3D_GOALS {
            let field = gt.distance_field(c);
            if field.has_goals() {
                let d = gt.distance_to(c, 0, p);
                assert!(d.is_some_and(|d| d.is_finite() && d >= 0.0), "{c}: {d:?}");
                let f = gt.nearest_goal_floor(c, 0, p).unwrap();
                assert!(field.goal_on_floor(f));
            }
        }
    }
}
