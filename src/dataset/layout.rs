//! The three shard layouts (docs/dataset.md) as Arrow schemas, and the rows of each
//! as Arrow record batches.
//!
//! Every layout carries `images` as Hugging Face's `Image` storage type,
//! `list<item: struct<bytes: binary, path: string>>` with every level
//! nullable, and the Hugging Face features of every column in the Arrow
//! schema's metadata under `huggingface`, with the image list in the
//! `[{"_type": "Image"}]` shorthand that `datasets` 3.6 to 5.x all read as a
//! list of images. Without that metadata `datasets` yields dicts, not PIL
//! images.
//!
//! - **EasyR1** (default): flat columns; `prompt` is a string with one
//!   `<image>` per image; `answer` the target JSON; ids and a JSON `meta`.
//! - **verl**: `data_source` (`pigeon/{task}`, so verl's per-source
//!   validation metrics come out per task), `prompt` as a one-message chat
//!   list whose content is the string with `<image>` tags, `images`,
//!   `ability`, `reward_model {style: "rule", ground_truth}` and an
//!   `extra_info` struct with the same fields in every shard.
//! - **TRL**: `prompt` as `[{role: "user", content: [{type, text}]}]`, one
//!   `{type: "image"}` part per image in order and text parts between them
//!   (image parts have a null `text` and no `image` field, which TRL fills);
//!   the EasyR1 columns after `prompt` stay as extra columns, which TRL hands
//!   to reward functions.

use std::collections::HashMap;
use std::sync::Arc;

use arrow::array::{ArrayRef, BinaryArray, Int64Array, ListArray, RecordBatch, StringArray, StructArray};
use arrow::buffer::OffsetBuffer;
use arrow::datatypes::{DataType, Field, FieldRef, Fields, Schema, SchemaRef};
use arrow::error::ArrowError;
use serde::{Deserialize, Serialize};

use super::sample::{EncodedSample, IMAGE_TAG};

/// Key of the Hugging Face features in the Arrow schema metadata (and in
/// Parquet's key-value metadata, for readers that only look there).
pub const HF_METADATA_KEY: &str = "huggingface";

/// verl's `ability` for every row.
pub const VERL_ABILITY: &str = "objectnav";

/// verl's `reward_model.style` for every row: a rule (our scorer), not a model.
pub const VERL_REWARD_STYLE: &str = "rule";

/// Prefix of verl's `data_source`; the task name follows.
pub const VERL_DATA_SOURCE_PREFIX: &str = "pigeon/";

/// Which trainer's column layout a corpus uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Layout {
    #[default]
    #[serde(rename = "easyr1")]
    EasyR1,
    Verl,
    Trl,
}

impl Layout {
    /// Every layout.
    pub const ALL: [Layout; 3] = [Layout::EasyR1, Layout::Verl, Layout::Trl];

    /// The name used in recipes, manifests and on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            Layout::EasyR1 => "easyr1",
            Layout::Verl => "verl",
            Layout::Trl => "trl",
        }
    }

    /// The layout with this name.
    pub fn from_name(name: &str) -> Option<Layout> {
        Layout::ALL.into_iter().find(|l| l.as_str() == name)
    }

    /// The Arrow schema of this layout's shards, Hugging Face features included.
    pub fn schema(self) -> SchemaRef {
        let fields = match self {
            Layout::EasyR1 => {
                let mut f = vec![utf8("prompt"), utf8("answer"), images_field()];
                f.extend(id_fields());
                f
            }
            Layout::Verl => vec![
                utf8("data_source"),
                Field::new("prompt", list_of(DataType::Struct(chat_text_fields())), true),
                images_field(),
                utf8("ability"),
                Field::new("reward_model", DataType::Struct(reward_model_fields()), true),
                Field::new("extra_info", DataType::Struct(Fields::from(id_fields())), true),
            ],
            Layout::Trl => {
                let mut f = vec![
                    Field::new("prompt", list_of(DataType::Struct(chat_parts_fields())), true),
                    utf8("answer"),
                    images_field(),
                ];
                f.extend(id_fields());
                f
            }
        };
        let schema = Schema::new(fields);
        let features = hf_features_json(&schema);
        Arc::new(schema.with_metadata(HashMap::from([(HF_METADATA_KEY.to_string(), features)])))
    }

    /// The rows as one record batch of [`Layout::schema`], in the given order.
    pub fn record_batch(self, rows: &[EncodedSample]) -> Result<RecordBatch, ArrowError> {
        let schema = self.schema();
        let columns: Vec<ArrayRef> = match self {
            Layout::EasyR1 => {
                let mut c = vec![
                    strings(rows.iter().map(|r| r.prompt.as_str())),
                    strings(rows.iter().map(|r| r.answer.as_str())),
                    images_array(rows),
                ];
                c.extend(id_columns(rows));
                c
            }
            Layout::Verl => vec![
                strings(rows.iter().map(|r| verl_data_source_name(r.task.as_str()))),
                verl_prompt(rows),
                images_array(rows),
                strings(rows.iter().map(|_| VERL_ABILITY)),
                Arc::new(StructArray::new(
                    reward_model_fields(),
                    vec![
                        strings(rows.iter().map(|_| VERL_REWARD_STYLE)),
                        strings(rows.iter().map(|r| r.answer.as_str())),
                    ],
                    None,
                )),
                Arc::new(StructArray::new(Fields::from(id_fields()), id_columns(rows), None)),
            ],
            Layout::Trl => {
                let mut c = vec![
                    trl_prompt(rows),
                    strings(rows.iter().map(|r| r.answer.as_str())),
                    images_array(rows),
                ];
                c.extend(id_columns(rows));
                c
            }
        };
        RecordBatch::try_new(schema, columns)
    }
}

