//! A detector service: on a robot there is no ground truth, so when the
//! robot sends no detections of its own, each colour image goes to the
//! endpoint `[detector]` names, behind which a user puts YOLO, Grounding
//! DINO or SAM. The contract (docs/deploy.md, `schemas/detector-*.schema.json`):
//!
//! `POST {endpoint}` with `{"image": {"format": "jpeg", "data": BASE64},
//! "width", "height", "categories": [names]}`; the answer is
//! `{"detections": [{"category", "score", "box": [x0, y0, w, h], "rle"?}]}`
//! in the sent image's pixels (`rle` as in a step's detections). Categories
//! the agent does not know are skipped (a COCO detector says "person");
//! boxes are scaled to the depth image. A detector that is down, slow or
//! answers something else fails the step with a 502 naming it; the session
//! lives on and the robot may post again.

use std::time::Duration;

use base64::Engine;
use serde::{Deserialize, Serialize};

use super::decode::{Cameras, label, rle_bits};
use crate::agent::{Detection, Intrinsics, Mask};
use crate::policy::vlm::error_chain;
use crate::scene::Category;
use crate::server::{ApiError, ErrorCode};

/// `[detector]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DetectorConfig {
    /// The full URL detections are posted to (`http://host:port/detect`).
    pub endpoint: String,
    /// Seconds a request may take.
    pub timeout_s: f64,
    /// Detections scoring less are dropped.
    pub min_score: f32,
    /// JPEG quality of the image sent.
    pub jpeg_quality: u8,
}

impl Default for DetectorConfig {
    fn default() -> Self {
        DetectorConfig {
            endpoint: String::new(),
            timeout_s: 2.0,
            min_score: 0.0,
            jpeg_quality: 90,
        }
    }
}

impl DetectorConfig {
    pub fn validate(&self) -> anyhow::Result<()> {
        if !self.endpoint.starts_with("http://") {
            anyhow::bail!("`endpoint`: '{}' is not an http:// URL", self.endpoint);
        }
        if !(self.timeout_s.is_finite() && self.timeout_s > 0.0) {
            anyhow::bail!("`timeout_s`: {} is not a positive number of seconds", self.timeout_s);
        }
        if !(0.0..=1.0).contains(&self.min_score) {
            anyhow::bail!("`min_score`: {} is not in [0, 1]", self.min_score);
        }
        if !(1..=100).contains(&self.jpeg_quality) {
            anyhow::bail!("`jpeg_quality`: {} is not in 1..=100", self.jpeg_quality);
        }
        Ok(())
    }
}

/// What the detector answers.
#[derive(Debug, Deserialize)]
struct Answer {
    detections: Vec<Found>,
}

#[derive(Debug, Deserialize)]
struct Found {
    category: String,
    score: f32,
    #[serde(rename = "box")]
    bbox: [f32; 4],
    #[serde(default)]
    rle: Option<Vec<u32>>,
}

/// The client all sessions share; its own small runtime does the I/O, as
/// the sessions' threads are plain threads.
pub struct DetectorClient {
    config: DetectorConfig,
    http: reqwest::Client,
    runtime: tokio::runtime::Runtime,
    categories: Vec<&'static str>,
}

fn failed(endpoint: &str, why: impl std::fmt::Display) -> ApiError {
    ApiError::new(
        axum::http::StatusCode::BAD_GATEWAY,
        ErrorCode::DetectorFailed,
        format!("the detector at {endpoint}: {why}; the observation was not taken in, post it again"),
    )
}

impl DetectorClient {
    pub fn new(config: DetectorConfig) -> anyhow::Result<DetectorClient> {
        config.validate()?;
        let http = reqwest::Client::builder()
            .timeout(Duration::from_secs_f64(config.timeout_s))
            .build()?;
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .thread_name("pigeon-detector")
            .enable_all()
            .build()?;
        let mut categories: Vec<&'static str> = Category::ALL.iter().map(|c| c.name()).collect();
        categories.push("stairs");
        Ok(DetectorClient {
            config,
            http,
            runtime,
            categories,
        })
    }

