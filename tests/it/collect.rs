//! Collection end to end on small recipes: the same bytes at one and two
//! threads, a run killed mid-way and resumed equals an uninterrupted one,
//! partitioned pieces merge into the whole run's rows (targets and caps
//! included, and pieces holding only val jobs), one writer per directory, pixel counts agree
//! with a fresh render, and bad input (a missing scene, a full disk) gives a
//! clear error and no partial shard.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use pigeon::collect::{Checkpoint, RunOptions, collect};
use pigeon::dataset::{Manifest, Recipe, ShardReader, Split, validate_corpus};
use pigeon::reward::answer::{Target, parse_answer};
use pigeon::scene::procedural::{ProceduralConfig, try_generate};
use pigeon::sim::Pose;
use pigeon::sim::render::{Camera, Layers, Renderer, SceneMesh};

const BIN: &str = env!("CARGO_BIN_EXE_pigeon");

/// A few hundred steps of small procedural houses; small shards so a run has several.
fn recipe_text(target: Option<u64>, train_episodes: u64) -> String {
    let target = target.map_or(String::new(), |t| format!("[target_samples]\ntrain = {t}\n"));
    format!(
        r#"
name = "test-collect"
seed = 11
scenes = ["procedural:0..6"]
val_fraction = 0.0
rows_per_shard = 8
row_group_rows = 4
[episodes]
train = {train_episodes}
[episodes.sampler]
min_distance = 1.5
categories = ["chair", "bed", "plant", "toilet", "tv_monitor", "sofa"]
[images]
width = 320
height = 240
{target}"#
    )
}

