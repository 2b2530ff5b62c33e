//! Reading shards back, in any layout, as the rows a checker looks at: the
//! ids, the answer, how many images the prompt asks for, and the image bytes.
//!
//! `pigeon validate` reads every row this way; a resumed collection reads
//! the statistics of its finished shards ([`shard_stats`]).

use std::fs::File;
use std::path::{Path, PathBuf};

use arrow::array::{Array, AsArray, RecordBatch, StructArray};
use arrow::datatypes::{Int64Type, SchemaRef};
use parquet::arrow::arrow_reader::{ParquetRecordBatchReader, ParquetRecordBatchReaderBuilder};

use super::error::DatasetError;
use super::layout::{Layout, VERL_ABILITY, VERL_REWARD_STYLE, verl_data_source_name};
use super::sample::{IMAGE_TAG, Split};
use super::stats::CorpusStats;
use crate::reward::answer::parse_answer;

/// Rows read per batch.
const BATCH_ROWS: usize = 100;

/// A row's image bytes: `None` for a null list, a `None` entry for null bytes.
pub type RowImages = Option<Vec<Option<Vec<u8>>>>;

/// One row of a shard as a checker sees it. A `None` is a null (or missing)
/// value in the file.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ShardRow {
    pub sample_id: Option<String>,
    pub task: Option<String>,
    pub scene_id: Option<String>,
    pub episode_id: Option<String>,
    pub step: Option<i64>,
    pub goal: Option<String>,
    pub meta: Option<String>,
    /// The target JSON (`answer`, or verl's `reward_model.ground_truth`).
    pub answer: Option<String>,
    /// The prompt's image slots: `<image>` tags (EasyR1, verl) or image
    /// parts (TRL).
    pub prompt_images: Option<usize>,
    /// The prompt as one text with an `<image>` tag where each image goes,
    /// whatever the layout (verl's message content; TRL's parts joined,
    /// an image part as a tag): what a model is asked (`pigeon eval offline`).
    pub prompt: Option<String>,
    /// `images[k].bytes` of each image; `None` for a null list.
    pub images: RowImages,
    /// Layout rules the row breaks, as (field, message).
    pub layout_problems: Vec<(String, String)>,
}

/// An open shard.
pub struct ShardReader {
    path: PathBuf,
    layout: Layout,
    reader: ParquetRecordBatchReader,
    /// The Arrow schema stored in the file (its metadata included).
    pub schema: SchemaRef,
    /// Rows of each row group, in order.
    pub row_groups: Vec<i64>,
    /// Rows in the file, from its footer.
    pub num_rows: i64,
}

impl ShardReader {
    /// Open a shard written in `layout`.
    pub fn open(path: &Path, layout: Layout) -> Result<ShardReader, DatasetError> {
        let file = File::open(path).map_err(|e| DatasetError::io(path, "opening a shard", e))?;
        let builder = ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| DatasetError::parquet(path, e))?;
        let schema = builder.schema().clone();
        let meta = builder.metadata().clone();
        let row_groups = meta.row_groups().iter().map(|g| g.num_rows()).collect();
        let num_rows = meta.file_metadata().num_rows();
        let reader = builder
            .with_batch_size(BATCH_ROWS)
            .build()
            .map_err(|e| DatasetError::parquet(path, e))?;
        Ok(ShardReader {
            path: path.to_path_buf(),
            layout,
            reader,
            schema,
            row_groups,
            num_rows,
        })
    }

    /// Call `f(row_index, row)` for every row, in order. The file's schema
    /// must be its layout's (check [`Self::schema`] first); a batch that
    /// cannot be decoded is an error.
    pub fn for_each_row(self, mut f: impl FnMut(u64, ShardRow)) -> Result<(), DatasetError> {
        let mut index = 0u64;
        for batch in self.reader {
            let batch = batch.map_err(|e| DatasetError::Parquet {
                path: self.path.clone(),
                cause: parquet::errors::ParquetError::General(e.to_string()),
            })?;
            for row in rows_of(&batch, self.layout)? {
                f(index, row);
                index += 1;
            }
        }
        Ok(())
    }
}

/// The statistics of a finished shard's rows (for resuming a collection).
pub fn shard_stats(path: &Path, layout: Layout, split: Split) -> Result<CorpusStats, DatasetError> {
    let mut stats = CorpusStats::default();
    let mut bad = None;
    ShardReader::open(path, layout)?.for_each_row(|i, row| match row.answer.as_deref().map(parse_answer) {
        Some(Ok(answer)) => stats.record(split, &answer, row.images.as_ref().map_or(0, Vec::len)),
        _ if bad.is_none() => bad = Some(i),
        _ => {}
    })?;
    match bad {
        Some(row) => Err(DatasetError::Manifest {
            path: path.to_path_buf(),
            message: format!("row {row}: the answer does not parse; run `pigeon validate`"),
        }),
        None => Ok(stats),
    }
}

