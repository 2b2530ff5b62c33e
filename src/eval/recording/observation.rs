//! `/pigeon/observation`: one step's observation exactly as the agent took
//! it in, in the step API's wire format (PNG colour, float32 depth, the
//! pose, detections as box + run lengths) plus the cameras and the robot's
//! body, so `pigeon deploy check` can post a recorded episode to a deploy
//! server as if a robot sent it.

use anyhow::{Context, Result};
use base64::Engine;
use image::{ImageEncoder, RgbImage};
use serde_json::{Value, json};

use super::foxglove;
use crate::agent::{Body, Intrinsics, Label, Observation};
use crate::deploy::decode::bits_rle;

fn camera(k: &Intrinsics) -> Value {
    json!({"width": k.width, "height": k.height, "fx": k.fx, "fy": k.fy, "cx": k.cx, "cy": k.cy})
}

/// The message of step `step`; `rgb` is the colour image's pixels.
pub fn message(ns: u64, step: u32, obs: &Observation, rgb: &[u8], body: Option<Body>) -> Result<Value> {
    let b64 = base64::engine::general_purpose::STANDARD;
    let colour = obs.rgb.intrinsics();
    let img =
        RgbImage::from_raw(colour.width, colour.height, rgb.to_vec()).context("a colour image of the wrong size")?;
    // lossless, and fast: a frame per step is written
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new_with_quality(
        &mut png,
        image::codecs::png::CompressionType::Fast,
        image::codecs::png::FilterType::Sub,
    )
    .write_image(img.as_raw(), img.width(), img.height(), image::ExtendedColorType::Rgb8)?;
    let depth: Vec<u8> = obs.depth.iter().flat_map(|d| d.to_le_bytes()).collect();
    let k = obs.intrinsics;
    let p = obs.pose;
    let detections: Vec<Value> = obs
        .detections
        .iter()
        .map(|d| {
            let category = match d.label {
                Label::Stairs => "stairs",
                Label::Object(c) => c.name(),
            };
            json!({
                "category": category,
                "confidence": d.confidence,
                "box": [d.mask.x0, d.mask.y0, d.mask.width, d.mask.height],
                "rle": bits_rle(&d.mask.bits),
            })
        })
        .collect();
    Ok(json!({
        "timestamp": foxglove::time(ns),
        "step": step,
        "pose": {"x": p.position[0], "y": p.position[1], "z": p.position[2], "yaw": p.yaw, "pitch": p.pitch},
        "depth_camera": camera(&k),
        "rgb_camera": camera(&colour),
        "depth_range": {"min_m": k.depth_min, "max_m": k.depth_max},
        "body": body.map(|b| json!({
            "camera_height": b.camera_height,
            "forward_step": b.forward_step,
            "turn_angle_deg": b.turn_angle_deg,
            "tilt_angle_deg": b.tilt_angle_deg,
        })),
        "rgb": {"format": "png", "data": b64.encode(png)},
        "depth": {"format": "f32_m", "data": b64.encode(depth)},
        "detections": detections,
    }))
}
