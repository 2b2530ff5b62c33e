//! A tiny SYNTHETIC corpus for checking trainer loaders and the writer:
//! hand-made rows with real images and real answer documents, but not
//! collected by the agent (the views are drawn patterns, the distances
//! invented). `pigeon dataset example` writes it; tests use it.
//!
//! 40 rows: 4 scenes x 2 episodes x 5 tasks ([`EXAMPLE_TASKS`]); scene 3 is
//! the validation split. Views number 1 to 3 per row so multi-image handling
//! is exercised.

use std::path::Path;
use std::time::Instant;

use image::{Rgb, RgbImage};

use super::error::DatasetError;
use super::layout::Layout;
use super::manifest::Manifest;
use super::recipe::Recipe;
use super::sample::{IMAGE_TAG, Sample, Split, sample_id};
use super::shards::{CorpusOutput, CorpusWriter};
use crate::reward::answer::{Answer, Confirmation, Selection, StairWay, Target, Task};

/// Rows per shard of the example corpus (small, so there are several shards).
pub const EXAMPLE_ROWS_PER_SHARD: usize = 12;

/// Rows per row group of the example corpus.
pub const EXAMPLE_ROW_GROUP_ROWS: usize = 5;

const SCENES: u32 = 4;
const EPISODES_PER_SCENE: u32 = 2;
const VIEW_W: u32 = 96;
const VIEW_H: u32 = 72;
const GOALS: [&str; 4] = ["chair", "bed", "plant", "tv_monitor"];

/// The tasks the example's rows cycle through: every task but `stair_type`,
/// whose rows (one view, a one-word answer) a loader reads exactly like
/// `object_confirm`'s; leaving it out keeps the corpus at its documented
/// 40 rows.
pub const EXAMPLE_TASKS: [Task; 5] = [
    Task::FrontierSelect,
    Task::StairSelect,
    Task::ObjectConfirm,
    Task::FloorSwitch,
    Task::StagnationBan,
];

/// The recipe recorded in the example manifest: labelled synthetic; its
/// scenes name the procedural seeds the rows pretend to come from.
pub fn example_recipe(layout: Layout) -> Recipe {
    let text = format!(
        r#"
name = "synthetic-example"
description = "SYNTHETIC rows for checking trainer loaders; not collected by the agent"
seed = 0
scenes = ["procedural:0..{SCENES}"]
val_fraction = 0.25
layout = "{layout}"
rows_per_shard = {EXAMPLE_ROWS_PER_SHARD}
row_group_rows = {EXAMPLE_ROW_GROUP_ROWS}
[episodes]
train = {train}
val = {EPISODES_PER_SCENE}
[images]
width = {VIEW_W}
height = {VIEW_H}
"#,
        train = (SCENES - 1) * EPISODES_PER_SCENE,
    );
    Recipe::parse(&text, "synthetic-example").expect("the example recipe is valid")
}

/// The example rows, in writing order.
pub fn example_samples() -> Vec<Sample> {
    let mut out = Vec::new();
    for scene in 0..SCENES {
        let scene_id = format!("synthetic-{scene}");
        let split = if scene == SCENES - 1 { Split::Val } else { Split::Train };
        for ep in 0..EPISODES_PER_SCENE {
            let episode_id = format!("{scene_id}_{ep}");
            let goal = GOALS[((scene + ep) as usize) % GOALS.len()];
            for (k, task) in EXAMPLE_TASKS.into_iter().enumerate() {
                let step = 4 * k as u32 + ep;
                let seed = scene * 100 + ep * 10 + k as u32;
                out.push(example_sample(&scene_id, &episode_id, goal, step, task, seed, split));
            }
        }
    }
    out
}

