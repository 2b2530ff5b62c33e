//! `validate_corpus` passes a good corpus of every layout and names the
//! file, row and field of each kind of damage: a flipped byte, a bad
//! answer, a prompt with the wrong number of image tags, an image that does
//! not decode, a repeated sample id, a scene in both splits, stray files in a
//! split folder and counts that do not match.

use std::path::Path;
use std::sync::Arc;

use arrow::array::{Array, ArrayRef, AsArray, BinaryArray, ListArray, RecordBatch, StringArray, StructArray};
use parquet::arrow::ArrowWriter;
use parquet::file::properties::WriterProperties;
use pigeon::dataset::example::write_example;
use pigeon::dataset::shards::file_sha256;
use pigeon::dataset::{Layout, Manifest, Problem, validate_corpus};

fn example(layout: Layout) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    write_example(dir.path(), layout).unwrap();
    dir
}

fn problems(dir: &Path) -> Vec<String> {
    validate_corpus(dir).problems.iter().map(Problem::to_string).collect()
}

fn assert_problem(problems: &[String], needle: &str) {
    assert!(
        problems.iter().any(|p| p.contains(needle)),
        "no problem contains {needle:?}:\n{}",
        problems.join("\n")
    );
}

/// Rewrite one shard through `change`, then fix its checksum and size in the
/// manifest, so only the damage `change` did is left to find.
fn rewrite(dir: &Path, file: &str, change: impl Fn(RecordBatch) -> RecordBatch) {
    let path = dir.join(file);
    let builder =
        parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(&path).unwrap())
            .unwrap();
    let schema = builder.schema().clone();
    let batches: Vec<RecordBatch> = builder.build().unwrap().map(|b| change(b.unwrap())).collect();
    let props = WriterProperties::builder().set_max_row_group_row_count(Some(5)).build();
    let mut w = ArrowWriter::try_new(std::fs::File::create(&path).unwrap(), schema, Some(props)).unwrap();
    for b in &batches {
        w.write(b).unwrap();
    }
    w.close().unwrap();
    let mut manifest = Manifest::read(dir).unwrap();
    let (sha, bytes) = file_sha256(&path).unwrap();
    let shard = manifest.shards.iter_mut().find(|s| s.file == file).unwrap();
    shard.sha256 = sha;
    shard.bytes = bytes;
    manifest.write(dir).unwrap();
}

/// `batch` with row `row` of the top-level string column `name` set to `value`.
fn set_string(batch: RecordBatch, name: &str, row: usize, value: &str) -> RecordBatch {
    let idx = batch.schema().index_of(name).unwrap();
    let old = batch.column(idx).as_string::<i32>();
    let new: StringArray = (0..old.len())
        .map(|i| Some(if i == row { value } else { old.value(i) }))
        .collect();
    let mut columns = batch.columns().to_vec();
    columns[idx] = Arc::new(new);
    RecordBatch::try_new(batch.schema(), columns).unwrap()
}

/// `batch` with the first image of row `row` replaced by `bytes`.
fn set_first_image(batch: RecordBatch, row: usize, bytes: &[u8]) -> RecordBatch {
    let idx = batch.schema().index_of("images").unwrap();
    let list = batch.column(idx).as_list::<i32>();
    let structs = list.values().as_struct();
    let old = structs.column(0).as_binary::<i32>();
    let target = list.value_offsets()[row] as usize;
    let new: BinaryArray = (0..old.len())
        .map(|i| Some(if i == target { bytes } else { old.value(i) }))
        .collect();
    let structs = StructArray::new(
        structs.fields().clone(),
        vec![Arc::new(new), structs.column(1).clone()],
        None,
    );
    let (field, offsets, _, nulls) = list.clone().into_parts();
    let list: ArrayRef = Arc::new(ListArray::new(field, offsets, Arc::new(structs), nulls));
    let mut columns = batch.columns().to_vec();
    columns[idx] = list;
    RecordBatch::try_new(batch.schema(), columns).unwrap()
}

#[test]
fn dataset_validate_passes_the_example_in_every_layout() {
    for layout in Layout::ALL {
        let dir = example(layout);
        let report = validate_corpus(dir.path());
        assert!(report.is_ok(), "{layout}: {:?}", report.problems);
        assert_eq!((report.shards_checked, report.rows_checked), (4, 40));
        assert!(report.images_checked >= 40);
    }
}