    /// Detections in `rgb` (the colour camera's pixels), in depth pixels.
    /// Called from a session's thread.
    pub fn detect(&self, rgb: &[u8], cameras: &Cameras) -> Result<Vec<Detection>, ApiError> {
        let url = &self.config.endpoint;
        let k = cameras.rgb;
        let img = image::RgbImage::from_raw(k.width, k.height, rgb.to_vec())
            .ok_or_else(|| failed(url, "the colour image has the wrong size"))?;
        let jpeg = crate::codec::jpeg(&img, self.config.jpeg_quality).map_err(|e| failed(url, e))?;
        let body = serde_json::json!({
            "image": {"format": "jpeg", "data": base64::engine::general_purpose::STANDARD.encode(jpeg)},
            "width": k.width,
            "height": k.height,
            "categories": self.categories,
        });
        let text = self.runtime.block_on(async {
            let response = self
                .http
                .post(url)
                .json(&body)
                .send()
                .await
                .map_err(|e| failed(url, error_chain(&e)))?;
            let status = response.status();
            let text = response.text().await.map_err(|e| failed(url, error_chain(&e)))?;
            if !status.is_success() {
                let head: String = text.chars().take(200).collect();
                return Err(failed(url, format!("HTTP {status}: {head}")));
            }
            Ok(text)
        })?;
        let answer: Answer = serde_json::from_str(&text)
            .map_err(|e| failed(url, format!("the answer is not a detector answer ({e})")))?;
        let mut out = Vec::new();
        for (i, f) in answer.detections.iter().enumerate() {
            if f.score < self.config.min_score {
                continue;
            }
            let Some(label) = label(&f.category) else { continue };
            if !(0.0..=1.0).contains(&f.score) {
                return Err(failed(
                    url,
                    format!("detections[{i}].score {} is not in [0, 1]", f.score),
                ));
            }
            let mask = to_depth(f, &k, &cameras.depth).map_err(|m| failed(url, format!("detections[{i}]: {m}")))?;
            if let Some(mask) = mask {
                out.push(Detection {
                    label,
                    confidence: f.score,
                    mask,
                });
            }
        }
        Ok(out)
    }
}

/// A detection in colour pixels as a mask in depth pixels (nearest
/// sample); `None` when it covers no depth pixel.
fn to_depth(f: &Found, rgb: &Intrinsics, depth: &Intrinsics) -> Result<Option<Mask>, String> {
    let [x, y, w, h] = f.bbox;
    if ![x, y, w, h].iter().all(|v| v.is_finite()) || w <= 0.0 || h <= 0.0 {
        return Err(format!("box {:?} is not a box", f.bbox));
    }
    // the box clipped to the image, in colour pixels
    let (x0, y0) = (x.max(0.0), y.max(0.0));
    let (x1, y1) = ((x + w).min(rgb.width as f32), (y + h).min(rgb.height as f32));
    if x1 <= x0 || y1 <= y0 {
        return Ok(None);
    }
    let bits = match &f.rle {
        None => None,
        Some(runs) => {
            let (bw, bh) = (w.round() as usize, h.round() as usize);
            Some((rle_bits(runs, bw * bh)?, bw, bh))
        }
    };
    let sx = depth.width as f32 / rgb.width as f32;
    let sy = depth.height as f32 / rgb.height as f32;
    let (u0, v0) = ((x0 * sx).floor() as u32, (y0 * sy).floor() as u32);
    let u1 = ((x1 * sx).ceil() as u32).min(depth.width);
    let v1 = ((y1 * sy).ceil() as u32).min(depth.height);
    let (mw, mh) = (u1.saturating_sub(u0), v1.saturating_sub(v0));
    if mw == 0 || mh == 0 {
        return Ok(None);
    }
    let mut mask = Mask::full_box(u0, v0, mw, mh);
    if let Some((bits, bw, bh)) = bits {
        for j in 0..mh {
            for i in 0..mw {
                // the colour pixel under this depth pixel's centre, in the box
                let cx = (u0 + i) as f32 + 0.5;
                let cy = (v0 + j) as f32 + 0.5;
                let bx = (cx / sx - x).floor();
                let by = (cy / sy - y).floor();
                let on = bx >= 0.0
                    && by >= 0.0
                    && (bx as usize) < bw
                    && (by as usize) < bh
                    && bits[by as usize * bw + bx as usize];
                mask.bits[(j * mw + i) as usize] = on;
            }
        }
        if mask.area() == 0 {
            return Ok(None);
        }
    }
    Ok(Some(mask))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_box_in_colour_pixels_lands_on_the_depth_image_at_half_size() {
        let rgb = Intrinsics::from_hfov(640, 480, 79.0, 0.5, 5.0);
        let depth = Intrinsics::from_hfov(320, 240, 79.0, 0.5, 5.0);
        let f = Found {
            category: "bed".into(),
            score: 0.9,
            bbox: [100.0, 50.0, 40.0, 20.0],
            rle: None,
        };
        let m = to_depth(&f, &rgb, &depth).unwrap().unwrap();
        assert_eq!((m.x0, m.y0, m.width, m.height), (50, 25, 20, 10));
        // a mask whose left half is set keeps its left half
        let bits: Vec<bool> = (0..40 * 20).map(|i| i % 40 < 20).collect();
        let f = Found {
            rle: Some(super::super::decode::bits_rle(&bits)),
            ..f
        };
        let m = to_depth(&f, &rgb, &depth).unwrap().unwrap();
        assert_eq!(m.area(), 10 * 10);
        assert!(m.bits[0] && !m.bits[19]);
        // off the image: nothing
        let off = Found {
            category: "bed".into(),
            score: 0.9,
            bbox: [700.0, 0.0, 10.0, 10.0],
            rle: None,
        };
        assert_eq!(to_depth(&off, &rgb, &depth).unwrap(), None);
    }
}
