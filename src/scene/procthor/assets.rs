//! ProcTHOR's asset database (`asset-database.json`): the size and type of
//! every asset a house can name.
//!
//! The file is `{objectType: [asset, ...]}` with 1,653 assets (1.5 MB). It is
//! parsed once per run and indexed by `assetId`, so importing a whole
//! ProcTHOR-10K split costs one parse.

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

use serde::Deserialize;

/// Environment variable naming the asset database file.
pub const ASSET_DB_ENV: &str = "PIGEON_PROCTHOR_ASSET_DB";

/// How to get the database when it cannot be found; part of every locate error.
pub const ASSET_DB_HINT: &str = "install it with `pip install --no-deps procthor==0.0.1.dev2` \
(the wheel ships procthor/databases/asset-database.json), or pass --asset-db FILE, \
or set PIGEON_PROCTHOR_ASSET_DB=FILE";

/// One asset: its type and full bounding-box extents in its own Unity frame
/// (x width, y height, z depth), metres.
#[derive(Debug, Clone, PartialEq)]
pub struct Asset {
    pub object_type: String,
    pub extents: [f64; 3],
}

/// The asset database, indexed by `assetId`.
#[derive(Debug, Clone)]
pub struct AssetDb {
    path: PathBuf,
    assets: HashMap<String, Asset>,
    /// Every object type some asset has (lower case), to tell a type in an
    /// object id (`Fridge|2|1`) from another prefix (`small|4|5`).
    types: HashSet<String>,
}

/// The asset database could not be found or read.
#[derive(Debug, thiserror::Error)]
pub enum AssetDbError {
    #[error("ProcTHOR asset database not found (tried: {tried}); {hint}", hint = ASSET_DB_HINT)]
    NotFound { tried: String },
    #[error("{path}: cannot read the ProcTHOR asset database")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{path}: not a ProcTHOR asset database: {field}: {message}")]
    Format {
        path: PathBuf,
        field: String,
        message: String,
    },
}

#[derive(Deserialize)]
struct RawAsset {
    #[serde(rename = "assetId")]
    asset_id: String,
    #[serde(rename = "boundingBox")]
    bounding_box: RawExtents,
    #[serde(rename = "objectType", default)]
    object_type: Option<String>,
}

#[derive(Deserialize)]
struct RawExtents {
    x: f64,
    y: f64,
    z: f64,
}

