//! The manifest: written atomically, read back identical, checked on read
//! (errors name the field), and merged from the pieces of a partitioned run
//! (shards and counts join; different recipes, layouts or repeated pieces
//! are refused with a clear error).

use crate::dataset_common;

use std::collections::BTreeMap;

use dataset_common::{entries, samples};
use pigeon::dataset::example::example_recipe;
use pigeon::dataset::shards::partition_prefix;
use pigeon::dataset::{CorpusWriter, Layout, Manifest, Split, validate_corpus};
use pigeon::reward::answer::Task;

/// Piece `index` of `count`: every `count`-th sample from `index`, written
/// into `dir/piece-{index}` with the piece's shard prefix.
fn piece(dir: &std::path::Path, index: u32, count: u32, layout: Layout) -> Manifest {
    let recipe = example_recipe(layout);
    let out_dir = dir.join(format!("piece-{index}"));
    let mut options = recipe.writer_options();
    options.name_prefix = partition_prefix(index, count);
    let mut writer = CorpusWriter::create(&out_dir, options).unwrap();
    for (i, sample) in samples(40, 10).into_iter().enumerate() {
        if i as u32 % count == index {
            writer.push(sample).unwrap();
        }
    }
    let output = writer.finish().unwrap();
    let dropped = BTreeMap::from([("ambiguous_confirmation".to_string(), u64::from(index) + 1)]);
    let manifest = Manifest::for_partition(recipe, output, dropped, 1.5, index, count);
    manifest.write(&out_dir).unwrap();
    manifest
}

#[test]
fn dataset_manifest_round_trips_and_is_written_atomically() {
    let dir = tempfile::tempdir().unwrap();
    let m = piece(dir.path(), 0, 1, Layout::EasyR1);
    let back = Manifest::read(&dir.path().join("piece-0")).unwrap();
    assert_eq!(back, m);
    assert_eq!(
        entries(&dir.path().join("piece-0")),
        vec!["manifest.json", "train", "val"]
    );
    assert!(m.is_complete());
    assert_eq!(m.counts[&Split::Train].values().sum::<u64>(), 40);
    assert_eq!(m.counts[&Split::Train]["frontier_select"], 8);
    assert_eq!(m.reward_spread[&Split::Train].selection_samples, 16);
    // stair_select rows in the samples have equal distances: alike.
    assert_eq!(m.reward_spread[&Split::Train].all_alike, 8);
    assert_eq!(m.reward_spread[&Split::Train].informative_share, 0.5);
    assert_eq!(m.generator.version, env!("CARGO_PKG_VERSION"));
}

#[test]
fn dataset_manifest_check_names_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let m = piece(dir.path(), 0, 1, Layout::EasyR1);
    let mut v = serde_json::to_value(&m).unwrap();
    v["shards"][1]["rows"] = serde_json::json!("many");
    let err = Manifest::from_json(&v.to_string()).unwrap_err();
    assert!(err.starts_with("field `shards[1].rows`"), "{err}");
    let mut v = serde_json::to_value(&m).unwrap();
    v["seed"] = serde_json::json!(99);
    let err = Manifest::from_json(&v.to_string()).unwrap_err();
    assert!(err.starts_with("field `seed`"), "{err}");
    let mut v = serde_json::to_value(&m).unwrap();
    v["recipe"]["images"]["jpeg_quality"] = serde_json::json!(0);
    let err = Manifest::from_json(&v.to_string()).unwrap_err();
    assert!(err.starts_with("field `recipe.images.jpeg_quality`"), "{err}");
}

#[test]
fn dataset_manifest_merges_pieces_of_a_partitioned_run() {
    let dir = tempfile::tempdir().unwrap();
    let pieces: Vec<Manifest> = (0..3).map(|i| piece(dir.path(), i, 3, Layout::EasyR1)).collect();
    let merged = Manifest::merge(&[pieces[2].clone(), pieces[0].clone(), pieces[1].clone()]).unwrap();
    assert_eq!(merged.partitions, vec![0, 1, 2]);
    assert!(merged.is_complete());
    let other = tempfile::tempdir().unwrap();
    let whole = piece(other.path(), 0, 1, Layout::EasyR1);
    assert_eq!(merged.counts, whole.counts);
    assert_eq!(merged.reward_spread, whole.reward_spread);
    assert_eq!(merged.dropped["ambiguous_confirmation"], 1 + 2 + 3);
    assert_eq!(merged.wall_time_s, 4.5);
    let rows: u64 = merged.shards.iter().map(|s| s.rows).sum();
    assert_eq!(rows, 50);
    assert!(
        merged
            .shards
            .windows(2)
            .all(|w| (w[0].split, &w[0].file) < (w[1].split, &w[1].file))
    );
    merged.check().unwrap();

    // Moving the pieces' shards into one folder gives a corpus that validates.
    let joined = dir.path().join("joined");
    for m in &pieces {
        let from = dir.path().join(format!("piece-{}", m.partitions[0]));
        for s in &m.shards {
            let to = joined.join(&s.file);
            std::fs::create_dir_all(to.parent().unwrap()).unwrap();
            std::fs::rename(from.join(&s.file), to).unwrap();
        }
    }
    merged.write(&joined).unwrap();
    let report = validate_corpus(&joined);
    assert!(report.is_ok(), "{:?}", report.problems);
    assert_eq!(report.rows_checked, 50);
    assert_eq!(
        report
            .manifest
            .unwrap()
            .stats()
            .task_rows(Split::Val, Task::ObjectConfirm),
        2
    );
}

#[test]
fn dataset_manifest_merge_refuses_what_does_not_belong_together() {
    let dir = tempfile::tempdir().unwrap();
    let a = piece(dir.path(), 0, 2, Layout::EasyR1);
    let b = piece(dir.path(), 1, 2, Layout::EasyR1);
    let err = |ms: &[Manifest]| Manifest::merge(ms).unwrap_err().to_string();

    assert!(err(&[a.clone(), a.clone()]).contains("partition 0 appears twice"));

    let other = tempfile::tempdir().unwrap();
    let verl = piece(other.path(), 1, 2, Layout::Verl);
    let e = err(&[a.clone(), verl]);
    assert!(e.contains("layout verl") && e.contains("easyr1"), "{e}");

    let mut reseeded = b.clone();
    reseeded.recipe.seed = 42;
    reseeded.seed = 42;
    assert!(err(&[a.clone(), reseeded]).contains("different recipe"));

    let mut wider = b.clone();
    wider.partition_count = 4;
    assert!(err(&[a.clone(), wider]).contains("piece of 4 partitions"));

    let mut clash = b.clone();
    clash.shards[0].file = a.shards[0].file.clone();
    assert!(err(&[a.clone(), clash]).contains("distinct shard name prefixes"));

    let mut newer = b.clone();
    newer.generator.version = "9.9.9".into();
    assert!(err(&[a.clone(), newer]).contains("9.9.9"));

    assert!(err(&[]).contains("no manifests"));
    let half = Manifest::merge(std::slice::from_ref(&a)).unwrap();
    assert!(!half.is_complete());
}