impl std::fmt::Display for Layout {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// verl's `data_source` of a row of `task`: `pigeon/{task}`.
pub fn verl_data_source_name(task: &str) -> String {
    format!("{VERL_DATA_SOURCE_PREFIX}{task}")
}

/// One part of a TRL prompt: an image placeholder or a piece of text.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PromptPart<'a> {
    Image,
    Text(&'a str),
}

/// Split a prompt with `<image>` tags into parts, in order: an image part
/// where each tag was, the text between tags verbatim (empty pieces left
/// out), so the parts spell the prompt again.
pub fn prompt_parts(prompt: &str) -> Vec<PromptPart<'_>> {
    let mut parts = Vec::new();
    for (i, chunk) in prompt.split(IMAGE_TAG).enumerate() {
        if i > 0 {
            parts.push(PromptPart::Image);
        }
        if !chunk.is_empty() {
            parts.push(PromptPart::Text(chunk));
        }
    }
    parts
}

/// `{bytes: binary, path: string}`: Hugging Face's `Image` storage struct.
pub fn image_struct_fields() -> Fields {
    Fields::from(vec![
        Field::new("bytes", DataType::Binary, true),
        Field::new("path", DataType::Utf8, true),
    ])
}

fn images_field() -> Field {
    Field::new("images", list_of(DataType::Struct(image_struct_fields())), true)
}

fn list_of(item: DataType) -> DataType {
    DataType::List(Arc::new(Field::new("item", item, true)))
}

fn utf8(name: &str) -> Field {
    Field::new(name, DataType::Utf8, true)
}

/// The identifying columns shared by every layout (verl nests them in `extra_info`).
fn id_fields() -> Vec<Field> {
    vec![
        utf8("sample_id"),
        utf8("task"),
        utf8("scene_id"),
        utf8("episode_id"),
        Field::new("step", DataType::Int64, true),
        utf8("goal"),
        utf8("meta"),
    ]
}

fn chat_text_fields() -> Fields {
    Fields::from(vec![utf8("role"), utf8("content")])
}

fn content_part_fields() -> Fields {
    Fields::from(vec![utf8("type"), utf8("text")])
}

fn chat_parts_fields() -> Fields {
    Fields::from(vec![
        utf8("role"),
        Field::new("content", list_of(DataType::Struct(content_part_fields())), true),
    ])
}

fn reward_model_fields() -> Fields {
    Fields::from(vec![utf8("style"), utf8("ground_truth")])
}

fn strings<S: AsRef<str>>(values: impl Iterator<Item = S>) -> ArrayRef {
    Arc::new(StringArray::from_iter_values(values))
}

fn item_field(list: &DataType) -> FieldRef {
    match list {
        DataType::List(item) => item.clone(),
        other => unreachable!("not a list type: {other}"),
    }
}

fn id_columns(rows: &[EncodedSample]) -> Vec<ArrayRef> {
    vec![
        strings(rows.iter().map(|r| r.sample_id.as_str())),
        strings(rows.iter().map(|r| r.task.as_str())),
        strings(rows.iter().map(|r| r.scene_id.as_str())),
        strings(rows.iter().map(|r| r.episode_id.as_str())),
        Arc::new(Int64Array::from_iter_values(rows.iter().map(|r| i64::from(r.step)))),
        strings(rows.iter().map(|r| r.goal.as_str())),
        strings(rows.iter().map(|r| r.meta.as_str())),
    ]
}

fn images_array(rows: &[EncodedSample]) -> ArrayRef {
    let all = || rows.iter().flat_map(|r| r.images.iter());
    let structs = StructArray::new(
        image_struct_fields(),
        vec![
            Arc::new(BinaryArray::from_iter_values(all().map(|i| i.bytes.as_slice()))),
            strings(all().map(|i| i.path.as_str())),
        ],
        None,
    );
    Arc::new(ListArray::new(
        item_field(images_field().data_type()),
        OffsetBuffer::from_lengths(rows.iter().map(|r| r.images.len())),
        Arc::new(structs),
        None,
    ))
}

