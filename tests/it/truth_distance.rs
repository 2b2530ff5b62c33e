//! Geodesic distance accuracy: open space against Euclid, around a wall end
//! against the analytic taut-string length, across a staircase.

use crate::truth_fixtures;

use pigeon::scene::Category;
use pigeon::truth::{GroundTruth, TruthConfig};
use truth_fixtures::*;

fn gt(scene: &pigeon::scene::Scene) -> GroundTruth {
    GroundTruth::build(scene, &TruthConfig::default()).expect("ground truth builds")
}

fn rel_err(got: f32, want: f32) -> f32 {
    (got - want).abs() / want
}

/// Named `truth` so `cargo test truth` selects these tests.
mod truth {
    use super::*;

    #[test]
    fn open_room_matches_euclid_within_three_percent_in_every_direction() {
        let goal = [10.0, 10.0];
        let g = gt(&open_room(20.0, 20.0, goal));
        // goal region: cells within 1 m of the 0.1 m plant footprint
        let reach = 1.0 + 0.05;
        let mut signed = Vec::new();
        for k in 0..72 {
            let a = (k as f32) * std::f32::consts::PI / 36.0;
            for r in [3.0f32, 6.0, 8.5] {
                let p = [goal[0] + r * a.cos(), goal[1] + r * a.sin()];
                let d = g.distance_to(Category::Plant, 0, p).expect("reachable");
                let want = r - reach;
                assert!(rel_err(d, want) < 0.03, "angle {a:.2} r {r}: {d} vs {want}");
                signed.push((d - want) / want);
            }
        }
        // Chamfer errors come in both signs around the circle and cancel out;
        // a metric scaled wrong by more than half a percent does not, even
        // while every single point stays inside the 3 % above (the worst are
        // about -2.7 % and +2.2 %).
        let bias = signed.iter().sum::<f32>() / signed.len() as f32;
        assert!(
            bias.abs() < 0.005,
            "mean relative error {bias} over {} points",
            signed.len()
        );
    }

    #[test]
    fn point_to_point_geodesic_matches_euclid() {
        let g = gt(&open_room(20.0, 20.0, [10.0, 10.0]));
        let pairs: [([f32; 2], [f32; 2]); 3] = [
            ([2.0, 2.0], [18.0, 18.0]),
            ([1.0, 5.0], [19.0, 11.0]),
            ([3.0, 17.0], [15.0, 2.0]),
        ];
        for (a, b) in pairs {
            let want = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
            let d = g.geodesic((0, a), (0, b)).expect("connected");
            assert!(rel_err(d, want) < 0.03, "{a:?} -> {b:?}: {d} vs {want}");
            let back = g.geodesic((0, b), (0, a)).unwrap();
            assert!((back - d).abs() < 0.05);
        }
    }

    /// Length of the shortest path from `p` to `q`, both below the end `c` of a
    /// capsule-shaped obstacle (radius `r`) that runs down from `c`: the path
    /// wraps the end disc over the top, the long way round the centre.
    fn around_disc(p: [f32; 2], q: [f32; 2], c: [f32; 2], r: f32) -> f32 {
        let v = |a: [f32; 2]| [a[0] - c[0], a[1] - c[1]];
        let (vp, vq) = (v(p), v(q));
        let dp = (vp[0] * vp[0] + vp[1] * vp[1]).sqrt();
        let dq = (vq[0] * vq[0] + vq[1] * vq[1]).sqrt();
        let theta = ((vp[0] * vq[0] + vp[1] * vq[1]) / (dp * dq)).clamp(-1.0, 1.0).acos();
        let theta = 2.0 * std::f32::consts::PI - theta;
        (dp * dp - r * r).sqrt() + (dq * dq - r * r).sqrt() + r * (theta - (r / dp).acos() - (r / dq).acos())
    }

    #[test]
    fn around_a_wall_end_matches_the_analytic_length() {
        // The wall (5,0)-(5,6), 0.1 thick, eroded by the agent radius, is a
        // capsule of radius 0.05 + 0.18 around its centre line: the path from one
        // side to the other wraps the disc at its end (5, 6).
        let p = [3.0, 3.0];
        let q = [7.0, 2.0];
        let g = gt(&wall_corner([9.0, 9.0]));
        let d = g.geodesic((0, p), (0, q)).expect("connected around the wall");
        let want = around_disc(p, q, [5.0, 6.0], 0.23);
        assert!(rel_err(d, want) < 0.03, "{d} vs analytic {want}");
        // and clearly longer than the straight line through the wall
        assert!(d > 4.2 * 1.5);
    }