impl AssetDb {
    /// Read and index the database at `path`.
    pub fn load(path: &Path) -> Result<AssetDb, AssetDbError> {
        let bytes = std::fs::read(path).map_err(|source| AssetDbError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        AssetDb::from_slice(&bytes, path)
    }

    /// Index a database already in memory; `path` is only used in messages.
    pub fn from_slice(bytes: &[u8], path: &Path) -> Result<AssetDb, AssetDbError> {
        let format = |field: String, message: String| AssetDbError::Format {
            path: path.to_path_buf(),
            field,
            message,
        };
        let mut de = serde_json::Deserializer::from_slice(bytes);
        let by_type: HashMap<String, Vec<RawAsset>> = serde_path_to_error::deserialize(&mut de)
            .map_err(|e| format(e.path().to_string(), e.inner().to_string()))?;
        let mut assets = HashMap::with_capacity(by_type.values().map(Vec::len).sum());
        for (group_type, group) in by_type {
            for (i, raw) in group.into_iter().enumerate() {
                let e = &raw.bounding_box;
                if ![e.x, e.y, e.z].iter().all(|v| v.is_finite() && *v >= 0.0) {
                    return Err(format(
                        format!("{group_type}[{i}].boundingBox"),
                        format!("asset '{}' has a negative or non-finite extent", raw.asset_id),
                    ));
                }
                let asset = Asset {
                    object_type: raw.object_type.unwrap_or_else(|| group_type.clone()),
                    extents: [e.x, e.y, e.z],
                };
                assets.insert(raw.asset_id, asset);
            }
        }
        if assets.is_empty() {
            return Err(format("(top level)".into(), "holds no assets".into()));
        }
        let types = assets
            .values()
            .map(|a| a.object_type.trim().to_ascii_lowercase())
            .collect();
        Ok(AssetDb {
            path: path.to_path_buf(),
            assets,
            types,
        })
    }

    /// The asset named `asset_id`, if the database has it.
    pub fn get(&self, asset_id: &str) -> Option<&Asset> {
        self.assets.get(asset_id)
    }

    /// Whether some asset has the object type `name` (case does not matter).
    pub fn knows_type(&self, name: &str) -> bool {
        self.types.contains(&name.trim().to_ascii_lowercase())
    }

    /// Number of assets indexed.
    pub fn len(&self) -> usize {
        self.assets.len()
    }

    /// Whether the database holds no asset (never true for a loaded one).
    pub fn is_empty(&self) -> bool {
        self.assets.is_empty()
    }

    /// The file the database was read from.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// Find the asset database: `explicit` (from `--asset-db`) first, then the
/// `PIGEON_PROCTHOR_ASSET_DB` variable, then the PyPI package `procthor` as
/// the `python3` on PATH sees it, then the site-packages of an active
/// virtualenv or of `./.venv`.
pub fn locate(explicit: Option<&Path>) -> Result<PathBuf, AssetDbError> {
    if let Some(path) = explicit {
        return Ok(path.to_path_buf());
    }
    if let Some(value) = std::env::var_os(ASSET_DB_ENV).filter(|v| !v.is_empty()) {
        return Ok(PathBuf::from(value));
    }
    let mut tried = vec![format!("--asset-db, ${ASSET_DB_ENV}")];
    for python in ["python3", "python"] {
        if let Some(dir) = procthor_dir_from_python(python) {
            let candidate = dir.join("databases").join("asset-database.json");
            if candidate.is_file() {
                return Ok(candidate);
            }
            tried.push(candidate.display().to_string());
        } else {
            tried.push(format!("`{python} -c 'import procthor'`"));
        }
    }
    let mut venvs: Vec<PathBuf> = std::env::var_os("VIRTUAL_ENV").map(PathBuf::from).into_iter().collect();
    venvs.push(PathBuf::from(".venv"));
    for venv in venvs {
        let lib = venv.join("lib");
        let Ok(entries) = std::fs::read_dir(&lib) else {
            tried.push(format!("{}/python*/site-packages", lib.display()));
            continue;
        };
        for entry in entries.flatten() {
            let candidate = entry
                .path()
                .join("site-packages/procthor/databases/asset-database.json");
            if candidate.is_file() {
                return Ok(candidate);
            }
            tried.push(candidate.display().to_string());
        }
    }
    Err(AssetDbError::NotFound {
        tried: tried.join(", "),
    })
}

/// The directory of the `procthor` package as `python` imports it, if it does.
fn procthor_dir_from_python(python: &str) -> Option<PathBuf> {
    let output = std::process::Command::new(python)
        .args(["-c", "import os, procthor; print(os.path.dirname(procthor.__file__))"])
        .stdin(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .output()
        .ok()?;
    if !output.status.success() {
        return None;
    }
    let dir = String::from_utf8(output.stdout).ok()?;
    let dir = dir.trim();
    (!dir.is_empty()).then(|| PathBuf::from(dir))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn indexes_assets_by_id_and_falls_back_to_the_group_type() {
        let json = br#"{"Bed":[{"assetId":"Bed_1","boundingBox":{"x":1.5,"y":0.9,"z":2.1},"objectType":"Bed"}],
                        "Chair":[{"assetId":"Chair_1","boundingBox":{"x":0.5,"y":0.9,"z":0.5}}]}"#;
        let db = AssetDb::from_slice(json, Path::new("db.json")).unwrap();
        assert_eq!(db.len(), 2);
        assert_eq!(db.get("Bed_1").unwrap().extents, [1.5, 0.9, 2.1]);
        assert_eq!(db.get("Chair_1").unwrap().object_type, "Chair");
        assert!(db.get("Sofa_1").is_none());
    }

    #[test]
    fn a_malformed_database_names_the_field() {
        let json = br#"{"Bed":[{"assetId":"Bed_1","boundingBox":{"x":1.5,"y":0.9}}]}"#;
        let err = AssetDb::from_slice(json, Path::new("db.json")).unwrap_err().to_string();
        assert!(err.contains("db.json") && err.contains("Bed[0].boundingBox"), "{err}");
    }
}
