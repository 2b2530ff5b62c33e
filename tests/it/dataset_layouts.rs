//! Shards of every layout read back with parquet's own Arrow reader: the
//! column types are exactly docs/dataset.md's, the Hugging Face features sit in the
//! Arrow schema metadata (and Parquet's), row groups hold 100 rows, every
//! column is ZSTD, rows come back in push order with their images, and the
//! bytes are the same on a second run.

use crate::dataset_common;

use std::sync::Arc;

use arrow::array::{Array, AsArray, RecordBatch};
use arrow::datatypes::{DataType, Field, Fields, Int64Type};
use dataset_common::{entries, open, samples};
use parquet::basic::Compression;
use pigeon::dataset::layout::{HF_METADATA_KEY, prompt_parts};
use pigeon::dataset::{CorpusWriter, Layout, Split, WriterOptions};
use pigeon::reward::answer::parse_answer;

fn nullable(name: &str, t: DataType) -> Field {
    Field::new(name, t, true)
}

fn list(t: DataType) -> DataType {
    DataType::List(Arc::new(Field::new("item", t, true)))
}

fn s(name: &str) -> Field {
    nullable(name, DataType::Utf8)
}

/// docs/dataset.md's image type, spelled out independently of the writer.
fn images_type() -> DataType {
    list(DataType::Struct(Fields::from(vec![
        nullable("bytes", DataType::Binary),
        nullable("path", DataType::Utf8),
    ])))
}

fn ids() -> Vec<Field> {
    vec![
        s("sample_id"),
        s("task"),
        s("scene_id"),
        s("episode_id"),
        nullable("step", DataType::Int64),
        s("goal"),
        s("meta"),
    ]
}

fn expected_fields(layout: Layout) -> Vec<Field> {
    match layout {
        Layout::EasyR1 => [vec![s("prompt"), s("answer"), nullable("images", images_type())], ids()].concat(),
        Layout::Verl => vec![
            s("data_source"),
            nullable(
                "prompt",
                list(DataType::Struct(Fields::from(vec![s("role"), s("content")]))),
            ),
            nullable("images", images_type()),
            s("ability"),
            nullable(
                "reward_model",
                DataType::Struct(Fields::from(vec![s("style"), s("ground_truth")])),
            ),
            nullable("extra_info", DataType::Struct(Fields::from(ids()))),
        ],
        Layout::Trl => {
            let part = DataType::Struct(Fields::from(vec![s("type"), s("text")]));
            let message = DataType::Struct(Fields::from(vec![s("role"), nullable("content", list(part))]));
            [
                vec![
                    nullable("prompt", list(message)),
                    s("answer"),
                    nullable("images", images_type()),
                ],
                ids(),
            ]
            .concat()
        }
    }
}

fn write(dir: &std::path::Path, layout: Layout, n: u32, m: u32) -> pigeon::dataset::CorpusOutput {
    let options = WriterOptions {
        layout,
        rows_per_shard: 1000,
        row_group_rows: 100,
        ..WriterOptions::default()
    };
    let mut writer = CorpusWriter::create(dir, options).unwrap();
    for sample in samples(n, m) {
        writer.push(sample).unwrap();
    }
    writer.finish().unwrap()
}

fn batches(path: &std::path::Path) -> Vec<RecordBatch> {
    open(path).build().unwrap().map(|b| b.unwrap()).collect()
}

#[test]
fn dataset_layouts_have_spec_types_metadata_and_row_groups() {
    for layout in Layout::ALL {
        let dir = tempfile::tempdir().unwrap();
        let out = write(dir.path(), layout, 250, 30);
        assert_eq!(entries(&dir.path().join("train")), vec!["part-00000.parquet"]);
        assert_eq!(entries(&dir.path().join("val")), vec!["part-00000.parquet"]);
        assert_eq!(out.shards.len(), 2);
        let path = dir.path().join("train/part-00000.parquet");
        let builder = open(&path);
        let schema = builder.schema().clone();
        let fields: Vec<Field> = schema.fields().iter().map(|f| f.as_ref().clone()).collect();
        assert_eq!(fields, expected_fields(layout), "{layout}");
        let features: serde_json::Value = serde_json::from_str(&schema.metadata()[HF_METADATA_KEY]).unwrap();
        let features = &features["info"]["features"];
        assert_eq!(features["images"], serde_json::json!([{"_type": "Image"}]), "{layout}");
        assert_eq!(features.as_object().unwrap().len(), fields.len());
        let meta = builder.metadata();
        let kv = meta.file_metadata().key_value_metadata().unwrap();
        assert!(
            kv.iter().any(|k| k.key == HF_METADATA_KEY),
            "parquet key-value metadata too"
        );
        let groups: Vec<i64> = meta.row_groups().iter().map(|g| g.num_rows()).collect();
        assert_eq!(groups, vec![100, 100, 50], "{layout}");
        for g in meta.row_groups() {
            for c in g.columns() {
                assert!(matches!(c.compression(), Compression::ZSTD(_)), "{}", c.column_path());
                if c.column_path().string() == "images.list.item.bytes" {
                    assert!(
                        c.dictionary_page_offset().is_none(),
                        "image bytes are not dictionary-encoded"
                    );
                }
            }
        }
    }
}