    #[test]
    fn distance_field_to_a_goal_behind_the_wall() {
        let goal = [7.0, 2.0];
        let g = gt(&wall_corner(goal));
        let p = [3.0, 3.0];
        let d = g.distance_to(Category::Plant, 0, p).expect("reachable");
        // The path wraps the wall end and then runs straight at the plant; it
        // stops where the goal region starts, 1 m from the 0.1 m footprint
        // (1.05 m from its centre), like the open room's.
        let want = around_disc(p, goal, [5.0, 6.0], 0.23) - (1.0 + 0.05);
        assert!(rel_err(d, want) < 0.03, "{d} vs analytic {want}");
        // A field that leaked through the wall would give about 3.1 m.
        let through = ((goal[0] - p[0]).powi(2) + (goal[1] - p[1]).powi(2)).sqrt() - 1.05;
        assert!(d > through + 3.0, "{d} vs {through} straight through the wall");
    }

    #[test]
    fn across_a_staircase_counts_the_slope() {
        let s = two_floors();
        let g = gt(&s);
        assert!(g.stair_linked(0));
        let start = [1.0, 3.0];
        let d = g
            .distance_to(Category::Bed, 0, start)
            .expect("bed reachable from downstairs");
        // 1 m to the stair, 3 m run with 2.5 m rise on the slope, then 1.5 m to
        // the goal region's edge (1 m before the bed's footprint at x = 7.5)
        let want = 1.0 + (3.0f32 * 3.0 + 2.5 * 2.5).sqrt() + 1.5;
        assert!(rel_err(d, want) < 0.03, "{d} vs {want}");
        assert_eq!(g.nearest_goal_floor(Category::Bed, 0, start), Some(1));
        let field = g.distance_field(Category::Bed);
        assert!(field.goal_on_floor(1) && !field.goal_on_floor(0));
        // the same through the point-to-point query, ending on the landing
        let top = g.geodesic((0, start), (1, [6.0, 3.0])).expect("connected");
        let want_top = 1.0 + (3.0f32 * 3.0 + 2.5 * 2.5).sqrt() + 1.0;
        assert!(rel_err(top, want_top) < 0.03, "{top} vs {want_top}");
        // and back down
        let down = g.geodesic((1, [6.0, 3.0]), (0, start)).expect("connected");
        assert!((down - top).abs() < 0.1);
    }

    #[test]
    fn a_turned_staircase_gives_the_same_distance() {
        // the same two-floor house turned by 30 and 117 degrees: the grid is
        // not aligned with the stair any more, the answer must not change
        let start = [1.0f32, 3.0];
        let want = 1.0 + (3.0f32 * 3.0 + 2.5 * 2.5).sqrt() + 1.5;
        for deg in [30.0f32, 117.0] {
            let a = deg.to_radians();
            let s = rotated(two_floors(), a);
            let g = gt(&s);
            assert!(g.stair_linked(0), "{deg} degrees");
            assert!(pigeon::truth::check_scene(&s, &g).is_ok(), "{deg} degrees");
            let p = [
                start[0] * a.cos() - start[1] * a.sin(),
                start[0] * a.sin() + start[1] * a.cos(),
            ];
            let d = g.distance_to(Category::Bed, 0, p).expect("bed reachable");
            assert!(rel_err(d, want) < 0.03, "{deg} degrees: {d} vs {want}");
            assert_eq!(g.nearest_goal_floor(Category::Bed, 0, p), Some(1));
        }
    }

    #[test]
    fn unreachable_is_none_never_a_number() {
        let g = gt(&two_rooms(false));
        assert_eq!(g.distance_to(Category::Toilet, 0, [2.0, 2.0]), None);
        assert_eq!(g.geodesic((0, [2.0, 2.0]), (0, [8.0, 2.0])), None);
        assert!(g.distance_to(Category::Toilet, 0, [8.0, 2.0]).is_some());
        // absent category: None everywhere
        assert_eq!(g.distance_to(Category::Bed, 0, [8.0, 2.0]), None);
        // off the navigable area (inside the wall)
        assert_eq!(g.distance_to(Category::Toilet, 0, [5.0, 2.0]), None);
    }

    #[test]
    fn a_door_joins_two_rooms() {
        let g = gt(&two_rooms(true));
        let d = g
            .distance_to(Category::Toilet, 0, [2.0, 2.0])
            .expect("through the door");
        // (2,2) -> door centre (5, 1.95) -> goal edge near x = 8.25 - 1.0
        assert!(d > 4.0 && d < 6.5, "{d}");
    }

    #[test]
    fn fields_are_cached_and_shared() {
        fn shareable<T: Send + Sync>(_: &T) {}
        let g = gt(&two_rooms(true));
        shareable(&g);
        // concurrent first requests compute each field once
        let fields: Vec<_> = std::thread::scope(|s| {
            let hs: Vec<_> = (0..4).map(|_| s.spawn(|| g.distance_field(Category::Toilet))).collect();
            hs.into_iter().map(|h| h.join().unwrap()).collect()
        });
        assert!(fields.windows(2).all(|w| std::sync::Arc::ptr_eq(&w[0], &w[1])));
        let a = g.distance_field(Category::Toilet);
        let b = g.distance_field(Category::Toilet);
        assert!(std::sync::Arc::ptr_eq(&a, &b));
    }
}
