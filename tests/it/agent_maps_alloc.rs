//! A warm floor map allocates nothing per depth update, and a warm planner
//! nothing per replan: a counting global allocator (per thread) proves it
//! at both depth resolutions the agent is benchmarked at.

use crate::counting_alloc::allocations;

use pigeon::agent::map::synthetic::{BoxWorld, TWO_ROOMS_TOUR, tour};
use pigeon::agent::{AgentConfig, Body, FloorMap, Intrinsics, PlanStep, Planner};

#[test]
fn agent_maps_warm_updates_and_replans_allocate_nothing() {
    let world = BoxWorld::two_rooms();
    let config = AgentConfig::default();
    let body = Body::default();
    let poses = tour(&TWO_ROOMS_TOUR, 100, &body);
    for (w, h) in [(160, 120), (640, 480)] {
        let k = Intrinsics::from_hfov(w, h, 79.0, 0.5, 5.0);
        let mut map = FloorMap::new(0.0, TWO_ROOMS_TOUR[0], &config);
        let mut depth = Vec::new();
        for pose in &poses {
            world.render_depth(&k, pose, &mut depth);
            map.integrate(&depth, &k, pose, &body, &config);
        }
        let mut counted = 0;
        let mut updates = 0;
        for pose in &poses {
            world.render_depth(&k, pose, &mut depth);
            let before = allocations();
            let u = map.integrate(&depth, &k, pose, &body, &config);
            counted += allocations() - before;
            updates += 1;
            assert!(u.newly_explored < 2000, "{w}x{h}: a revisit explores little");
        }
        assert_eq!(counted, 0, "{w}x{h}: {counted} allocations in {updates} warm updates");

        let mut planner = Planner::new();
        let (from, goal) = ([2.5, 3.5], [8.5, 4.0]);
        assert!(matches!(
            planner.next(&map, from, 0.0, goal, 0.35),
            PlanStep::Command(_)
        ));
        let before = allocations();
        for _ in 0..10 {
            planner.reset();
            assert!(matches!(
                planner.next(&map, from, 0.0, goal, 0.35),
                PlanStep::Command(_)
            ));
            assert!(planner.path_length_to(&map, from, goal).is_some());
        }
        let n = allocations() - before;
        assert_eq!(n, 0, "{w}x{h}: {n} allocations in 10 warm replans");
    }
}
