//! Hand-built decision samples for the dataset tests: real images, real
//! answer documents, one of every task in turn, and helpers to read shards.

#![allow(dead_code)]

use std::path::Path;

use image::{Rgb, RgbImage};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use pigeon::dataset::{IMAGE_TAG, Sample, Split, sample_id};
use pigeon::reward::answer::{Answer, Confirmation, Selection, Target, Task};

/// A 64x48 view that differs with `seed`.
pub fn view(seed: u32) -> RgbImage {
    RgbImage::from_fn(64, 48, |x, y| {
        Rgb([(x * 4 + seed) as u8, (y * 5) as u8, (seed * 31) as u8])
    })
}

/// The answer of row `i`: the five tasks in turn.
pub fn answer(i: u32, goal: &str) -> Answer {
    let target = match Task::ALL[(i % 5) as usize] {
        Task::FrontierSelect => Target::FrontierSelect(Selection {
            candidates: vec![1, 2, 3],
            distances: vec![Some(2.0 + f64::from(i % 4)), Some(5.5), None],
        }),
        Task::StairSelect => Target::StairSelect(Selection {
            candidates: vec![4, 7],
            distances: vec![Some(3.0), Some(3.0)],
        }),
        Task::ObjectConfirm => Target::ObjectConfirm(Confirmation::new(u64::from(i % 50) * 40, 64 * 48)),
        Task::FloorSwitch => Target::FloorSwitch {
            should_switch: i.is_multiple_of(2),
        },
        Task::StairType => Target::StairType {
            stair: pigeon::reward::StairWay::Up,
        },
        Task::StagnationBan => Target::StagnationBan {
            should_ban: i.is_multiple_of(3),
        },
    };
    Answer {
        goal: Some(goal.to_string()),
        target,
    }
}

/// Row `i` of scene `scene`: `1 + i % 3` views, one `<image>` per view.
pub fn sample(i: u32, scene: &str, split: Split) -> Sample {
    let goal = ["chair", "bed", "sofa"][(i % 3) as usize];
    let answer = answer(i, goal);
    let task = answer.task();
    let episode_id = format!("{scene}_{}", i / 10);
    let views = 1 + (i % 3) as usize;
    let prompt = format!(
        "Row {i}. {} Which one?",
        (0..views)
            .map(|k| format!("View {k}: {IMAGE_TAG}"))
            .collect::<Vec<_>>()
            .join(" ")
    );
    Sample {
        sample_id: sample_id(&episode_id, i, task, 0),
        task,
        scene_id: scene.to_string(),
        episode_id,
        step: i,
        goal: goal.to_string(),
        prompt,
        answer: answer.to_json(),
        images: (0..views).map(|k| view(i * 3 + k as u32)).collect(),
        meta: serde_json::json!({"row": i, "d_goal": 4.5}),
        split,
    }
}

/// `n` train rows from scenes `s0`, `s1`, then `m` val rows from scene `v0`.
pub fn samples(n: u32, m: u32) -> Vec<Sample> {
    let mut out: Vec<Sample> = (0..n)
        .map(|i| sample(i, if i.is_multiple_of(2) { "s0" } else { "s1" }, Split::Train))
        .collect();
    out.extend((0..m).map(|i| sample(1000 + i, "v0", Split::Val)));
    out
}

/// Names in a folder, sorted (empty when it does not exist).
pub fn entries(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .map(|d| {
            d.filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    names.sort();
    names
}

/// A shard's reader builder (schema, metadata) via parquet's Arrow reader.
pub fn open(path: &Path) -> ParquetRecordBatchReaderBuilder<std::fs::File> {
    ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(path).unwrap()).unwrap()
}