#[test]
fn dataset_validate_catches_a_flipped_byte() {
    let dir = example(Layout::EasyR1);
    let path = dir.path().join("train/part-00001.parquet");
    let mut bytes = std::fs::read(&path).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0x40;
    std::fs::write(&path, bytes).unwrap();
    let found = problems(dir.path());
    assert_problem(&found, "train/part-00001.parquet: SHA-256 is");
}

#[test]
fn dataset_validate_names_the_row_of_a_bad_answer() {
    let dir = example(Layout::EasyR1);
    rewrite(dir.path(), "train/part-00000.parquet", |b| {
        set_string(
            b,
            "answer",
            3,
            r#"{"v":1,"task":"floor_switch","goal":"bed","should_switch":"yes"}"#,
        )
    });
    let found = problems(dir.path());
    assert_problem(
        &found,
        "train/part-00000.parquet row 3 field `answer`: answer field `should_switch`: must be true or false",
    );
    assert!(found.iter().all(|p| !p.contains("SHA-256")), "{found:?}");
}

#[test]
fn dataset_validate_names_prompt_image_and_id_damage() {
    let dir = example(Layout::EasyR1);
    rewrite(dir.path(), "train/part-00000.parquet", |b| {
        let b = set_string(b, "prompt", 2, "a prompt without tags");
        let b = set_first_image(b, 4, b"definitely not a jpeg");
        let first = b
            .column(b.schema().index_of("sample_id").unwrap())
            .as_string::<i32>()
            .value(0)
            .to_string();
        set_string(b, "sample_id", 6, &first)
    });
    let found = problems(dir.path());
    assert_problem(
        &found,
        "train/part-00000.parquet row 2 field `prompt`: has 0 image slots",
    );
    assert_problem(
        &found,
        "train/part-00000.parquet row 4 field `images[0]`: does not decode",
    );
    assert_problem(&found, "train/part-00000.parquet row 6 field `sample_id`:");
}

#[test]
fn dataset_validate_catches_a_scene_in_both_splits() {
    let dir = example(Layout::EasyR1);
    rewrite(dir.path(), "val/part-00000.parquet", |b| {
        set_string(b, "scene_id", 0, "synthetic-0")
    });
    assert_problem(&problems(dir.path()), "scene `synthetic-0` is in both splits");
}

#[test]
fn dataset_validate_catches_stray_files_and_wrong_counts() {
    let dir = example(Layout::Verl);
    std::fs::write(dir.path().join("train/.part-00009.parquet.tmp"), b"half").unwrap();
    std::fs::write(dir.path().join("val/notes.txt"), b"hello").unwrap();
    let mut manifest = Manifest::read(dir.path()).unwrap();
    let train = manifest.counts.get_mut(&pigeon::dataset::Split::Train).unwrap();
    *train.get_mut("floor_switch").unwrap() += 1;
    *train.get_mut("stagnation_ban").unwrap() -= 1;
    manifest.write(dir.path()).unwrap();
    let found = problems(dir.path());
    assert_problem(&found, "train/.part-00009.parquet.tmp: is not a finished shard");
    assert_problem(&found, "val/notes.txt: is not a finished shard");
    assert_problem(
        &found,
        "manifest.json field `counts.train.floor_switch`: says 7 rows but the shards hold 6",
    );
}

#[test]
fn dataset_validate_reports_an_unreadable_manifest() {
    let dir = example(Layout::Trl);
    let path = dir.path().join("manifest.json");
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("\"wall_time_s\"", "\"wall_time\"");
    std::fs::write(&path, text).unwrap();
    let found = problems(dir.path());
    assert_eq!(found.len(), 1, "{found:?}");
    assert!(found[0].starts_with("manifest.json: "), "{}", found[0]);
    assert!(found[0].contains("wall_time"), "{}", found[0]);
}