fn missing(name: &str) -> DatasetError {
    DatasetError::Arrow(arrow::error::ArrowError::SchemaError(format!(
        "column `{name}` is missing or of another type"
    )))
}

/// Strings of a struct's (or batch's) child, by name.
fn strings_at(columns: &StructArray, name: &str) -> Result<Vec<Option<String>>, DatasetError> {
    let col = columns.column_by_name(name).ok_or_else(|| missing(name))?;
    let s = col.as_string_opt::<i32>().ok_or_else(|| missing(name))?;
    Ok((0..s.len())
        .map(|i| s.is_valid(i).then(|| s.value(i).to_string()))
        .collect())
}

fn ints_at(columns: &StructArray, name: &str) -> Result<Vec<Option<i64>>, DatasetError> {
    let col = columns.column_by_name(name).ok_or_else(|| missing(name))?;
    let a = col.as_primitive_opt::<Int64Type>().ok_or_else(|| missing(name))?;
    Ok((0..a.len()).map(|i| a.is_valid(i).then(|| a.value(i))).collect())
}

fn struct_at<'a>(columns: &'a StructArray, name: &str) -> Result<&'a StructArray, DatasetError> {
    columns
        .column_by_name(name)
        .and_then(|c| c.as_struct_opt())
        .ok_or_else(|| missing(name))
}

fn rows_of(batch: &RecordBatch, layout: Layout) -> Result<Vec<ShardRow>, DatasetError> {
    let top = StructArray::from(batch.clone());
    let n = batch.num_rows();
    let ids = match layout {
        Layout::Verl => struct_at(&top, "extra_info")?,
        Layout::EasyR1 | Layout::Trl => &top,
    };
    let (sample_id, task, scene_id, episode_id, step, goal, meta) = (
        strings_at(ids, "sample_id")?,
        strings_at(ids, "task")?,
        strings_at(ids, "scene_id")?,
        strings_at(ids, "episode_id")?,
        ints_at(ids, "step")?,
        strings_at(ids, "goal")?,
        strings_at(ids, "meta")?,
    );
    let images = image_bytes(&top)?;
    let mut rows: Vec<ShardRow> = (0..n)
        .map(|i| ShardRow {
            sample_id: sample_id[i].clone(),
            task: task[i].clone(),
            scene_id: scene_id[i].clone(),
            episode_id: episode_id[i].clone(),
            step: step[i],
            goal: goal[i].clone(),
            meta: meta[i].clone(),
            images: images[i].clone(),
            ..ShardRow::default()
        })
        .collect();
    match layout {
        Layout::EasyR1 => {
            let prompt = strings_at(&top, "prompt")?;
            let answer = strings_at(&top, "answer")?;
            for (i, row) in rows.iter_mut().enumerate() {
                row.prompt_images = prompt[i].as_deref().map(|p| p.matches(IMAGE_TAG).count());
                row.prompt = prompt[i].clone();
                row.answer = answer[i].clone();
            }
        }
        Layout::Verl => read_verl(&top, &mut rows)?,
        Layout::Trl => {
            let answer = strings_at(&top, "answer")?;
            for (i, row) in rows.iter_mut().enumerate() {
                row.answer = answer[i].clone();
            }
            read_trl_prompts(&top, &mut rows)?;
        }
    }
    Ok(rows)
}

fn image_bytes(top: &StructArray) -> Result<Vec<RowImages>, DatasetError> {
    let list = top
        .column_by_name("images")
        .and_then(|c| c.as_list_opt::<i32>())
        .ok_or_else(|| missing("images"))?;
    (0..list.len())
        .map(|i| {
            if list.is_null(i) {
                return Ok(None);
            }
            let value = list.value(i);
            let structs = value.as_struct_opt().ok_or_else(|| missing("images.item"))?;
            let bytes = structs
                .column_by_name("bytes")
                .and_then(|c| c.as_binary_opt::<i32>())
                .ok_or_else(|| missing("images.item.bytes"))?;
            Ok(Some(
                (0..bytes.len())
                    .map(|k| bytes.is_valid(k).then(|| bytes.value(k).to_vec()))
                    .collect(),
            ))
        })
        .collect()
}

