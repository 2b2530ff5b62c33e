//! Scene arguments, the one parser for every command that takes a scene
//! (`scene stats|bev|distance`, `sim render|walk|sheet`, `episodes`,
//! `bench render --scene`): native scene JSON files, directories of them,
//! or procedural seeds (`procedural:SEED` or `procedural:START..END`, END
//! exclusive).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};

use crate::scene::procedural::{ProceduralConfig, try_generate};
use crate::scene::{Scene, native};

/// One scene to load, and the string that reloads it (`scene_path` in
/// episode files).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SceneRef {
    File(PathBuf),
    Procedural(u64),
}

impl SceneRef {
    /// The string episode files record: the file path as given, or
    /// `procedural:SEED`.
    pub fn label(&self) -> String {
        match self {
            SceneRef::File(p) => p.display().to_string(),
            SceneRef::Procedural(seed) => format!("procedural:{seed}"),
        }
    }

    /// Load (or generate) the scene.
    pub fn load(&self) -> Result<Scene> {
        match self {
            // A path that does not exist may be a mistyped `procedural:`.
            SceneRef::File(p) if !p.exists() => native::load(p).with_context(|| {
                format!(
                    "scene '{}' (a scene argument is a native scene file, a directory of them, or procedural:SEED[..END])",
                    p.display()
                )
            }),
            SceneRef::File(p) => Ok(native::load(p)?),
            SceneRef::Procedural(seed) => try_generate(*seed, &ProceduralConfig::default())
                .with_context(|| format!("generating procedural:{seed}")),
        }
    }
}

/// Load (or generate) the one scene `arg` names: a file or `procedural:SEED`.
pub fn load_scene(arg: &str) -> Result<Scene> {
    single_scene(arg)?.load()
}

/// Parse one scene argument that names a single scene (a file or
/// `procedural:SEED`).
pub fn single_scene(arg: &str) -> Result<SceneRef> {
    let refs = expand(arg)?;
    match refs.as_slice() {
        [one] => Ok(one.clone()),
        _ => bail!("'{arg}' names {} scenes; this command takes one", refs.len()),
    }
}

/// Expand scene arguments in order: a file is itself, a directory is its
/// `*.json` files sorted by name, `procedural:A..B` is seeds A to B-1.
pub fn expand_all(args: &[String]) -> Result<Vec<SceneRef>> {
    let mut out = Vec::new();
    for arg in args {
        out.extend(expand(arg)?);
    }
    if out.is_empty() {
        bail!("no scenes given (the arguments name no scene files)");
    }
    Ok(out)
}

fn expand(arg: &str) -> Result<Vec<SceneRef>> {
    if let Some(spec) = arg.strip_prefix("procedural:") {
        let seed = |s: &str| -> Result<u64> {
            s.trim()
                .parse()
                .with_context(|| format!("scene '{arg}': '{s}' is not a seed (an integer)"))
        };
        return Ok(match spec.split_once("..") {
            Some((a, b)) => {
                let (a, b) = (seed(a)?, seed(b)?);
                if a >= b {
                    bail!("scene '{arg}': empty seed range (END is exclusive: procedural:0..10 is seeds 0 to 9)");
                }
                if b - a > 1_000_000 {
                    bail!("scene '{arg}': more than a million seeds");
                }
                (a..b).map(SceneRef::Procedural).collect()
            }
            None => vec![SceneRef::Procedural(seed(spec)?)],
        });
    }
    let path = Path::new(arg);
    if path.is_dir() {
        let mut files: Vec<PathBuf> = std::fs::read_dir(path)
            .with_context(|| format!("reading scene directory {}", path.display()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.is_file() && p.extension().is_some_and(|e| e == "json"))
            .collect();
        files.sort();
        if files.is_empty() {
            bail!("scene directory {} holds no *.json files", path.display());
        }
        return Ok(files.into_iter().map(SceneRef::File).collect());
    }
    // A missing file is left to the loader, whose error names the file and
    // the OS error (and `SceneRef::load` the forms a scene argument takes).
    if path.exists() && !path.is_file() {
        bail!("scene '{arg}' is neither a file, a directory nor procedural:SEED[..END]");
    }
    Ok(vec![SceneRef::File(path.to_path_buf())])
}