fn recipe(target: Option<u64>, episodes: u64) -> Recipe {
    Recipe::parse(&recipe_text(target, episodes), "test recipe").expect("the test recipe parses")
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("pigeon-collect-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn run(recipe: &Recipe, out: &Path, threads: usize) -> Manifest {
    let options = RunOptions {
        threads,
        ..RunOptions::default()
    };
    collect(recipe, out, &options, &|_| {}).expect("collection runs")
}

/// Every piece of a `count`-way partitioned run, each in its own directory.
fn run_pieces(recipe: &Recipe, name: &str, count: u32, threads: usize) -> Vec<(PathBuf, Manifest)> {
    (0..count)
        .map(|i| {
            let dir = tmp(&format!("{name}{i}"));
            let options = RunOptions {
                threads,
                shard_index: i,
                shard_count: count,
                resume: false,
            };
            let m = collect(recipe, &dir, &options, &|_| {}).expect("piece runs");
            (dir, m)
        })
        .collect()
}

/// (file, sha256) of every shard.
fn hashes(m: &Manifest) -> Vec<(String, String)> {
    m.shards.iter().map(|s| (s.file.clone(), s.sha256.clone())).collect()
}

/// sample_id -> (answer, image bytes) of every row.
fn rows(dir: &Path, m: &Manifest) -> BTreeMap<String, (String, Vec<Vec<u8>>)> {
    let mut out = BTreeMap::new();
    for shard in &m.shards {
        let reader = ShardReader::open(&dir.join(&shard.file), m.layout).expect("shard opens");
        reader
            .for_each_row(|_, row| {
                let images = row.images.unwrap_or_default().into_iter().flatten().collect();
                out.insert(row.sample_id.expect("id"), (row.answer.expect("answer"), images));
            })
            .expect("rows read");
    }
    out
}

#[test]
fn collect_gives_the_same_bytes_at_one_and_two_threads() {
    let r = recipe(Some(20), 48);
    let (a, b) = (tmp("t1"), tmp("t2"));
    let one = run(&r, &a, 1);
    let two = run(&r, &b, 2);
    assert_eq!(hashes(&one), hashes(&two));
    assert!(one.shards.len() >= 3, "several shards: {:?}", one.shards);
    assert_eq!(one.counts, two.counts);
    assert_eq!(one.dropped, two.dropped);
    assert_eq!(
        one.shards.iter().map(|s| s.rows).sum::<u64>(),
        20,
        "stops at its target"
    );
    let report = validate_corpus(&a);
    assert!(report.is_ok(), "{:?}", report.problems);
    assert!(
        !Checkpoint::path(&a).exists(),
        "the checkpoint goes when the run is done"
    );
    for dir in [a, b] {
        std::fs::remove_dir_all(dir).ok();
    }
}

#[test]
fn collect_killed_mid_run_and_resumed_equals_an_uninterrupted_run() {
    let text = recipe_text(Some(48), 60);
    let whole_dir = tmp("whole");
    let whole = run(&Recipe::parse(&text, "r").unwrap(), &whole_dir, 2);
    let dir = tmp("killed");
    std::fs::create_dir_all(&dir).unwrap();
    let recipe_file = dir.with_extension("toml");
    std::fs::write(&recipe_file, &text).unwrap();
    let mut child = Command::new(BIN)
        .args(["collect", "--threads", "2", "--recipe"])
        .arg(&recipe_file)
        .arg("--out")
        .arg(&dir)
        .spawn()
        .expect("pigeon starts");
    let deadline = Instant::now() + Duration::from_secs(120);
    loop {
        let cp = Checkpoint::read(&dir).ok().flatten();
        if cp.is_some_and(|c| !c.shards.is_empty()) {
            break;
        }
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before it could be interrupted"
        );
        assert!(Instant::now() < deadline, "no shard after 120 s");
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let before = Checkpoint::read(&dir).unwrap().expect("a checkpoint survives the kill");
    assert!(!dir.join("manifest.json").exists());
    let status = Command::new(BIN)
        .args(["collect", "--resume", "--recipe"])
        .arg(&recipe_file)
        .arg("--out")
        .arg(&dir)
        .status()
        .unwrap();
    assert!(status.success());
    let resumed = Manifest::read(&dir).unwrap();
    assert_eq!(
        hashes(&resumed),
        hashes(&whole),
        "resumed after {} shards",
        before.shards.len()
    );
    assert_eq!(resumed.counts, whole.counts);
    assert_eq!(resumed.dropped, whole.dropped);
    // finished shards were not written again
    for s in &before.shards {
        assert!(resumed.shards.contains(s));
    }
    for d in [whole_dir, dir] {
        std::fs::remove_dir_all(&d).ok();
    }
    std::fs::remove_file(recipe_file).ok();
}

#[test]
fn partitioned_pieces_merge_into_the_whole_runs_rows_with_targets_and_caps() {
    // a target and a task cap, both shared out over the scene jobs in the plan
    let text = format!(
        "{}\n[tasks]\nmax = {{ frontier_select = 14 }}\n",
        recipe_text(Some(30), 60)
    );
    let r = Recipe::parse(&text, "test recipe").expect("the test recipe parses");
    let whole_dir = tmp("p-whole");
    let whole = run(&r, &whole_dir, 2);
    assert_eq!(
        whole.shards.iter().map(|s| s.rows).sum::<u64>(),
        30,
        "the target is met"
    );
    assert!(
        whole
            .counts
            .values()
            .all(|t| t.get("frontier_select").is_none_or(|&n| n <= 14))
    );
    let pieces: Vec<PathBuf> = run_pieces(&r, "p", 3, 2).into_iter().map(|(d, _)| d).collect();
    let merged_dir = tmp("p-merged");
    let status = Command::new(BIN)
        .args(["collect", "merge"])
        .args(pieces.iter().rev())
        .arg("--out")
        .arg(&merged_dir)
        .status()
        .unwrap();
    assert!(status.success());
    let merged = Manifest::read(&merged_dir).unwrap();
    assert!(merged.is_complete());
    assert_eq!(merged.counts, whole.counts);
    assert_eq!(merged.dropped, whole.dropped);
    assert_eq!(rows(&merged_dir, &merged), rows(&whole_dir, &whole));
    let report = validate_corpus(&merged_dir);
    assert!(report.is_ok(), "{:?}", report.problems);
    for d in pieces.into_iter().chain([whole_dir, merged_dir]) {
        std::fs::remove_dir_all(&d).ok();
    }
}

#[test]
fn pieces_holding_only_val_jobs_write_them() {
    // 4 train houses and 2 val houses in 6 pieces: pieces 4 and 5 hold one
    // val job each and no train job
    let text = recipe_text(None, 4)
        .replace("val_fraction = 0.0", "val_fraction = 0.34")
        .replace("[episodes]\n", "[episodes]\nval = 2\n");
    let r = Recipe::parse(&text, "test recipe").expect("the test recipe parses");
    let whole_dir = tmp("v-whole");
    let whole = run(&r, &whole_dir, 2);
    let val_rows = |m: &Manifest| m.counts.get(&Split::Val).map_or(0, |t| t.values().sum::<u64>());
    assert!(val_rows(&whole) > 0, "the whole run has val rows: {:?}", whole.counts);
    let pieces = run_pieces(&r, "v", 6, 1);
    for (i, (_, m)) in pieces.iter().enumerate().skip(4) {
        assert_eq!(m.counts.get(&Split::Train), None, "piece {i} holds no train job");
    }
    let pieces_val: u64 = pieces.iter().map(|(_, m)| val_rows(m)).sum();
    assert_eq!(pieces_val, val_rows(&whole), "the val rows of the pieces add up");
    let mut all = BTreeMap::new();
    for (dir, m) in &pieces {
        all.extend(rows(dir, m));
    }
    assert_eq!(all, rows(&whole_dir, &whole));
    for d in pieces.into_iter().map(|(d, _)| d).chain([whole_dir]) {
        std::fs::remove_dir_all(&d).ok();
    }
}

#[test]
fn a_second_writer_on_the_same_directory_is_refused_and_nothing_is_written() {
    let r = recipe(Some(4), 12);
    let dir = tmp("locked");
    std::fs::create_dir_all(&dir).unwrap();
    let held = std::fs::File::create(dir.join(".collect-lock")).unwrap();
    held.try_lock()
        .expect("the test holds the lock, as a running collect would");
    let err = collect(&r, &dir, &RunOptions::default(), &|_| {}).expect_err("a second writer is refused");
    let message = format!("{err:#}");
    assert!(
        message.contains("another `pigeon collect` is writing this directory"),
        "{message}"
    );
    assert!(!dir.join("manifest.json").exists() && !Checkpoint::path(&dir).exists());
    assert!(
        dir.join(".collect-lock").exists(),
        "the holder's lock file is left alone"
    );
    drop(held);
    let m = collect(&r, &dir, &RunOptions::default(), &|_| {}).expect("runs once the lock is free");
    assert_eq!(m.shards.iter().map(|s| s.rows).sum::<u64>(), 4);
    assert!(
        !dir.join(".collect-lock").exists(),
        "a finished corpus keeps no lock file"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn confirmation_pixel_counts_agree_with_a_fresh_render() {
    let r = recipe(Some(40), 12);
    let dir = tmp("pixels");
    let m = run(&r, &dir, 2);
    let camera = Camera {
        width: 320,
        height: 240,
        ..Camera::default()
    };
    let mut checked = 0;
    for shard in &m.shards {
        let reader = ShardReader::open(&dir.join(&shard.file), m.layout).unwrap();
        let mut confirmations = Vec::new();
        reader
            .for_each_row(|_, row| {
                if row.task.as_deref() == Some("object_confirm") {
                    let images: Vec<Vec<u8>> = row.images.unwrap_or_default().into_iter().flatten().collect();
                    confirmations.push((row.answer.unwrap(), row.meta.unwrap(), images));
                }
            })
            .unwrap();
        for (answer, meta, images) in confirmations {
            let Target::ObjectConfirm(c) = parse_answer(&answer).unwrap().target else {
                panic!("not a confirmation: {answer}")
            };
            let meta: serde_json::Value = serde_json::from_str(&meta).unwrap();
            let seed: u64 = meta["scene"].as_str().unwrap()["procedural:".len()..].parse().unwrap();
            let scene = try_generate(seed, &ProceduralConfig::default()).unwrap();
            let goal = parse_answer(&answer).unwrap().goal.unwrap();
            let mesh = SceneMesh::build(&scene);
            let mut renderer = Renderer::new(&camera);
            let is_goal: Vec<bool> = std::iter::once(false)
                .chain(scene.objects().map(|(_, o)| o.category.name() == goal))
                .collect();
            let mut best = 0u64;
            for (k, view) in meta["views"].as_array().unwrap().iter().enumerate() {
                let Some(p) = view.get("position") else { continue };
                let f = |v: &serde_json::Value| v.as_f64().unwrap() as f32;
                let feet = Pose {
                    x: f(&p[0]),
                    y: f(&p[1]),
                    floor: 0,
                    z: f(&p[2]) - camera.height_m,
                    yaw: f(&view["yaw"]),
                    pitch: f(&view["pitch"]) - camera.pitch_deg.to_radians(),
                };
                let frame = renderer.render(&mesh, &feet, Layers::ALL);
                // The pose is the one the stored view was taken from: the
                // re-rendered picture matches the stored JPEG.
                let stored = image::load_from_memory(&images[k]).unwrap().to_rgb8();
                let diff: u64 = stored
                    .as_raw()
                    .iter()
                    .zip(frame.rgb)
                    .map(|(&a, &b)| u64::from(a.abs_diff(b)))
                    .sum();
                let mean = diff as f64 / frame.rgb.len() as f64;
                assert!(
                    mean < 6.0,
                    "view {k} of {answer}: mean difference {mean:.1} from a fresh render"
                );
                let n = frame
                    .instance
                    .iter()
                    .filter(|&&id| is_goal.get(id as usize).copied().unwrap_or(false))
                    .count() as u64;
                best = best.max(n);
            }
            assert_eq!(best, c.pixel_count, "{answer}");
            assert_eq!(c.image_pixels, 320 * 240);
            checked += 1;
        }
    }
    assert!(checked >= 2, "only {checked} confirmations to check");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_missing_scene_file_is_named_and_nothing_is_written() {
    let dir = tmp("missing");
    let text = recipe_text(Some(5), 2).replace(
        "scenes = [\"procedural:0..6\"]",
        "scenes = [\"procedural:0..2\", \"no/such/house.json\"]",
    );
    let err = collect(
        &Recipe::parse(&text, "r").unwrap(),
        &dir,
        &RunOptions::default(),
        &|_| {},
    )
    .unwrap_err();
    let message = format!("{err:#}");
    assert!(
        message.contains("scenes[1]") && message.contains("no/such/house.json"),
        "{message}"
    );
    assert!(!dir.exists(), "nothing is created for a run that cannot start");
}

#[test]
fn a_full_disk_stops_with_a_clear_error_and_no_partial_shard() {
    let dir = tmp("full");
    let recipe_file = dir.with_extension("toml");
    std::fs::write(&recipe_file, recipe_text(Some(40), 12)).unwrap();
    // A 64 KiB file-size limit: the first shard (8 rows of 320x240 JPEGs) cannot be written.
    let out = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "trap '' XFSZ; ulimit -f 64; exec '{BIN}' collect --recipe '{}' --out '{}'",
            recipe_file.display(),
            dir.display()
        ))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("shard") && stderr.contains(".parquet"), "{stderr}");
    for split in ["train", "val"] {
        let files: Vec<_> = std::fs::read_dir(dir.join(split))
            .map(|d| d.flatten().collect())
            .unwrap_or_default();
        assert!(files.is_empty(), "no shard in {split}: {files:?}");
    }
    let tmp_files: Vec<_> = std::fs::read_dir(dir.join(".tmp"))
        .map(|d| d.flatten().collect())
        .unwrap_or_default();
    assert!(tmp_files.is_empty(), "no partial shard left: {tmp_files:?}");
    assert!(!dir.join("manifest.json").exists());
    std::fs::remove_dir_all(&dir).ok();
    std::fs::remove_file(recipe_file).ok();
}

#[test]
fn a_corrupt_recipe_is_named_with_its_field_and_nothing_is_written() {
    let dir = tmp("corrupt");
    let recipe_file = dir.with_extension("toml");
    std::fs::write(
        &recipe_file,
        recipe_text(Some(5), 2).replace("width = 320", "width = \"wide\""),
    )
    .unwrap();
    let out = Command::new(BIN)
        .args(["collect", "--recipe"])
        .arg(&recipe_file)
        .arg("--out")
        .arg(&dir)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains(&recipe_file.display().to_string()) && stderr.contains("images.width"),
        "{stderr}"
    );
    assert!(!dir.exists(), "nothing is created for a recipe that does not load");
    std::fs::remove_file(recipe_file).ok();
}
