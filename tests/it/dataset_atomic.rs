//! Shards appear in their split folder only when whole: while one is being
//! written the folder holds only finished shards, and a writer dropped
//! mid-shard (a collector that fails or panics) leaves nothing behind.

use crate::dataset_common;

use dataset_common::{entries, open, samples};
use pigeon::dataset::shards::TEMP_DIR;
use pigeon::dataset::{CorpusWriter, Layout, Split, WriterOptions};

fn options() -> WriterOptions {
    WriterOptions {
        layout: Layout::EasyR1,
        rows_per_shard: 30,
        row_group_rows: 10,
        ..WriterOptions::default()
    }
}

#[test]
fn dataset_atomic_split_folders_hold_only_finished_shards() {
    let dir = tempfile::tempdir().unwrap();
    let mut writer = CorpusWriter::create(dir.path(), options()).unwrap();
    let rows = samples(75, 0);
    for (i, sample) in rows.into_iter().enumerate() {
        writer.push(sample).unwrap();
        let done = (i + 1) / 30;
        let listed = entries(&dir.path().join("train"));
        assert_eq!(listed.len(), done, "after {} rows: {listed:?}", i + 1);
        for name in &listed {
            // Every visible file is a complete Parquet file.
            let path = dir.path().join("train").join(name);
            assert_eq!(open(&path).metadata().file_metadata().num_rows(), 30);
        }
        if (i + 1) % 30 > 10 {
            // A row group has gone to the shard in progress, which lives outside the split folders.
            assert_eq!(entries(&dir.path().join(TEMP_DIR)).len(), 1);
        }
        assert_eq!(writer.shards().len(), done);
    }
    assert!(entries(&dir.path().join("val")).is_empty());
    let out = writer.finish().unwrap();
    assert_eq!(out.shards.iter().map(|s| s.rows).collect::<Vec<_>>(), vec![30, 30, 15]);
    assert_eq!(
        entries(&dir.path().join("train")),
        vec!["part-00000.parquet", "part-00001.parquet", "part-00002.parquet"]
    );
    assert!(!dir.path().join(TEMP_DIR).exists(), "the temporary folder is gone");
    assert!(!dir.path().join("val").exists(), "no folder for an empty split");
}

#[test]
fn dataset_atomic_dropped_writer_leaves_no_partial_shard() {
    let dir = tempfile::tempdir().unwrap();
    {
        let mut writer = CorpusWriter::create(dir.path(), options()).unwrap();
        for sample in samples(45, 12) {
            writer.push(sample).unwrap();
        }
        assert_eq!(writer.shards().len(), 1);
        assert!(
            !entries(&dir.path().join(TEMP_DIR)).is_empty(),
            "a shard is in progress"
        );
        // Dropped here without finish(), as when the collector fails.
    }
    assert_eq!(entries(&dir.path().join("train")), vec!["part-00000.parquet"]);
    assert!(entries(&dir.path().join("val")).is_empty());
    assert!(!dir.path().join(TEMP_DIR).exists());
}

#[test]
fn dataset_atomic_panicking_collector_leaves_no_partial_shard() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().to_path_buf();
    let result = std::panic::catch_unwind(move || {
        let mut writer = CorpusWriter::create(&path, options()).unwrap();
        for (i, sample) in samples(20, 0).into_iter().enumerate() {
            writer.push(sample).unwrap();
            if i == 15 {
                panic!("the collector fails mid-shard");
            }
        }
    });
    assert!(result.is_err());
    assert!(entries(&dir.path().join(Split::Train.as_str())).is_empty());
    assert!(!dir.path().join(TEMP_DIR).exists());
}

#[test]
fn dataset_atomic_rejected_sample_keeps_the_writer_usable() {
    // A sample that breaks a rule is refused before anything is written,
    // so the collector can count it and go on.
    let dir = tempfile::tempdir().unwrap();
    let mut writer = CorpusWriter::create(dir.path(), options()).unwrap();
    let mut rows = samples(3, 0);
    let mut bad = rows[0].clone();
    bad.prompt = "no image tags".into();
    let err = writer.push(bad).unwrap_err().to_string();
    assert!(err.contains("field `prompt`"), "{err}");
    for sample in rows.drain(..) {
        writer.push(sample).unwrap();
    }
    assert_eq!(writer.finish().unwrap().stats.rows(Split::Train), 3);
}