fn read_verl(top: &StructArray, rows: &mut [ShardRow]) -> Result<(), DatasetError> {
    let data_source = strings_at(top, "data_source")?;
    let ability = strings_at(top, "ability")?;
    let reward = struct_at(top, "reward_model")?;
    let style = strings_at(reward, "style")?;
    let truth = strings_at(reward, "ground_truth")?;
    let prompt = top
        .column_by_name("prompt")
        .and_then(|c| c.as_list_opt::<i32>())
        .ok_or_else(|| missing("prompt"))?;
    for (i, row) in rows.iter_mut().enumerate() {
        row.answer = truth[i].clone();
        if style[i].as_deref() != Some(VERL_REWARD_STYLE) {
            row.layout_problems
                .push(("reward_model.style".into(), format!("must be `{VERL_REWARD_STYLE}`")));
        }
        if ability[i].as_deref() != Some(VERL_ABILITY) {
            row.layout_problems
                .push(("ability".into(), format!("must be `{VERL_ABILITY}`")));
        }
        let expected = row.task.as_deref().map(verl_data_source_name);
        if data_source[i].is_none() || data_source[i] != expected {
            row.layout_problems
                .push(("data_source".into(), "must be pigeon/{task} of the row's task".into()));
        }
        if prompt.is_null(i) {
            row.layout_problems.push(("prompt".into(), "is null".into()));
            continue;
        }
        let messages = prompt.value(i);
        let messages = messages.as_struct_opt().ok_or_else(|| missing("prompt.item"))?;
        let roles = strings_at(messages, "role")?;
        let contents = strings_at(messages, "content")?;
        if roles.len() != 1 || roles[0].as_deref() != Some("user") {
            row.layout_problems
                .push(("prompt".into(), "must be one message with role `user`".into()));
        }
        row.prompt_images = Some(contents.iter().flatten().map(|c| c.matches(IMAGE_TAG).count()).sum());
        row.prompt = Some(contents.iter().flatten().map(String::as_str).collect());
    }
    Ok(())
}

fn read_trl_prompts(top: &StructArray, rows: &mut [ShardRow]) -> Result<(), DatasetError> {
    let prompt = top
        .column_by_name("prompt")
        .and_then(|c| c.as_list_opt::<i32>())
        .ok_or_else(|| missing("prompt"))?;
    for (i, row) in rows.iter_mut().enumerate() {
        if prompt.is_null(i) {
            row.layout_problems.push(("prompt".into(), "is null".into()));
            continue;
        }
        let messages = prompt.value(i);
        let messages = messages.as_struct_opt().ok_or_else(|| missing("prompt.item"))?;
        let roles = strings_at(messages, "role")?;
        if roles.len() != 1 || roles[0].as_deref() != Some("user") {
            row.layout_problems
                .push(("prompt".into(), "must be one message with role `user`".into()));
        }
        let content = messages
            .column_by_name("content")
            .and_then(|c| c.as_list_opt::<i32>())
            .ok_or_else(|| missing("prompt.item.content"))?;
        let mut images = 0;
        let mut text_prompt = String::new();
        for m in 0..content.len() {
            if content.is_null(m) {
                row.layout_problems
                    .push((format!("prompt[{m}].content"), "is null".into()));
                continue;
            }
            let parts = content.value(m);
            let parts = parts
                .as_struct_opt()
                .ok_or_else(|| missing("prompt.item.content.item"))?;
            let (types, texts) = (strings_at(parts, "type")?, strings_at(parts, "text")?);
            for (p, (t, text)) in types.iter().zip(&texts).enumerate() {
                let field = format!("prompt[{m}].content[{p}]");
                match (t.as_deref(), text) {
                    (Some("image"), None) => {
                        images += 1;
                        text_prompt.push_str(IMAGE_TAG);
                    }
                    (Some("image"), Some(_)) => row
                        .layout_problems
                        .push((field, "an image part carries no text".into())),
                    (Some("text"), Some(text)) if text.contains(IMAGE_TAG) => row
                        .layout_problems
                        .push((field, format!("TRL does not parse {IMAGE_TAG}; use an image part"))),
                    (Some("text"), Some(text)) => text_prompt.push_str(text),
                    (Some("text"), None) => row.layout_problems.push((field, "a text part needs its text".into())),
                    _ => row
                        .layout_problems
                        .push((field, "type must be `image` or `text`".into())),
                }
            }
        }
        row.prompt_images = Some(images);
        row.prompt = Some(text_prompt);
    }
    Ok(())
}
