//! Foxglove's well-known message types, JSON-encoded (schema encoding
//! `jsonschema`, message encoding `json`): Foxglove shows a channel in its
//! Image and 3D panels when the schema's name is the well-known one, and
//! JSON keeps the file readable without protobuf. Field names and meanings
//! follow Foxglove's published schema reference; bytes are base64 strings,
//! times `{sec, nsec}`, enums their numbers.

use base64::Engine;
use serde_json::{Value, json};

/// `{sec, nsec}` of a time in nanoseconds.
pub fn time(ns: u64) -> Value {
    json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000})
}

/// An RGBA colour, components in [0, 1].
pub fn color(r: f32, g: f32, b: f32, a: f32) -> Value {
    json!({"r": r, "g": g, "b": b, "a": a})
}

fn vec3(p: [f64; 3]) -> Value {
    json!({"x": p[0], "y": p[1], "z": p[2]})
}

fn identity_pose_at(p: [f64; 3]) -> Value {
    json!({"position": vec3(p), "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}})
}

/// `foxglove.CompressedImage`: `format` is `jpeg` or `png`.
pub fn compressed_image(ns: u64, frame_id: &str, format: &str, data: &[u8]) -> Value {
    json!({
        "timestamp": time(ns),
        "frame_id": frame_id,
        "data": base64::engine::general_purpose::STANDARD.encode(data),
        "format": format,
    })
}

/// The rotation of a z-up, x-forward frame turned by `yaw` about z, then
/// tilted up by `pitch` (about -y), as a quaternion `[x, y, z, w]`.
pub fn yaw_pitch_quaternion(yaw: f64, pitch: f64) -> [f64; 4] {
    let (sy, cy) = (yaw / 2.0).sin_cos();
    let (sp, cp) = (-pitch / 2.0).sin_cos();
    // q_z(yaw) * q_y(-pitch)
    [-sy * sp, cy * sp, sy * cp, cy * cp]
}

/// `foxglove.FrameTransform` from `parent` to `child`.
pub fn frame_transform(ns: u64, parent: &str, child: &str, translation: [f64; 3], rotation: [f64; 4]) -> Value {
    json!({
        "timestamp": time(ns),
        "parent_frame_id": parent,
        "child_frame_id": child,
        "translation": vec3(translation),
        "rotation": {"x": rotation[0], "y": rotation[1], "z": rotation[2], "w": rotation[3]},
    })
}

/// A sphere of a `foxglove.SceneEntity`.
pub fn sphere(at: [f64; 3], diameter: f64, color: Value) -> Value {
    json!({"pose": identity_pose_at(at), "size": vec3([diameter; 3]), "color": color})
}

/// A billboard text of a `foxglove.SceneEntity`.
pub fn text(at: [f64; 3], text: &str, font_size: f64, color: Value) -> Value {
    json!({
        "pose": identity_pose_at(at),
        "billboard": true,
        "font_size": font_size,
        "scale_invariant": true,
        "color": color,
        "text": text,
    })
}

/// A line strip (`LineType` 0) of a `foxglove.SceneEntity`.
pub fn line_strip(points: &[[f64; 3]], thickness: f64, color: Value) -> Value {
    json!({
        "type": 0,
        "pose": identity_pose_at([0.0; 3]),
        "thickness": thickness,
        "scale_invariant": false,
        "points": points.iter().map(|p| vec3(*p)).collect::<Vec<_>>(),
        "color": color,
        "colors": [],
        "indices": [],
    })
}

/// A `foxglove.SceneEntity` in `frame_id` made of spheres, lines and texts;
/// it replaces the entity of the same `id` on its topic.
pub fn entity(ns: u64, frame_id: &str, id: &str, spheres: Vec<Value>, lines: Vec<Value>, texts: Vec<Value>) -> Value {
    json!({
        "timestamp": time(ns),
        "frame_id": frame_id,
        "id": id,
        "lifetime": {"sec": 0, "nsec": 0},
        "frame_locked": false,
        "metadata": [],
        "arrows": [],
        "cubes": [],
        "spheres": spheres,
        "cylinders": [],
        "lines": lines,
        "triangles": [],
        "texts": texts,
        "models": [],
    })
}

/// `foxglove.SceneUpdate` adding or replacing `entities`.
pub fn scene_update(entities: Vec<Value>) -> Value {
    json!({"deletions": [], "entities": entities})
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_camera_quaternion_turns_x_forward_as_yaw_and_pitch_say() {
        let rotate = |q: [f64; 4], v: [f64; 3]| {
            let [x, y, z, w] = q;
            // v' = q v q*, written out
            let t = [
                2.0 * (y * v[2] - z * v[1]),
                2.0 * (z * v[0] - x * v[2]),
                2.0 * (x * v[1] - y * v[0]),
            ];
            [
                v[0] + w * t[0] + (y * t[2] - z * t[1]),
                v[1] + w * t[1] + (z * t[0] - x * t[2]),
                v[2] + w * t[2] + (x * t[1] - y * t[0]),
            ]
        };
        let f = rotate(yaw_pitch_quaternion(std::f64::consts::FRAC_PI_2, 0.0), [1.0, 0.0, 0.0]);
        assert!(
            (f[0]).abs() < 1e-9 && (f[1] - 1.0).abs() < 1e-9 && f[2].abs() < 1e-9,
            "{f:?}"
        );
        let up = rotate(yaw_pitch_quaternion(0.0, 0.5), [1.0, 0.0, 0.0]);
        assert!(
            (up[0] - 0.5f64.cos()).abs() < 1e-9 && (up[2] - 0.5f64.sin()).abs() < 1e-9,
            "{up:?}"
        );
    }
}