/// The first row of `batch` whose task is a selection with two or more
/// reachable candidates at different distances: (row, nearest marker,
/// a farther marker).
fn a_selection(batch: &RecordBatch) -> Option<(usize, u64, u64)> {
    let tasks = batch
        .column(batch.schema().index_of("task").unwrap())
        .as_string::<i32>()
        .clone();
    let answers = batch
        .column(batch.schema().index_of("answer").unwrap())
        .as_string::<i32>()
        .clone();
    (0..batch.num_rows()).find_map(|i| {
        if !tasks.value(i).ends_with("_select") {
            return None;
        }
        let a: serde_json::Value = serde_json::from_str(answers.value(i)).unwrap();
        let marks: Vec<(u64, f64)> = a["candidates"]
            .as_array()?
            .iter()
            .zip(a["distances"].as_array()?)
            .filter_map(|(c, d)| Some((c.as_u64()?, d.as_f64()?)))
            .collect();
        let near = marks.iter().min_by(|a, b| a.1.total_cmp(&b.1))?;
        let far = marks.iter().max_by(|a, b| a.1.total_cmp(&b.1))?;
        (far.1 > near.1).then_some((i, near.0, far.0))
    })
}

#[test]
fn dataset_validate_checks_that_a_greedy_row_chose_a_nearest_candidate() {
    let file = "train/part-00000.parquet";
    let dir = example(Layout::EasyR1);
    // greedy and at the minimum: fine
    rewrite(dir.path(), file, |b| {
        let (row, near, _) = a_selection(&b).expect("the example has a selection row");
        set_string(b, "meta", row, &format!(r#"{{"greedy": true, "chosen": {near}}}"#))
    });
    assert_eq!(problems(dir.path()), Vec::<String>::new());
    // greedy but farther than the minimum: named
    rewrite(dir.path(), file, |b| {
        let (row, _, far) = a_selection(&b).unwrap();
        set_string(b, "meta", row, &format!(r#"{{"greedy": true, "chosen": {far}}}"#))
    });
    let found = problems(dir.path());
    assert_problem(&found, "field `meta.greedy`: is true but marker");
    assert_problem(&found, "while the row's minimum label distance is");
    // greedy without a chosen candidate: named too
    rewrite(dir.path(), file, |b| {
        let (row, _, _) = a_selection(&b).unwrap();
        set_string(b, "meta", row, r#"{"greedy": true}"#)
    });
    assert_problem(
        &problems(dir.path()),
        "field `meta.chosen`: is missing but a greedy selection",
    );
}

#[test]
fn dataset_validate_checks_candidate_histograms_and_image_maxima() {
    let dir = example(Layout::EasyR1);
    let report = validate_corpus(dir.path());
    assert!(report.is_ok(), "{:?}", report.problems);
    let manifest = Manifest::read(dir.path()).unwrap();
    assert_eq!(manifest.format_version, 2);
    // the limit a trainer needs is the manifest's, and rows over a lower one are named
    let need = manifest.max_images as usize;
    assert!(need >= 1);
    assert_eq!(report.needed_image_limit(), need as u64);
    assert!(report.image_limit_warnings(need).is_empty());
    let warnings = report.image_limit_warnings(need - 1);
    assert!(
        warnings
            .last()
            .unwrap()
            .contains(&format!("set limit_images to at least {need}")),
        "{warnings:?}"
    );
    assert!(
        warnings.iter().any(|w| w.contains("refuses their prompts")),
        "{warnings:?}"
    );
    // a histogram or a maximum that does not add up is named (written by
    // hand: `Manifest::write` refuses such a manifest)
    let write_raw = |m: &Manifest| {
        std::fs::write(
            dir.path().join("manifest.json"),
            serde_json::to_string_pretty(m).unwrap(),
        )
        .unwrap()
    };
    let mut bad = manifest.clone();
    let (task, histogram) = bad.candidate_counts.iter_mut().find(|(_, h)| !h.is_empty()).unwrap();
    let task = task.clone();
    *histogram.values_mut().next().unwrap() += 1;
    write_raw(&bad);
    assert_problem(
        &problems(dir.path()),
        &format!("field `candidate_counts.{task}`: adds up to"),
    );
    let mut bad = manifest.clone();
    bad.max_images += 1;
    write_raw(&bad);
    assert_problem(&problems(dir.path()), "field `max_images`: is");
}