fn verl_prompt(rows: &[EncodedSample]) -> ArrayRef {
    let messages = StructArray::new(
        chat_text_fields(),
        vec![
            strings(rows.iter().map(|_| "user")),
            strings(rows.iter().map(|r| r.prompt.as_str())),
        ],
        None,
    );
    Arc::new(ListArray::new(
        item_field(&list_of(DataType::Struct(chat_text_fields()))),
        OffsetBuffer::from_lengths(rows.iter().map(|_| 1)),
        Arc::new(messages),
        None,
    ))
}

fn trl_prompt(rows: &[EncodedSample]) -> ArrayRef {
    let parts: Vec<Vec<PromptPart<'_>>> = rows.iter().map(|r| prompt_parts(&r.prompt)).collect();
    let types = strings(parts.iter().flatten().map(|p| match p {
        PromptPart::Image => "image",
        PromptPart::Text(_) => "text",
    }));
    let texts: ArrayRef = Arc::new(StringArray::from_iter(parts.iter().flatten().map(|p| match p {
        PromptPart::Image => None,
        PromptPart::Text(t) => Some(*t),
    })));
    let part_structs = StructArray::new(content_part_fields(), vec![types, texts], None);
    let content_type = list_of(DataType::Struct(content_part_fields()));
    let content = ListArray::new(
        item_field(&content_type),
        OffsetBuffer::from_lengths(parts.iter().map(Vec::len)),
        Arc::new(part_structs),
        None,
    );
    let messages = StructArray::new(
        chat_parts_fields(),
        vec![strings(rows.iter().map(|_| "user")), Arc::new(content)],
        None,
    );
    Arc::new(ListArray::new(
        item_field(&list_of(DataType::Struct(chat_parts_fields()))),
        OffsetBuffer::from_lengths(rows.iter().map(|_| 1)),
        Arc::new(messages),
        None,
    ))
}

/// The Hugging Face features of a schema as the `huggingface` metadata text:
/// `{"info": {"features": {...}}}`, columns and struct fields in schema order.
///
/// Strings and integers are `Value`s, lists use the `[feature]` shorthand,
/// structs are dicts, and the image struct is `{"_type": "Image"}`.
pub fn hf_features_json(schema: &Schema) -> String {
    let mut out = String::from(r#"{"info":{"features":"#);
    write_struct_feature(schema.fields(), &mut out);
    out.push_str("}}");
    out
}

fn write_struct_feature(fields: &Fields, out: &mut String) {
    out.push('{');
    for (i, f) in fields.iter().enumerate() {
        if i > 0 {
            out.push(',');
        }
        out.push_str(&serde_json::Value::String(f.name().clone()).to_string());
        out.push(':');
        write_feature(f.data_type(), out);
    }
    out.push('}');
}

fn write_feature(data_type: &DataType, out: &mut String) {
    let value = |dtype: &str| format!(r#"{{"dtype":"{dtype}","_type":"Value"}}"#);
    match data_type {
        DataType::Struct(fields) if *fields == image_struct_fields() => out.push_str(r#"{"_type":"Image"}"#),
        DataType::Struct(fields) => write_struct_feature(fields, out),
        DataType::List(item) => {
            out.push('[');
            write_feature(item.data_type(), out);
            out.push(']');
        }
        DataType::Utf8 => out.push_str(&value("string")),
        DataType::Int64 => out.push_str(&value("int64")),
        DataType::Binary => out.push_str(&value("binary")),
        other => unreachable!("no Hugging Face feature for {other} in our layouts"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dataset_layout_features_use_the_image_list_shorthand() {
        let schema = Layout::EasyR1.schema();
        let text = &schema.metadata()[HF_METADATA_KEY];
        let v: serde_json::Value = serde_json::from_str(text).unwrap();
        let features = &v["info"]["features"];
        assert_eq!(features["images"], serde_json::json!([{"_type": "Image"}]));
        assert_eq!(
            features["step"],
            serde_json::json!({"dtype": "int64", "_type": "Value"})
        );
        assert_eq!(features.as_object().unwrap().len(), schema.fields().len());
        // Column order of the text follows the schema.
        assert!(text.starts_with(r#"{"info":{"features":{"prompt":"#), "{text}");
    }

    #[test]
    fn dataset_layout_verl_nests_ids_and_trl_splits_parts() {
        let verl = Layout::Verl.schema();
        let v: serde_json::Value = serde_json::from_str(&verl.metadata()[HF_METADATA_KEY]).unwrap();
        let f = &v["info"]["features"];
        assert_eq!(f["prompt"][0]["content"]["dtype"], "string");
        assert_eq!(f["reward_model"]["ground_truth"]["dtype"], "string");
        assert_eq!(f["extra_info"]["step"]["dtype"], "int64");
        assert_eq!(
            prompt_parts("<image>a<image><image>b"),
            vec![
                PromptPart::Image,
                PromptPart::Text("a"),
                PromptPart::Image,
                PromptPart::Image,
                PromptPart::Text("b")
            ]
        );
        assert_eq!(prompt_parts("no tags"), vec![PromptPart::Text("no tags")]);
    }
}
