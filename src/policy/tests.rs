//! Policies against a table of ground truth.

use std::collections::HashMap;

use crate::agent::{CameraPose, Candidate, Choice, Confirm, Decision, ImageSource, PoiKind, Policy, Task};
use crate::reward::StairWay;
use crate::scene::{Category, Scene};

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
    /// The table knows no staircase: every stair object is a false one.
    fn stair_way(&self, _center: [f32; 3], _floor_z: f32) -> StairWay {
        StairWay::NotStair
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

/// The simulator's judge of a scene (what the oracle asks in a real run).
fn judge_of(scene: Scene) -> crate::sim::Judge {
    use std::sync::Arc;

    use crate::sim::render::SceneMesh;
    use crate::sim::{Env, EnvConfig};
    use crate::truth::{GroundTruth, TruthConfig};

    let truth = GroundTruth::build(&scene, &TruthConfig::default()).expect("ground truth");
    let mesh = SceneMesh::build(&scene);
    let env = Env::new(Arc::new(scene), Arc::new(truth), Arc::new(mesh), &EnvConfig::default()).expect("env");
    env.judge()
}

/// A stair_type decision about a stair object centred at `center`, asked
/// from the floor at `floor_z`.
fn stair_question(center: [f32; 3], floor_z: f32) -> Decision {
    let mut d = selection(1);
    d.task = Task::StairType;
    d.candidates[0].kind = PoiKind::Stair;
    d.candidates[0].point = [center[0], center[1]];
    d.candidates[0].floor_z = floor_z;
    d.object_center = Some(center);
    d.floor_z = floor_z;
    d
}

/// On each staircase of `scene`: seen from its lower floor (the middle of
/// the run, at the treads' height) it goes up, seen from its upper floor
/// (its top edge) it goes down; a detection in the middle of a room, far
/// from every stair, is none; so is a stair asked about from a floor it
/// does not join. The oracle, the collection policy and the labeller's
/// rule all say so.
fn check_stair_types(scene: Scene) {
    let stairs = scene.stairs.clone();
    let elevations: Vec<f32> = scene.floors.iter().map(|f| f.elevation).collect();
    assert!(!stairs.is_empty(), "{} has no stair", scene.id);
    let judge = judge_of(scene);
    let answer = |center: [f32; 3], floor_z: f32| {
        let d = stair_question(center, floor_z);
        let oracle = OraclePolicy::new(&judge, 1).decide(&d).choice;
        let epsilon = EpsilonPolicy::new(&judge, 2).decide(&d);
        assert_eq!(
            epsilon.choice, oracle,
            "epsilon answers a stair's type as the oracle does"
        );
        assert_eq!(epsilon.greedy, None);
        assert_eq!(Choice::Stair(rules::stair_type(&judge, &d)), oracle);
        oracle
    };
    for s in &stairs {
        let (lo, hi) = (elevations[s.lower_floor], elevations[s.upper_floor]);
        let middle = s.world(0.5 * s.run, 0.1);
        let up = [middle[0], middle[1], 0.5 * (lo + hi) + 0.1];
        assert_eq!(answer(up, lo), Choice::Stair(StairWay::Up), "{} from below", s.id);
        // the top edge, a little past it (fused points spill over the rim)
        let top = s.world(s.run + 0.2, -0.2);
        assert_eq!(
            answer([top[0], top[1], hi - 0.05], hi),
            Choice::Stair(StairWay::Down),
            "{} from above",
            s.id
        );
        // its side face, or its back seen from under its top end, lies
        // below the treads: still the stair up
        let side = s.world(0.5 * s.run, s.half_width() + 0.2);
        assert_eq!(
            answer([side[0], side[1], lo + 0.4], lo),
            Choice::Stair(StairWay::Up),
            "side"
        );
        let under = s.world(s.run, 0.0);
        assert_eq!(
            answer([under[0], under[1], lo + 1.0], lo),
            Choice::Stair(StairWay::Up),
            "back"
        );
        // the floors' estimates are off by a few centimetres: still the same floor
        assert_eq!(answer(up, lo + 0.08), Choice::Stair(StairWay::Up));
        // a false positive: 3 m to one side of the stair or the other (where
        // no other stair is), on its lower floor; and one far outside the house
        let mut fakes = 0;
        for side in [1.0f32, -1.0] {
            let beside = s.world(0.5 * s.run, side * (s.half_width() + 3.0));
            let clear = |o: &crate::scene::Stair| {
                let (t, u) = o.local(beside);
                let (tc, uc) = (t.clamp(0.0, o.run), u.clamp(-o.half_width(), o.half_width()));
                (t - tc).hypot(u - uc) > 1.0
            };
            if stairs.iter().all(clear) {
                let fake = [beside[0], beside[1], lo + 0.8];
                assert_eq!(
                    answer(fake, lo),
                    Choice::Stair(StairWay::NotStair),
                    "{} false positive",
                    s.id
                );
                fakes += 1;
            }
        }
        assert!(fakes >= 1, "{}: no clear spot beside the stair", s.id);
        assert_eq!(
            answer([middle[0] + 100.0, middle[1], lo + 0.5], lo),
            Choice::Stair(StairWay::NotStair)
        );
        // far above the treads (a detection on the upper floor's ceiling)
        assert_eq!(
            answer([middle[0], middle[1], hi + 2.0], lo),
            Choice::Stair(StairWay::NotStair)
        );
        // asked from a height no floor is at
        assert_eq!(answer(up, hi + 50.0), Choice::Stair(StairWay::NotStair));
    }
}

#[test]
fn policy_oracle_tells_a_stairs_type_in_the_two_floor_house() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/datasets/scenes/two-floor-house.json");
    let scene = crate::scene::native::load(std::path::Path::new(path)).expect("fixture");
    assert_eq!(scene.floors.len(), 2);
    check_stair_types(scene);
}

#[test]
fn policy_oracle_tells_a_stairs_type_in_procedural_houses() {
    use crate::scene::procedural::{ProceduralConfig, generate};
    for (seed, floors) in [(3, 2), (11, 2), (5, 3)] {
        let scene = generate(
            seed,
            &ProceduralConfig {
                floors: Some(floors),
                ..ProceduralConfig::default()
            },
        );
        assert_eq!(scene.floors.len(), floors as usize);
        check_stair_types(scene);
    }
}

#[test]
fn policy_random_answers_every_stair_type_and_a_table_without_stairs_says_none() {
    let d = stair_question([1.0, 0.0, 0.5], 0.0);
    let mut random = RandomPolicy::new(4);
    let mut seen: HashMap<String, usize> = HashMap::new();
    for _ in 0..900 {
        let Choice::Stair(w) = random.decide(&d).choice else {
            panic!("not a stair type")
        };
        *seen.entry(w.as_str().to_string()).or_insert(0) += 1;
    }
    for w in StairWay::ALL {
        let n = seen.get(w.as_str()).copied().unwrap_or(0);
        assert!((250..=350).contains(&n), "{w}: {n} of 900");
    }
    let t = table(Some(3.0), &[Some(1.0)]);
    assert_eq!(
        OraclePolicy::new(&t, 0).decide(&d).choice,
        Choice::Stair(StairWay::NotStair)
    );
    // a stair question without an object centre is about nothing
    let mut bare = d.clone();
    bare.object_center = None;
    assert_eq!(rules::stair_type(&t, &bare), StairWay::NotStair);
}