fn example_sample(
    scene_id: &str,
    episode_id: &str,
    goal: &str,
    step: u32,
    task: Task,
    seed: u32,
    split: Split,
) -> Sample {
    let views = 1 + (seed % 3) as usize;
    let selection = |n: u32| {
        let candidates: Vec<u32> = (1..=n).collect();
        let distances = candidates
            .iter()
            .map(|&c| {
                if c == n && seed.is_multiple_of(2) {
                    None
                } else {
                    Some(1.5 * f64::from(c) + f64::from(seed % 5))
                }
            })
            .collect();
        Selection { candidates, distances }
    };
    let (target, question) = match task {
        Task::FrontierSelect => (
            Target::FrontierSelect(selection(3 + seed % 3)),
            format!("Which numbered marker leads to the {goal} soonest? Answer the marker number, or 0 if unsure."),
        ),
        Task::StairSelect => (
            Target::StairSelect(selection(2)),
            format!("Which stair marker leads to the {goal}? Answer the marker number, or 0 if unsure."),
        ),
        Task::ObjectConfirm => (
            Target::ObjectConfirm(Confirmation::new(
                if seed.is_multiple_of(2) { 900 } else { 0 },
                u64::from(VIEW_W * VIEW_H),
            )),
            format!("Is the outlined object a {goal}? Answer True, False, Unconfirmed or Outdoor."),
        ),
        Task::FloorSwitch => (
            Target::FloorSwitch {
                should_switch: !seed.is_multiple_of(2),
            },
            format!("Should the robot go to another floor to find the {goal}? Answer 1 (go) or 0 (stay)."),
        ),
        Task::StagnationBan => (
            Target::StagnationBan {
                should_ban: seed.is_multiple_of(2),
            },
            "The robot has made no progress towards the current point. Answer 1 to ban it or 0 to keep it.".into(),
        ),
        Task::StairType => (
            Target::StairType {
                stair: StairWay::ALL[(seed % 3) as usize],
            },
            "What is inside the red box, seen from this floor? Answer up, down or none.".into(),
        ),
    };
    let answer = Answer {
        goal: Some(goal.to_string()),
        target,
    };
    let tags: Vec<String> = (1..=views).map(|v| format!("View {v}: {IMAGE_TAG}")).collect();
    let prompt = format!(
        "[synthetic example] You are a robot looking for a {goal}.\n{}\n{question}\n\
         Think inside <think></think>, then answer inside <answer></answer>.",
        tags.join("\n")
    );
    Sample {
        sample_id: sample_id(episode_id, step, task, 0),
        task,
        scene_id: scene_id.to_string(),
        episode_id: episode_id.to_string(),
        step,
        goal: goal.to_string(),
        prompt,
        answer: answer.to_json(),
        images: (0..views).map(|v| pattern(seed * 7 + v as u32)).collect(),
        meta: serde_json::json!({"synthetic": true, "views": views, "seed": seed}),
        split,
    }
}

/// A drawn view: a colour gradient with a disc, different for every seed.
fn pattern(seed: u32) -> RgbImage {
    let (cx, cy) = ((seed * 13) % VIEW_W, (seed * 29) % VIEW_H);
    RgbImage::from_fn(VIEW_W, VIEW_H, |x, y| {
        let (dx, dy) = (x as i64 - cx as i64, y as i64 - cy as i64);
        if dx * dx + dy * dy < 81 {
            Rgb([230, 40, 40])
        } else {
            Rgb([
                ((x * 255) / VIEW_W) as u8,
                ((y * 255) / VIEW_H) as u8,
                ((seed * 37) % 256) as u8,
            ])
        }
    })
}

/// Write the synthetic example corpus (shards and manifest) into `dir`.
pub fn write_example(dir: &Path, layout: Layout) -> Result<Manifest, DatasetError> {
    let started = Instant::now();
    let recipe = example_recipe(layout);
    let mut writer = CorpusWriter::create(dir, recipe.writer_options())?;
    for sample in example_samples() {
        writer.push(sample)?;
    }
    let output: CorpusOutput = writer.finish()?;
    let manifest = Manifest::new(recipe, output, Default::default(), started.elapsed().as_secs_f64());
    manifest.write(dir)?;
    Ok(manifest)
}
