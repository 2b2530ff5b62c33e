//! ProcTHOR import: house JSON (schema "1.0.0") and ProcTHOR-10K style
//! `*.jsonl.gz` files to our [`Scene`]s, with object sizes from ProcTHOR's
//! asset database.
//!
//! Load the [`AssetDb`] once, stream the houses of a file with
//! [`HouseReader`], and convert each with [`import_house`]; [`import_file`]
//! does all three for callers that want every house or the first error.
//! Each house becomes one floor at elevation 0 whose ceiling height is its
//! tallest wall (ProcTHOR houses have one storey and no stairs).

mod assets;
mod convert;
mod error;
mod polygon;
mod reader;
mod schema;
mod walls;

use std::path::Path;

pub use assets::{ASSET_DB_ENV, ASSET_DB_HINT, Asset, AssetDb, AssetDbError, locate as locate_asset_db};
pub use convert::typed_id_prefix;
pub use error::{FieldError, HouseRef, ImportError};
pub use reader::{HouseReader, HouseText};
pub use walls::WALL_THICKNESS;

use crate::scene::model::{Scene, SceneSource};
use schema::House;

/// The ProcTHOR house schema this importer reads (`metadata.schema`).
pub const SUPPORTED_SCHEMA: &str = "1.0.0";

/// Convert one house text from `reader`'s file into a scene.
///
/// The scene id is the house's own `id` when it has one, else the file's stem
/// for a single `.json`, else `<stem>-<index>` for a line of a `.jsonl(.gz)`.
pub fn import_house(reader: &HouseReader, house: &HouseText, assets: &AssetDb) -> Result<Scene, ImportError> {
    import_house_text(reader.file(), reader.is_single_house(), house, assets)
}

/// [`import_house`] without a reader: `file` is the name used in the scene's
/// source and in messages, `single` whether the file holds one house.
pub fn import_house_text(file: &str, single: bool, house: &HouseText, assets: &AssetDb) -> Result<Scene, ImportError> {
    let stem = file_stem(file);
    let default_id = if single {
        stem.clone()
    } else {
        format!("{stem}-{}", house.index)
    };
    let mut reference = HouseRef {
        index: house.index,
        id: Some(default_id.clone()),
    };
    let parsed = parse(&house.text)
        .map_err(|e| if single { e } else { line_hint(e) })
        .map_err(|e| ImportError::house(file, reference.clone(), e))?;
    let (id, source_house) = match parsed.id.as_deref().map(str::trim).filter(|s| !s.is_empty()) {
        Some(own) => (sanitise_id(own), own.to_string()),
        None if single => (default_id, "0".to_string()),
        None => (default_id, house.index.to_string()),
    };
    reference.id = Some(id.clone());
    let source = SceneSource::Procthor {
        file: Path::new(file)
            .file_name()
            .map_or_else(|| file.to_string(), |n| n.to_string_lossy().into_owned()),
        house: source_house,
    };
    convert::convert_house(&parsed, assets, id, source).map_err(|e| ImportError::house(file, reference, e))
}

/// Every house of `path`, stopping at the first error.
pub fn import_file(path: &Path, assets: &AssetDb) -> Result<Vec<Scene>, ImportError> {
    let reader = HouseReader::open(path)?;
    let single = reader.is_single_house();
    let file = reader.file().to_string();
    reader
        .map(|house| import_house_text(&file, single, &house?, assets))
        .collect()
}

/// A line of a `.jsonl(.gz)` that ends inside its JSON value is most likely
/// the first line of a pretty-printed house in a file named for lines: say
/// what the format wants rather than only where the text ran out.
fn line_hint(mut e: FieldError) -> FieldError {
    if e.message.starts_with("EOF while parsing") {
        e.field = "(line)".to_string();
        e.message = format!(
            "{}: each line of a .jsonl or .jsonl.gz file must hold one whole house as one JSON object \
             (a single pretty-printed house belongs in a .json file)",
            e.message
        );
    }
    e
}

fn parse(text: &str) -> Result<House, FieldError> {
    let mut de = serde_json::Deserializer::from_str(text);
    match serde_path_to_error::deserialize::<_, House>(&mut de) {
        Ok(house) => {
            check_schema(house.metadata.as_ref().and_then(|m| m.schema.as_deref()))?;
            Ok(house)
        }
        Err(err) => {
            // An older schema fails on some field; say so rather than name the field.
            if let Ok(meta) = serde_json::from_str::<SchemaOnly>(text) {
                check_schema(meta.metadata.and_then(|m| m.schema).as_deref())?;
            }
            let field = match err.path().to_string() {
                p if p == "." || p.is_empty() => "(house)".to_string(),
                p => p,
            };
            Err(FieldError::new(field, err.into_inner().to_string()))
        }
    }
}

#[derive(serde::Deserialize)]
struct SchemaOnly {
    #[serde(default)]
    metadata: Option<schema::HouseMetadata>,
}

/// Houses of schema 1.x are read; older ones are refused with the way out.
fn check_schema(schema: Option<&str>) -> Result<(), FieldError> {
    match schema {
        Some(s) if !(s == SUPPORTED_SCHEMA || s.starts_with("1.")) => Err(FieldError::new(
            "metadata.schema",
            format!(
                "is '{s}'; this importer reads schema {SUPPORTED_SCHEMA} (procthor's \
                 utils/upgrade_house_version.py upgrades older houses)"
            ),
        )),
        _ => Ok(()),
    }
}

/// `train.jsonl.gz` -> `train`, `house_1.json` -> `house_1`.
fn file_stem(file: &str) -> String {
    let name = Path::new(file)
        .file_name()
        .map_or_else(|| file.to_string(), |n| n.to_string_lossy().into_owned());
    let mut stem = name.as_str();
    for suffix in [".gz", ".jsonl", ".json"] {
        if let Some(s) = stem.strip_suffix(suffix) {
            stem = s;
        }
    }
    sanitise_id(stem)
}

/// Scene ids become file names: keep letters, digits, `-`, `_` and `.`.
fn sanitise_id(id: &str) -> String {
    let s: String = id
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.') {
                c
            } else {
                '_'
            }
        })
        .collect();
    if s.is_empty() || s.starts_with('.') {
        format!("house{s}")
    } else {
        s
    }
}
