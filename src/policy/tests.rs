//! Policies against a table of ground truth.

use std::collections::HashMap;

use crate::agent::{CameraPose, Candidate, Choice, Confirm, Decision, ImageSource, PoiKind, Policy, Task};
use crate::scene::Category;

use super::epsilon::greedy_probability;
use super::*;

/// Distances keyed by the candidate's x coordinate; the agent stands at x = 0.
struct Table {
    distances: HashMap<i32, Option<f32>>,
    goal_on_floor: bool,
    pixels: u32,
}

impl Verifier for Table {
    fn distance(&self, point: [f32; 2], _floor_z: f32) -> Option<f32> {
        self.distances.get(&(point[0] as i32)).copied().flatten()
    }
    fn goal_reachable_on_floor(&self, _point: [f32; 2], _floor_z: f32) -> bool {
        self.goal_on_floor
    }
    fn goal_pixels(&self, _pose: &CameraPose) -> u32 {
        self.pixels
    }
    fn image_pixels(&self) -> u32 {
        10_000
    }
}

fn table(agent: Option<f32>, candidates: &[Option<f32>]) -> Table {
    let mut distances: HashMap<i32, Option<f32>> = HashMap::new();
    distances.insert(0, agent);
    for (i, d) in candidates.iter().enumerate() {
        distances.insert(i as i32 + 1, *d);
    }
    Table {
        distances,
        goal_on_floor: true,
        pixels: 0,
    }
}

fn selection(n: usize) -> Decision {
    let candidates = (1..=n as u32)
        .map(|m| Candidate {
            marker: m,
            kind: PoiKind::Frontier,
            point: [m as f32, 0.0],
            floor_z: 0.0,
            stair_direction: 0,
        })
        .collect();
    Decision {
        task: Task::FrontierSelect,
        goal: Category::Bed,
        step: 12,
        images: Vec::new(),
        sources: vec![ImageSource::View {
            step: 3,
            pose: CameraPose {
                position: [0.0; 3],
                yaw: 0.0,
                pitch: 0.0,
            },
        }],
        prompt: String::new(),
        candidates,
        object_center: None,
        floor_z: 0.0,
        agent_point: [0.0, 0.0],
    }
}

fn picks(policy: &mut dyn Policy, decision: &Decision, rounds: usize) -> HashMap<u32, usize> {
    let mut counts = HashMap::new();
    for _ in 0..rounds {
        let Choice::Select(m) = policy.decide(decision).choice else {
            panic!("not a selection")
        };
        *counts.entry(m).or_insert(0) += 1;
    }
    counts
}

#[test]
fn policy_oracle_takes_the_nearest_candidate_and_splits_ties() {
    let d = selection(4);
    let t = table(Some(8.0), &[Some(5.0), Some(2.0), None, Some(2.0)]);
    let counts = picks(&mut OraclePolicy::new(&t, 7), &d, 400);
    assert_eq!(
        counts.keys().copied().collect::<std::collections::BTreeSet<_>>(),
        [2, 4].into()
    );
    assert!(counts[&2] > 140 && counts[&4] > 140, "{counts:?}");
}

#[test]
fn policy_oracle_answers_zero_when_nothing_is_reachable() {
    let t = table(Some(3.0), &[None, None]);
    assert_eq!(OraclePolicy::new(&t, 1).decide(&selection(2)).choice, Choice::Select(0));
}

#[test]
fn policy_greedy_probability_follows_the_distance() {
    assert_eq!(greedy_probability(Some(1.0)), 0.6);
    assert_eq!(greedy_probability(Some(5.0)), 0.6);
    assert!((greedy_probability(Some(10.0)) - 0.3).abs() < 1e-6);
    assert_eq!(greedy_probability(None), 0.0);
}

#[test]
fn policy_epsilon_is_greedy_with_p_and_uniform_over_the_others() {
    // d_goal 10 m: p = 0.3; the best is marker 3 of 4.
    let d = selection(4);
    let t = table(Some(10.0), &[Some(6.0), Some(9.0), Some(1.0), Some(7.0)]);
    let mut policy = EpsilonPolicy::new(&t, 42);
    let rounds = 6000;
    let mut greedy = 0;
    let mut counts: HashMap<u32, usize> = HashMap::new();
    for _ in 0..rounds {
        let r = policy.decide(&d);
        assert_eq!(r.greedy_probability, Some(0.3));
        let Choice::Select(m) = r.choice else { panic!() };
        assert_eq!(r.greedy, Some(m == 3));
        greedy += usize::from(m == 3);
        *counts.entry(m).or_insert(0) += 1;
    }
    let share = greedy as f64 / rounds as f64;
    assert!((share - 0.3).abs() < 0.03, "greedy share {share}");
    // each of the three others gets (1 - p) / 3 = 0.233
    for m in [1, 2, 4] {
        let s = counts[&m] as f64 / rounds as f64;
        assert!((s - 0.7 / 3.0).abs() < 0.03, "marker {m}: {s}");
    }
}

