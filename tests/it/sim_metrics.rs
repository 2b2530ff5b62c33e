//! Metrics on hand-built trajectories with answers worked out by hand.

use pigeon::sim::metrics::{
    EpisodeMetrics, MetricsConfig, MetricsSummary, TrajectorySummary, path_length, soft_spl, spl, success,
};

fn close(a: f32, b: f32) -> bool {
    (a - b).abs() < 1e-5
}

fn score(stopped: bool, path: f32, d0: Option<f32>, dt: Option<f32>) -> EpisodeMetrics {
    let t = TrajectorySummary {
        stopped,
        path_length: path,
        steps: 10,
        collisions: 0,
        start_goal_distance: d0,
        final_distance: dt,
    };
    EpisodeMetrics::compute(&t, &MetricsConfig::default())
}

#[test]
fn straight_line_to_the_goal_is_perfect() {
    // 8 forward moves of 0.25 m straight into the goal region, 2 m away.
    let positions: Vec<[f32; 3]> = (0..=8).map(|i| [i as f32 * 0.25, 0.0, 0.0]).collect();
    let l = path_length(&positions);
    assert!(close(l, 2.0));
    let m = score(true, l, Some(2.0), Some(0.0));
    assert!(m.success);
    assert!(close(m.spl, 1.0) && close(m.soft_spl, 1.0));
    assert_eq!(m.distance_to_goal, Some(0.0));
}

#[test]
fn detour_halves_spl() {
    // Goal 2 m away, agent walks 4 m (out 1 m, back 1 m, then 2 m) and stops in the region.
    let mut positions = vec![[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0], [2.0, 0.0, 0.0]];
    let l = path_length(&positions);
    assert!(close(l, 4.0));
    let m = score(true, l, Some(2.0), Some(0.05));
    assert!(m.success);
    assert!(close(m.spl, 0.5));
    // progress 1 - 0.05/2 = 0.975, times efficiency 0.5
    assert!(close(m.soft_spl, 0.4875));
    positions.clear();
}

#[test]
fn stopping_short_fails_but_earns_soft_spl() {
    // d0 = 2, walked 1 m, stopped 1.5 m away: progress 0.25, efficiency 1.
    let m = score(true, 1.0, Some(2.0), Some(1.5));
    assert!(!m.success);
    assert_eq!(m.spl, 0.0);
    assert!(close(m.soft_spl, 0.25));
    assert_eq!(m.distance_to_goal, Some(1.5));
}

#[test]
fn reaching_the_goal_without_stop_is_not_success() {
    // Ran out of steps inside the region after a 3 m walk to a 2 m goal.
    let m = score(false, 3.0, Some(2.0), Some(0.0));
    assert!(!m.success);
    assert_eq!(m.spl, 0.0);
    assert!(close(m.soft_spl, 2.0 / 3.0));
}

#[test]
fn walking_away_gives_zero_soft_spl() {
    let m = score(true, 2.0, Some(2.0), Some(3.0));
    assert!(!m.success && m.spl == 0.0 && m.soft_spl == 0.0);
}

#[test]
fn success_distance_is_inclusive() {
    assert!(success(true, Some(0.1), 0.1));
    assert!(!success(true, Some(0.1001), 0.1));
    assert!(!success(false, Some(0.0), 0.1));
    let strict = MetricsConfig { success_distance: 0.5 };
    let t = TrajectorySummary {
        stopped: true,
        path_length: 1.0,
        steps: 5,
        collisions: 0,
        start_goal_distance: Some(1.0),
        final_distance: Some(0.4),
    };
    assert!(EpisodeMetrics::compute(&t, &strict).success);
}

#[test]
fn zero_length_episodes() {
    // Starting inside the goal region and stopping at once: 0/0 is taken as 1.
    assert!(close(spl(true, Some(0.0), 0.0), 1.0));
    assert!(close(soft_spl(Some(0.0), Some(0.0), 0.0), 1.0));
    // Starting inside, wandering off 1 m and stopping outside.
    assert_eq!(soft_spl(Some(0.0), Some(1.0), 1.0), 0.0);
    // Stopping at once 2 m away: failure, no progress.
    let m = score(true, 0.0, Some(2.0), Some(2.0));
    assert!(!m.success && m.spl == 0.0 && m.soft_spl == 0.0);
    assert_eq!(path_length(&[[1.0, 2.0, 3.0]]), 0.0);
    assert_eq!(path_length(&[]), 0.0);
}

#[test]
fn unreachable_goal_scores_zero_and_null_distance() {
    let m = score(true, 1.0, None, None);
    assert!(!m.success);
    assert_eq!((m.spl, m.soft_spl), (0.0, 0.0));
    assert_eq!(m.distance_to_goal, None);
    // Reachable start, agent ended somewhere cut off (e.g. fell down a stairwell).
    let m = score(true, 1.0, Some(2.0), None);
    assert!(!m.success && m.soft_spl == 0.0 && m.distance_to_goal.is_none());
    let json = serde_json::to_value(m).unwrap();
    assert!(json["distance_to_goal"].is_null());
}

#[test]
fn stairs_count_their_slope_in_path_length() {
    // Climbing 2 m over a 2 m run is 2*sqrt(2) m walked.
    let l = path_length(&[[0.0, 0.0, 0.0], [2.0, 0.0, 2.0]]);
    assert!(close(l, 8f32.sqrt()));
}

#[test]
fn summary_averages_and_leaves_unreachable_out_of_dtg() {
    let a = score(true, 2.0, Some(2.0), Some(0.0)); // success, spl 1
    let b = score(true, 1.0, Some(2.0), Some(1.5)); // fail, soft 0.25
    let c = score(true, 1.0, Some(2.0), None); // fail, unreachable end
    let s = MetricsSummary::of(&[a, b, c]);
    assert_eq!(s.episodes, 3);
    assert!(close(s.success_rate, 1.0 / 3.0));
    assert!(close(s.spl, 1.0 / 3.0));
    assert!(close(s.soft_spl, 1.25 / 3.0));
    assert_eq!(s.distance_to_goal, Some(0.75));
    assert_eq!(s.unreachable_final, 1);
    let empty = MetricsSummary::of(&[]);
    assert_eq!((empty.episodes, empty.distance_to_goal), (0, None));
}
