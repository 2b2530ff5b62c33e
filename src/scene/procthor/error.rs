//! Import errors: every one names the file, the house and the field.

use std::fmt;

/// Which house of a file: its position (0-based line of a `.jsonl.gz`, 0 for
/// a single `.json`) and, once known, its scene id.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct HouseRef {
    pub index: usize,
    pub id: Option<String>,
}

impl fmt::Display for HouseRef {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.id {
            Some(id) => write!(f, "house #{} ('{id}')", self.index),
            None => write!(f, "house #{}", self.index),
        }
    }
}

/// A problem with one field of a house, before it is tied to a file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldError {
    /// Path of the field in the house JSON, e.g. `objects[2].children[0].assetId`.
    pub field: String,
    pub message: String,
}

impl FieldError {
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> FieldError {
        FieldError {
            field: field.into(),
            message: message.into(),
        }
    }
}

/// Why a ProcTHOR file or house could not be imported.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    /// The file itself could not be read (missing, not gzip, not UTF-8, ...).
    #[error("{file}: {message}")]
    File { file: String, message: String },
    /// One house is malformed; the others of the file may still load.
    #[error("{file}: {house}: {field}: {message}")]
    House {
        file: String,
        house: HouseRef,
        field: String,
        message: String,
    },
}

impl ImportError {
    pub(crate) fn house(file: &str, house: HouseRef, err: FieldError) -> ImportError {
        ImportError::House {
            file: file.to_string(),
            house,
            field: err.field,
            message: err.message,
        }
    }

    /// Whether this error concerns a single house (so `--keep-going` may skip it).
    pub fn is_house_error(&self) -> bool {
        matches!(self, ImportError::House { .. })
    }
}
