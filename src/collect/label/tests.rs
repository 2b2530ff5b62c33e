//! The labeller against a table of ground truth.

use std::collections::HashMap;

use crate::agent::{CameraPose, Candidate, Choice, Confirm, Decision, ImageSource, PoiKind, Reply, Task};
use crate::policy::Verifier;
use crate::reward::StairWay;
use crate::reward::answer::{Target, parse_answer};
use crate::scene::Category;

use super::{DropReason, LabelRules, label};

/// Distances keyed by a candidate's x coordinate; the agent stands at x = 0.
struct Table {
    distances: HashMap<i32, Option<f32>>,
    on_floor: bool,
    pixels: u32,
}

/// The table's one staircase: its centre line runs along y = 5 from x = 2
/// (floor 0, z = 0) to x = 6 (floor 1, z = 3).
fn table_stair_way(center: [f32; 3], floor_z: f32) -> StairWay {
    let on_stair = (2.0..=6.0).contains(&center[0]) && (center[1] - 5.0).abs() < 0.5;
    match (on_stair, floor_z) {
        (false, _) => StairWay::NotStair,
        (true, z) if z.abs() < 0.5 => StairWay::Up,
        (true, z) if (z - 3.0).abs() < 0.5 => StairWay::Down,
        _ => StairWay::NotStair,
    }
}

impl Verifier for Table {
    fn distance(&self, point: [f32; 2], _floor_z: f32) -> Option<f32> {
        self.distances.get(&(point[0] as i32)).copied().flatten()
    }
    fn goal_reachable_on_floor(&self, _point: [f32; 2], _floor_z: f32) -> bool {
        self.on_floor
    }
    fn goal_pixels(&self, pose: &CameraPose) -> u32 {
        // the second view sees the goal best
        if pose.yaw > 0.5 { self.pixels } else { self.pixels / 2 }
    }
    fn image_pixels(&self) -> u32 {
        10_000
    }
    fn floor_of(&self, floor_z: f32) -> Option<usize> {
        (floor_z.abs() < 0.5).then_some(0)
    }
    fn stair_way(&self, center: [f32; 3], floor_z: f32) -> StairWay {
        table_stair_way(center, floor_z)
    }
}

fn table(agent: Option<f32>, candidates: &[Option<f32>]) -> Table {
    let mut distances: HashMap<i32, Option<f32>> = HashMap::from([(0, agent)]);
    for (i, d) in candidates.iter().enumerate() {
        distances.insert(i as i32 + 1, *d);
    }
    Table {
        distances,
        on_floor: true,
        pixels: 0,
    }
}

fn view(step: u32, yaw: f32) -> ImageSource {
    ImageSource::View {
        step,
        pose: CameraPose {
            position: [0.0, 0.0, 0.88],
            yaw,
            pitch: 0.0,
        },
    }
}

fn decision(task: Task, n: usize) -> Decision {
    Decision {
        task,
        goal: Category::Bed,
        step: 7,
        images: Vec::new(),
        sources: vec![view(2, 0.0), view(5, 1.0)],
        prompt: String::new(),
        candidates: (1..=n as u32)
            .map(|m| Candidate {
                marker: m,
                kind: PoiKind::Frontier,
                point: [m as f32, 0.5],
                floor_z: 0.0,
                stair_direction: 0,
            })
            .collect(),
        object_center: None,
        floor_z: 0.0,
        agent_point: [0.0, 0.0],
    }
}

const KEEP_ALL: LabelRules = LabelRules {
    drop_ambiguous_confirmations: false,
    drop_uniform_selections: false,
};
const STRICT: LabelRules = LabelRules {
    drop_ambiguous_confirmations: true,
    drop_uniform_selections: true,
};

fn reply(choice: Choice) -> Reply {
    Reply::of(choice)
}

#[test]
fn a_selection_carries_each_candidates_distance_in_order() {
    let t = table(Some(4.0), &[Some(3.0), None, Some(1.5)]);
    let d = decision(Task::FrontierSelect, 3);
    let got = label(&d, &reply(Choice::Select(2)), &t, STRICT).expect("kept");
    let Target::FrontierSelect(s) = &got.answer.target else {
        panic!("not a frontier selection: {:?}", got.answer)
    };
    assert_eq!(s.candidates, vec![1, 2, 3]);
    assert_eq!(s.distances, vec![Some(3.0), None, Some(1.5)]);
    // what the writer stores parses back to the same target
    assert_eq!(parse_answer(&got.answer.to_json()).expect("parses"), got.answer);
    assert_eq!(got.answer.goal.as_deref(), Some("bed"));
    let m = &got.meta;
    assert_eq!(m["d_goal"], 4.0);
    assert_eq!(m["chosen"], 2);
    assert_eq!(m["candidates"][2]["x"], 3.0);
    assert_eq!(m["candidates"][2]["floor"], 0);
    assert_eq!(m["candidates"][1]["distance"], serde_json::Value::Null);
    assert_eq!(m["views"][1]["step"], 5);
}

