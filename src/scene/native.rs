//! The native scene format: the [`Scene`] model as JSON (schema:
//! `schemas/scene.schema.json`).
//!
//! Reading checks the format version and runs [`validate`], so a loaded scene
//! is always structurally sound; writing refuses scenes that would not load
//! back and replaces the target file atomically (temp file + rename), so a
//! crash never leaves half a scene behind. Numbers round-trip exactly: f32s
//! are written in their shortest form and parse back to the same bits.

use std::path::Path;

use serde::Deserialize;

use super::error::SceneError;
use super::model::{SCENE_FORMAT_VERSION, Scene};
use super::validate::validate;

/// Read, version-check and validate a native scene file.
pub fn load(path: &Path) -> Result<Scene, SceneError> {
    let text = std::fs::read_to_string(path).map_err(|source| SceneError::Io {
        path: path.to_path_buf(),
        action: "cannot read scene",
        source,
    })?;
    parse(&text, &path.display().to_string())
}

/// Parse, version-check and validate a native scene held in memory; errors
/// name the origin `<text>`.
pub fn from_str(text: &str) -> Result<Scene, SceneError> {
    parse(text, "<text>")
}

/// Parse `text`, naming `origin` (a file name, a URL, ...) in any error.
pub fn parse(text: &str, origin: &str) -> Result<Scene, SceneError> {
    let mut de = serde_json::Deserializer::from_str(text);
    let parsed: Result<Scene, _> = serde_path_to_error::deserialize(&mut de);
    let failure = match parsed {
        Ok(scene) => match de.end() {
            Ok(()) => Ok(scene),
            Err(inner) => Err(("(after the scene)".to_string(), inner)),
        },
        Err(err) => {
            let path = err.path().to_string();
            Err((path, err.into_inner()))
        }
    };
    let scene = match failure {
        Ok(scene) => scene,
        Err((path, inner)) => {
            // A newer writer may have added fields we do not know: say so
            // rather than complaining about the first unknown field.
            if let Some(found) = newer_version(text) {
                return Err(SceneError::UnsupportedVersion {
                    origin: origin.to_string(),
                    found,
                    known: SCENE_FORMAT_VERSION,
                });
            }
            return Err(SceneError::Parse {
                origin: origin.to_string(),
                field: if path == "." { "(top level)".into() } else { path },
                line: inner.line(),
                column: inner.column(),
                message: strip_position(&inner.to_string()),
            });
        }
    };
    if scene.format_version > SCENE_FORMAT_VERSION {
        return Err(SceneError::UnsupportedVersion {
            origin: origin.to_string(),
            found: u64::from(scene.format_version),
            known: SCENE_FORMAT_VERSION,
        });
    }
    validate(&scene).map_err(|error| SceneError::Invalid {
        origin: origin.to_string(),
        error,
    })?;
    Ok(scene)
}

/// Serialise a scene as pretty-printed native JSON. Fails on NaN or infinite
/// numbers, which JSON cannot carry (serde_json would write `null`).
pub fn to_string(scene: &Scene) -> Result<String, SceneError> {
    check_finite(scene, &scene.id)?;
    serde_json::to_string_pretty(scene).map_err(|e| SceneError::Parse {
        origin: scene.id.clone(),
        field: "(top level)".into(),
        line: 0,
        column: 0,
        message: e.to_string(),
    })
}

/// Validate and write a scene to `path` atomically: the JSON goes to a
/// temporary file next to it, which is then renamed over `path`.
pub fn save(scene: &Scene, path: &Path) -> Result<(), SceneError> {
    let origin = path.display().to_string();
    validate(scene).map_err(|error| SceneError::Invalid {
        origin: origin.clone(),
        error,
    })?;
    let mut text = to_string(scene)?;
    text.push('\n');
    let file_name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "scene.json".into());
    let tmp = path.with_file_name(format!(".{file_name}.tmp{}", std::process::id()));
    let io_err = |action: &'static str, p: &Path| {
        let p = p.to_path_buf();
        move |source| SceneError::Io {
            path: p,
            action,
            source,
        }
    };
    std::fs::write(&tmp, text).map_err(io_err("cannot write scene", &tmp))?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        io_err("cannot move scene into place", path)(e)
    })
}

/// The `format_version` of a document if it is newer than ours.
fn newer_version(text: &str) -> Option<u64> {
    #[derive(Deserialize)]
    struct Probe {
        format_version: u64,
    }
    let probe: Probe = serde_json::from_str(text).ok()?;
    (probe.format_version > u64::from(SCENE_FORMAT_VERSION)).then_some(probe.format_version)
}

/// serde_json appends " at line L column C"; we report those separately.
fn strip_position(message: &str) -> String {
    match message.rfind(" at line ") {
        Some(i) => message[..i].to_string(),
        None => message.to_string(),
    }
}

fn check_finite(scene: &Scene, origin: &str) -> Result<(), SceneError> {
    let bad = |field: String, value: f32| SceneError::NonFinite {
        origin: origin.to_string(),
        field,
        value,
    };
    let check = |field: &dyn Fn() -> String, values: &[f32]| -> Result<(), SceneError> {
        match values.iter().find(|v| !v.is_finite()) {
            Some(&v) => Err(bad(field(), v)),
            None => Ok(()),
        }
    };
    for (fi, floor) in scene.floors.iter().enumerate() {
        check(
            &|| format!("floors[{fi}].elevation"),
            &[floor.elevation, floor.ceiling_height],
        )?;
        for (ri, room) in floor.rooms.iter().enumerate() {
            for (vi, v) in room.polygon.iter().enumerate() {
                check(&|| format!("floors[{fi}].rooms[{ri}].polygon[{vi}]"), v)?;
            }
        }
        for (wi, wall) in floor.walls.iter().enumerate() {
            let field = || format!("floors[{fi}].walls[{wi}]");
            check(
                &field,
                &[wall.a[0], wall.a[1], wall.b[0], wall.b[1], wall.thickness, wall.height],
            )?;
            for (oi, o) in wall.openings.iter().enumerate() {
                check(
                    &|| format!("floors[{fi}].walls[{wi}].openings[{oi}]"),
                    &[o.start, o.end, o.bottom, o.top],
                )?;
            }
        }
        for (oi, o) in floor.objects.iter().enumerate() {
            check(&|| format!("floors[{fi}].objects[{oi}]"), &o.numbers())?;
        }
    }
    for (si, s) in scene.stairs.iter().enumerate() {
        let v = [s.bottom[0], s.bottom[1], s.yaw, s.width, s.run, s.rise];
        check(&|| format!("stairs[{si}]"), &v)?;
    }
    Ok(())
}
