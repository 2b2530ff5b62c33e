//! Errors from reading, writing and checking scenes.
//!
//! Every error names where it happened (the file, or the scene id for a scene
//! built in memory) and, for bad content, the JSON field path or the item and
//! field, so a user can fix the file without guessing.

use std::fmt;
use std::path::PathBuf;

/// One structural problem found by [`crate::scene::validate`]: which item
/// (e.g. `floors[0].rooms[2] (f0_r2)`), which of its fields, and what is wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct Issue {
    pub item: String,
    pub field: String,
    pub message: String,
}

impl fmt::Display for Issue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: field `{}`: {}", self.item, self.field, self.message)
    }
}

/// Everything [`crate::scene::validate`] found wrong with one scene.
#[derive(Debug, Clone, PartialEq)]
pub struct ValidationError {
    pub issues: Vec<Issue>,
}

impl fmt::Display for ValidationError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} problem(s)", self.issues.len())?;
        for issue in self.issues.iter().take(20) {
            write!(f, "\n  - {issue}")?;
        }
        if self.issues.len() > 20 {
            write!(f, "\n  - ... and {} more", self.issues.len() - 20)?;
        }
        Ok(())
    }
}

impl std::error::Error for ValidationError {}

/// Why a scene could not be read, written or accepted.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file could not be read or written.
    #[error("{}: {action}", path.display())]
    Io {
        path: PathBuf,
        action: &'static str,
        #[source]
        source: std::io::Error,
    },
    /// The text is not a scene: bad JSON, a missing or unknown field, a wrong
    /// type. `field` is the JSON path (e.g. `floors[0].rooms[1].polygon`).
    #[error("{origin}: at `{field}` (line {line}, column {column}): {message}")]
    Parse {
        origin: String,
        field: String,
        line: usize,
        column: usize,
        message: String,
    },
    /// The file was written by a newer pigeon than this one.
    #[error("{origin}: field `format_version`: version {found} is newer than this pigeon reads (up to {known})")]
    UnsupportedVersion { origin: String, found: u64, known: u32 },
    /// The scene parsed but is not structurally sound.
    #[error("{origin}: invalid scene: {error}")]
    Invalid { origin: String, error: ValidationError },
    /// The scene holds a number JSON cannot carry (NaN or infinity).
    #[error("{origin}: field `{field}`: {value} cannot be written as JSON")]
    NonFinite { origin: String, field: String, value: f32 },
}