#[test]
fn uniform_selections_are_dropped_only_when_asked() {
    for distances in [vec![None, None], vec![Some(2.0)], vec![Some(2.0), Some(2.005)]] {
        let t = table(Some(3.0), &distances);
        let d = decision(Task::FrontierSelect, distances.len());
        assert_eq!(
            label(&d, &reply(Choice::Select(1)), &t, STRICT),
            Err(DropReason::UniformSelection),
            "{distances:?}"
        );
        assert!(label(&d, &reply(Choice::Select(1)), &t, KEEP_ALL).is_ok());
    }
    // one reachable and one not differ: kept
    let t = table(Some(3.0), &[Some(2.0), None]);
    assert!(label(&decision(Task::StairSelect, 2), &reply(Choice::Select(1)), &t, STRICT).is_ok());
}

#[test]
fn a_selection_without_candidates_is_not_written() {
    let t = table(Some(3.0), &[]);
    let d = decision(Task::FrontierSelect, 0);
    assert_eq!(
        label(&d, &reply(Choice::Select(0)), &t, KEEP_ALL),
        Err(DropReason::NoCandidates)
    );
}

#[test]
fn a_confirmation_counts_the_best_view_and_drops_the_ambiguous_band() {
    // 1 % of 10,000 pixels is present, 0.05 % (5 pixels) absent
    let mut t = table(Some(1.0), &[]);
    let d = decision(Task::ObjectConfirm, 1);
    t.pixels = 300;
    let got = label(&d, &reply(Choice::Confirm(Confirm::True)), &t, STRICT).expect("kept");
    let Target::ObjectConfirm(c) = &got.answer.target else {
        panic!("not a confirmation")
    };
    assert_eq!((c.pixel_count, c.image_pixels), (300, 10_000));
    assert_eq!(got.meta["chosen"], "true");
    t.pixels = 40; // 0.4 %: between the thresholds
    assert_eq!(
        label(&d, &reply(Choice::Confirm(Confirm::True)), &t, STRICT),
        Err(DropReason::AmbiguousConfirmation)
    );
    assert!(label(&d, &reply(Choice::Confirm(Confirm::True)), &t, KEEP_ALL).is_ok());
    t.pixels = 0;
    assert!(label(&d, &reply(Choice::Confirm(Confirm::False)), &t, STRICT).is_ok());
}

#[test]
fn floor_switch_and_ban_follow_the_rules() {
    let mut t = table(Some(6.0), &[Some(5.0), Some(1.0)]);
    t.on_floor = false;
    let got = label(&decision(Task::FloorSwitch, 0), &reply(Choice::YesNo(true)), &t, STRICT).expect("kept");
    assert_eq!(got.answer.target, Target::FloorSwitch { should_switch: true });
    // under review 5 m, best other 1 m: worse by more than 1 m, ban
    let got = label(
        &decision(Task::StagnationBan, 2),
        &reply(Choice::YesNo(false)),
        &t,
        STRICT,
    )
    .expect("kept");
    assert_eq!(got.answer.target, Target::StagnationBan { should_ban: true });
    assert_eq!(got.meta["chosen"], false);
}

#[test]
fn a_stair_type_is_labelled_from_ground_truth_not_from_the_reply() {
    let t = table(Some(6.0), &[]);
    let mut d = decision(Task::StairType, 1);
    d.candidates[0].kind = PoiKind::Stair;
    let cases = [
        // seen from floor 0 (z = 0) halfway up the run
        (Some([4.0, 5.1, 1.4]), 0.0, StairWay::Up),
        // seen from floor 1 (z = 3) at its top edge
        (Some([5.8, 4.9, 3.0]), 3.0, StairWay::Down),
        // a detection on a wall far from the stair: a false positive
        (Some([9.0, 1.0, 0.8]), 0.0, StairWay::NotStair),
        // no object to ask about at all
        (None, 0.0, StairWay::NotStair),
    ];
    for (center, floor_z, want) in cases {
        d.object_center = center;
        d.floor_z = floor_z;
        // the reply (what the policy said) never changes the target
        for said in StairWay::ALL {
            let got = label(&d, &reply(Choice::Stair(said)), &t, STRICT).expect("never dropped");
            assert_eq!(got.answer.target, Target::StairType { stair: want }, "{center:?}");
            assert_eq!(got.meta["chosen"], said.as_str());
            assert_eq!(parse_answer(&got.answer.to_json()).expect("parses"), got.answer);
        }
    }
    let got = label(&d, &reply(Choice::Stair(StairWay::Up)), &t, KEEP_ALL).expect("kept");
    assert!(
        got.answer
            .to_json()
            .contains(r#""task":"stair_type","goal":"bed","stair":"none""#)
    );
    assert_eq!(got.meta["candidates"][0]["kind"], "stair");
}