#[test]
fn dataset_layouts_keep_rows_in_order_with_their_images() {
    let rows = samples(250, 30);
    for layout in Layout::ALL {
        let dir = tempfile::tempdir().unwrap();
        write(dir.path(), layout, 250, 30);
        for (split, file) in [
            (Split::Train, "train/part-00000.parquet"),
            (Split::Val, "val/part-00000.parquet"),
        ] {
            let expected: Vec<_> = rows.iter().filter(|r| r.split == split).collect();
            let mut seen = 0;
            for batch in batches(&dir.path().join(file)) {
                let cols = arrow::array::StructArray::from(batch.clone());
                let ids = match layout {
                    Layout::Verl => cols.column_by_name("extra_info").unwrap().as_struct().clone(),
                    _ => cols.clone(),
                };
                let sample_ids = ids.column_by_name("sample_id").unwrap().as_string::<i32>();
                let steps = ids.column_by_name("step").unwrap().as_primitive::<Int64Type>();
                let images = cols.column_by_name("images").unwrap().as_list::<i32>();
                for i in 0..batch.num_rows() {
                    let want = expected[seen];
                    assert_eq!(sample_ids.value(i), want.sample_id);
                    assert_eq!(steps.value(i), i64::from(want.step));
                    let imgs = images.value(i);
                    let imgs = imgs.as_struct();
                    assert_eq!(imgs.len(), want.images.len());
                    let bytes = imgs.column_by_name("bytes").unwrap().as_binary::<i32>();
                    let paths = imgs.column_by_name("path").unwrap().as_string::<i32>();
                    for k in 0..imgs.len() {
                        let decoded = image::load_from_memory(bytes.value(k)).unwrap().to_rgb8();
                        assert_eq!(decoded.dimensions(), want.images[k].dimensions());
                        assert_eq!(paths.value(k), format!("{}_{k}.jpg", want.sample_id));
                    }
                    check_prompt_and_answer(layout, &cols, i, want);
                    seen += 1;
                }
            }
            assert_eq!(seen, expected.len());
        }
    }
}

fn check_prompt_and_answer(layout: Layout, cols: &arrow::array::StructArray, i: usize, want: &pigeon::dataset::Sample) {
    match layout {
        Layout::EasyR1 => {
            let prompt = cols.column_by_name("prompt").unwrap().as_string::<i32>();
            assert_eq!(prompt.value(i), want.prompt);
            let answer = cols.column_by_name("answer").unwrap().as_string::<i32>();
            assert_eq!(parse_answer(answer.value(i)).unwrap().task(), want.task);
        }
        Layout::Verl => {
            let source = cols.column_by_name("data_source").unwrap().as_string::<i32>();
            assert_eq!(source.value(i), format!("pigeon/{}", want.task));
            let messages = cols.column_by_name("prompt").unwrap().as_list::<i32>().value(i);
            let messages = messages.as_struct();
            assert_eq!(messages.len(), 1);
            assert_eq!(
                messages.column_by_name("role").unwrap().as_string::<i32>().value(0),
                "user"
            );
            assert_eq!(
                messages.column_by_name("content").unwrap().as_string::<i32>().value(0),
                want.prompt
            );
            let reward = cols.column_by_name("reward_model").unwrap().as_struct();
            assert_eq!(
                reward.column_by_name("style").unwrap().as_string::<i32>().value(i),
                "rule"
            );
            let truth = reward.column_by_name("ground_truth").unwrap().as_string::<i32>();
            assert_eq!(truth.value(i), want.answer);
        }
        Layout::Trl => {
            let messages = cols.column_by_name("prompt").unwrap().as_list::<i32>().value(i);
            let messages = messages.as_struct();
            let parts = messages.column_by_name("content").unwrap().as_list::<i32>().value(0);
            let parts = parts.as_struct();
            let types = parts.column_by_name("type").unwrap().as_string::<i32>();
            let texts = parts.column_by_name("text").unwrap().as_string::<i32>();
            let expected = prompt_parts(&want.prompt);
            assert_eq!(parts.len(), expected.len());
            let mut rebuilt = String::new();
            for p in 0..parts.len() {
                match types.value(p) {
                    "image" => {
                        assert!(texts.is_null(p), "image parts carry no text");
                        rebuilt.push_str("<image>");
                    }
                    "text" => rebuilt.push_str(texts.value(p)),
                    other => panic!("part type {other}"),
                }
            }
            assert_eq!(rebuilt, want.prompt, "parts in image order spell the prompt");
            let answer = cols.column_by_name("answer").unwrap().as_string::<i32>();
            assert_eq!(answer.value(i), want.answer);
        }
    }
}

#[test]
fn dataset_layouts_are_deterministic_bytes() {
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    let first = write(a.path(), Layout::EasyR1, 120, 10);
    let second = write(b.path(), Layout::EasyR1, 120, 10);
    assert_eq!(first.shards, second.shards, "same samples, same shards and checksums");
    for s in &first.shards {
        assert_eq!(
            std::fs::read(a.path().join(&s.file)).unwrap(),
            std::fs::read(b.path().join(&s.file)).unwrap()
        );
    }
}