#[test]
fn policy_epsilon_takes_a_lone_candidate_and_replays_for_a_seed() {
    let t = table(Some(20.0), &[Some(4.0)]);
    let r = EpsilonPolicy::new(&t, 3).decide(&selection(1));
    assert_eq!((r.choice, r.greedy), (Choice::Select(1), Some(true)));
    let t = table(Some(20.0), &[Some(4.0), Some(3.0), Some(9.0)]);
    let a: Vec<_> = (0..50)
        .map({
            let mut p = EpsilonPolicy::new(&t, 99);
            move |_| p.decide(&selection(3)).choice
        })
        .collect();
    let b: Vec<_> = (0..50)
        .map({
            let mut p = EpsilonPolicy::new(&t, 99);
            move |_| p.decide(&selection(3)).choice
        })
        .collect();
    assert_eq!(a, b);
}

#[test]
fn policy_oracle_confirms_by_the_rewards_thresholds() {
    let mut d = selection(1);
    d.task = Task::ObjectConfirm;
    for (pixels, want) in [
        (150, Confirm::True),
        (100, Confirm::True),
        (5, Confirm::False),
        (30, Confirm::Unconfirmed),
    ] {
        let t = Table {
            pixels,
            ..table(Some(1.0), &[Some(1.0)])
        };
        assert_eq!(
            OraclePolicy::new(&t, 0).decide(&d).choice,
            Choice::Confirm(want),
            "{pixels} px"
        );
    }
}

#[test]
fn policy_oracle_bans_an_unreachable_or_much_worse_poi() {
    let mut d = selection(3);
    d.task = Task::StagnationBan;
    let cases = [
        (vec![None, Some(3.0), Some(4.0)], true),
        (vec![Some(4.5), Some(3.0), Some(9.0)], true),
        (vec![Some(3.9), Some(3.0), Some(9.0)], false),
        (vec![Some(3.0)], false),
    ];
    for (distances, want) in cases {
        let mut d = d.clone();
        d.candidates.truncate(distances.len());
        let t = table(Some(5.0), &distances);
        assert_eq!(
            OraclePolicy::new(&t, 0).decide(&d).choice,
            Choice::YesNo(want),
            "{distances:?}"
        );
    }
}

#[test]
fn policy_oracle_switches_floor_only_without_a_goal_here() {
    let mut d = selection(0);
    d.task = Task::FloorSwitch;
    for (here, want) in [(true, false), (false, true)] {
        let t = Table {
            goal_on_floor: here,
            ..table(Some(5.0), &[])
        };
        assert_eq!(OraclePolicy::new(&t, 0).decide(&d).choice, Choice::YesNo(want));
    }
}

#[test]
fn policy_greedy_means_exactly_the_minimum_distance() {
    // 5.005 m is within a centimetre of 5.0 m but is not the minimum.
    let near_tie = [Some(5.0f32), Some(5.005), None, Some(9.0)];
    assert_eq!(rules::nearest_indices(&near_tie), vec![0]);
    assert!(rules::is_greedy(&near_tie, 0));
    assert!(!rules::is_greedy(&near_tie, 1));
    assert!(!rules::is_greedy(&near_tie, 2), "unreachable is never greedy");
    assert_eq!(rules::nearest_indices(&[Some(2.5f32), Some(2.5)]), vec![0, 1]);
    assert!(rules::nearest_indices::<f32>(&[None, None]).is_empty());
    // The labels carry the same distances widened to f64: the same answer.
    let widened: Vec<Option<f64>> = near_tie.iter().map(|d| d.map(f64::from)).collect();
    for i in 0..near_tie.len() {
        assert_eq!(rules::is_greedy(&widened, i), rules::is_greedy(&near_tie, i), "{i}");
    }

    // The policy marks only picks at the exact minimum as greedy; the
    // near-tie is a non-greedy pick like any other.
    let d = selection(4);
    let t = table(Some(4.0), &near_tie);
    let mut policy = EpsilonPolicy::new(&t, 5);
    let mut seen = HashMap::new();
    for _ in 0..2000 {
        let r = policy.decide(&d);
        let Choice::Select(m) = r.choice else { panic!() };
        assert_eq!(r.greedy, Some(m == 1), "marker {m}");
        *seen.entry(m).or_insert(0) += 1;
    }
    assert!(seen[&1] > 1000 && seen[&2] > 100, "{seen:?}");
    // The oracle takes the exact minimum, never the near-tie.
    let counts = picks(&mut OraclePolicy::new(&t, 7), &d, 200);
    assert_eq!(counts.keys().copied().collect::<Vec<_>>(), vec![1]);
}
