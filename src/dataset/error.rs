//! What can go wrong while writing or reading a corpus, each error naming
//! the file, sample or field at fault so the message alone points at the fix.

use std::path::{Path, PathBuf};

/// An error of the dataset writer, manifest or shard reader.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// A file system operation failed (create, write, sync, rename, read).
    /// The cause is part of the message and not a `source()`, so a `{:#}`
    /// chain says it once.
    #[error("{}: {action}: {cause}", path.display())]
    Io {
        path: PathBuf,
        action: &'static str,
        cause: std::io::Error,
    },
    /// The Parquet encoder or decoder failed on a shard. Parquet's own
    /// message already holds its inner error (`External: ...`) and its
    /// `source()` repeats it, so the cause is kept in the message only.
    #[error("{}: parquet: {cause}", path.display())]
    Parquet {
        path: PathBuf,
        cause: parquet::errors::ParquetError,
    },
    /// Building or reading Arrow arrays failed (a bug or a foreign file).
    #[error("arrow: {0}")]
    Arrow(#[from] arrow::error::ArrowError),
    /// A sample handed to the writer breaks a rule of docs/rewards.md or docs/dataset.md.
    #[error("sample `{sample_id}`: field `{field}`: {message}")]
    Sample {
        sample_id: String,
        field: String,
        message: String,
    },
    /// The manifest is unreadable or inconsistent.
    #[error("{}: {message}", path.display())]
    Manifest { path: PathBuf, message: String },
    /// Manifests that cannot be joined into one corpus.
    #[error("cannot merge manifests: {0}")]
    Merge(String),
    /// The writer failed earlier and refuses to go on (its shard was discarded).
    #[error("the shard writer failed earlier and was stopped (no partial shard was kept)")]
    Poisoned,
}

impl DatasetError {
    pub(crate) fn io(path: &Path, action: &'static str, source: std::io::Error) -> Self {
        DatasetError::Io {
            path: path.to_path_buf(),
            action,
            cause: source,
        }
    }

    pub(crate) fn parquet(path: &Path, source: parquet::errors::ParquetError) -> Self {
        DatasetError::Parquet {
            path: path.to_path_buf(),
            cause: source,
        }
    }

    pub(crate) fn sample(sample_id: &str, field: impl Into<String>, message: impl Into<String>) -> Self {
        DatasetError::Sample {
            sample_id: sample_id.to_string(),
            field: field.into(),
            message: message.into(),
        }
    }
}
