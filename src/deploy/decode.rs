//! A posted step turned into what the agent takes: decoded RGB, depth in
//! metres, the pose and the detections, each checked against the session's
//! cameras. Every refusal names the field and says what was expected, so a
//! robot integrator can fix the sender without reading server logs.

use base64::Engine;

use super::wire::{DetectionIn, Image, PoseIn, StepRequest};
use crate::agent::{CameraPose, Detection, Intrinsics, Label, Mask};
use crate::scene::Category;
use crate::server::{ApiError, ErrorCode};

/// One step's observation, owned (the agent borrows it for one `act`).
#[derive(Debug, Clone)]
pub struct Frame {
    pub timestamp: f64,
    /// `rgb_k.width * rgb_k.height * 3` bytes.
    pub rgb: Vec<u8>,
    /// Metres, `depth_k.width * depth_k.height`; 0 is no reading.
    pub depth: Vec<f32>,
    pub pose: CameraPose,
    /// `None`: the robot sent none; ask the detector service.
    pub detections: Option<Vec<Detection>>,
}

/// The cameras of a session.
#[derive(Debug, Clone, Copy)]
pub struct Cameras {
    pub rgb: Intrinsics,
    pub depth: Intrinsics,
}

fn bad(field: &str, message: impl Into<String>) -> ApiError {
    ApiError::bad_request(ErrorCode::InvalidField, message).at_field(field)
}

fn base64_bytes(field: &str, image: &Image) -> Result<Vec<u8>, ApiError> {
    base64::engine::general_purpose::STANDARD
        .decode(image.data.as_bytes())
        .map_err(|e| bad(&format!("{field}.data"), format!("not base64: {e}")))
}

/// Decode a whole step against `cameras`.
pub fn decode_step(step: &StepRequest, cameras: &Cameras) -> Result<Frame, ApiError> {
    if !step.timestamp.is_finite() {
        return Err(bad("timestamp", "not a finite number of seconds"));
    }
    Ok(Frame {
        timestamp: step.timestamp,
        rgb: decode_rgb(&step.rgb, &cameras.rgb)?,
        depth: decode_depth(&step.depth, &cameras.depth)?,
        pose: pose(&step.pose)?,
        detections: match &step.detections {
            Some(list) => Some(detections(list, &cameras.depth)?),
            None => None,
        },
    })
}

/// RGB bytes from a JPEG or PNG of the colour camera's size.
pub fn decode_rgb(image: &Image, k: &Intrinsics) -> Result<Vec<u8>, ApiError> {
    let format = match image.format.as_str() {
        "jpeg" => image::ImageFormat::Jpeg,
        "png" => image::ImageFormat::Png,
        other => {
            return Err(bad(
                "rgb.format",
                format!("'{other}' is not a colour format (jpeg or png)"),
            ));
        }
    };
    let bytes = base64_bytes("rgb", image)?;
    let img = image::load_from_memory_with_format(&bytes, format)
        .map_err(|e| bad("rgb.data", format!("not a {} image: {e}", image.format)))?;
    if (img.width(), img.height()) != (k.width, k.height) {
        return Err(bad(
            "rgb",
            format!(
                "the image is {}x{}, the session's colour camera {}x{}",
                img.width(),
                img.height(),
                k.width,
                k.height
            ),
        ));
    }
    Ok(img.into_rgb8().into_raw())
}

/// Depth in metres from a 16-bit PNG in millimetres or raw float32 metres,
/// refusing one whose readings are plainly in the other unit.
pub fn decode_depth(image: &Image, k: &Intrinsics) -> Result<Vec<f32>, ApiError> {
    let n = (k.width * k.height) as usize;
    let bytes = base64_bytes("depth", image)?;
    let metres: Vec<f32> = match image.format.as_str() {
        "png16_mm" => {
            let img = image::load_from_memory_with_format(&bytes, image::ImageFormat::Png)
                .map_err(|e| bad("depth.data", format!("not a PNG: {e}")))?;
            if (img.width(), img.height()) != (k.width, k.height) {
                return Err(bad(
                    "depth",
                    format!(
                        "the image is {}x{}, the session's depth camera {}x{}",
                        img.width(),
                        img.height(),
                        k.width,
                        k.height
                    ),
                ));
            }
            let image::DynamicImage::ImageLuma16(grey) = img else {
                return Err(bad(
                    "depth.data",
                    format!(
                        "a png16_mm depth image must be 16-bit greyscale, this one is {:?}",
                        img.color()
                    ),
                ));
            };
            grey.into_raw().into_iter().map(|mm| f32::from(mm) * 1e-3).collect()
        }
        "f32_m" => {
            if bytes.len() != n * 4 {
                return Err(bad(
                    "depth",
                    format!(
                        "{} bytes of float32 is not the session's depth camera {}x{} ({} bytes)",
                        bytes.len(),
                        k.width,
                        k.height,
                        n * 4
                    ),
                ));
            }
            bytes
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect()
        }
        other => {
            return Err(bad(
                "depth.format",
                format!("'{other}' is not a depth format (png16_mm or f32_m)"),
            ));
        }
    };
    check_unit(&metres, k, &image.format)?;
    Ok(metres)
}

/// A depth image none of whose readings falls in the sensor's range, but
/// which would if it were in the other unit, was sent in the wrong unit.
fn check_unit(metres: &[f32], k: &Intrinsics, format: &str) -> Result<(), ApiError> {
    let readings: Vec<f32> = metres.iter().copied().filter(|d| d.is_finite() && *d > 0.0).collect();
    if readings.is_empty() {
        return Ok(());
    }
    let in_range = |scale: f32| {
        readings
            .iter()
            .filter(|&&d| (k.depth_min..=k.depth_max).contains(&(d * scale)))
            .count()
    };
    if in_range(1.0) > 0 {
        return Ok(());
    }
    let (scale, unit, expected) = if format == "png16_mm" {
        (1000.0, "metres", "millimetres")
    } else {
        (1e-3, "millimetres", "metres")
    };
    if in_range(scale) * 2 >= readings.len() {
        return Err(bad(
            "depth",
            format!(
                "no reading is within the depth range {}-{} m, but most would be if they were {unit}: {format} depth is in {expected}",
                k.depth_min, k.depth_max
            ),
        ));
    }
    Ok(())
}

fn pose(p: &PoseIn) -> Result<CameraPose, ApiError> {
    for (name, v) in [("x", p.x), ("y", p.y), ("z", p.z), ("yaw", p.yaw), ("pitch", p.pitch)] {
        if !v.is_finite() {
            return Err(bad(&format!("pose.{name}"), "not a finite number"));
        }
    }
    if p.pitch.abs() > std::f32::consts::FRAC_PI_2 {
        return Err(bad(
            "pose.pitch",
            format!("{} rad is beyond straight up or down (pitch is in radians)", p.pitch),
        ));
    }
    Ok(CameraPose {
        position: [p.x, p.y, p.z],
        yaw: p.yaw,
        pitch: p.pitch,
    })
}

/// The label a detector's category names.
pub fn label(name: &str) -> Option<Label> {
    if name == "stairs" {
        return Some(Label::Stairs);
    }
    Category::from_name(name).map(Label::Object)
}

/// Detections in depth-image pixels, each checked: a known category, a
/// confidence in `[0, 1]`, a box inside the image, run lengths that cover it.
pub fn detections(list: &[DetectionIn], k: &Intrinsics) -> Result<Vec<Detection>, ApiError> {
    list.iter()
        .enumerate()
        .map(|(i, d)| detection(d, k).map_err(|(field, msg)| bad(&format!("detections[{i}].{field}"), msg)))
        .collect()
}

fn detection(d: &DetectionIn, k: &Intrinsics) -> Result<Detection, (&'static str, String)> {
    let label = label(&d.category).ok_or(("category", format!("'{}' is not a known category", d.category)))?;
    if !(0.0..=1.0).contains(&d.confidence) {
        return Err(("confidence", format!("{} is not in [0, 1]", d.confidence)));
    }
    let [x0, y0, w, h] = d.bbox;
    if w == 0 || h == 0 || x0.saturating_add(w) > k.width || y0.saturating_add(h) > k.height {
        return Err((
            "box",
            format!(
                "[{x0}, {y0}, {w}, {h}] is empty or leaves the {}x{} depth image",
                k.width, k.height
            ),
        ));
    }
    let mask = match &d.rle {
        None => Mask::full_box(x0, y0, w, h),
        Some(runs) => Mask {
            x0,
            y0,
            width: w,
            height: h,
            bits: rle_bits(runs, (w * h) as usize).map_err(|m| ("rle", m))?,
        },
    };
    Ok(Detection {
        label,
        confidence: d.confidence,
        mask,
    })
}

/// Run lengths (off, on, off, ...) to `n` bits; they must sum to `n`.
pub fn rle_bits(runs: &[u32], n: usize) -> Result<Vec<bool>, String> {
    let total: u64 = runs.iter().map(|&r| u64::from(r)).sum();
    if total != n as u64 {
        return Err(format!("the runs sum to {total}, the box has {n} pixels"));
    }
    let mut bits = Vec::with_capacity(n);
    for (i, &r) in runs.iter().enumerate() {
        bits.extend(std::iter::repeat_n(i % 2 == 1, r as usize));
    }
    Ok(bits)
}

/// Bits to run lengths (off first), the inverse of [`rle_bits`].
pub fn bits_rle(bits: &[bool]) -> Vec<u32> {
    let mut runs = vec![0u32];
    let mut on = false;
    for &b in bits {
        if b != on {
            runs.push(0);
            on = b;
        }
        *runs.last_mut().expect("never empty") += 1;
    }
    runs
}

#[cfg(test)]
mod tests {
    use super::*;

    fn k() -> Intrinsics {
        Intrinsics::from_hfov(4, 2, 79.0, 0.5, 5.0)
    }

    fn f32_image(values: &[f32]) -> Image {
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        Image {
            format: "f32_m".into(),
            data: base64::engine::general_purpose::STANDARD.encode(bytes),
        }
    }

    fn png16(values: &[u16], w: u32, h: u32) -> Image {
        let img = image::ImageBuffer::<image::Luma<u16>, _>::from_raw(w, h, values.to_vec()).unwrap();
        let mut out = Vec::new();
        img.write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::Png)
            .unwrap();
        Image {
            format: "png16_mm".into(),
            data: base64::engine::general_purpose::STANDARD.encode(out),
        }
    }

    #[test]
    fn depth_in_both_formats_reads_as_metres() {
        let d = decode_depth(&f32_image(&[1.0, 2.0, 0.0, 4.5, 1.0, 1.0, 1.0, 1.0]), &k()).unwrap();
        assert_eq!(d[..4], [1.0, 2.0, 0.0, 4.5]);
        let d = decode_depth(&png16(&[1000, 2500, 0, 4999, 1, 1, 1, 1], 4, 2), &k()).unwrap();
        assert!((d[1] - 2.5).abs() < 1e-6 && d[2] == 0.0);
    }

    #[test]
    fn depth_in_the_wrong_unit_or_size_is_refused_naming_the_unit() {
        // millimetres sent as float metres
        let e = decode_depth(&f32_image(&[1200.0; 8]), &k()).unwrap_err();
        assert_eq!(e.field.as_deref(), Some("depth"));
        assert!(e.message.contains("in metres"), "{}", e.message);
        // metres sent as a 16-bit PNG
        let e = decode_depth(&png16(&[1, 2, 3, 4, 2, 2, 2, 2], 4, 2), &k()).unwrap_err();
        assert!(e.message.contains("in millimetres"), "{}", e.message);
        let e = decode_depth(&f32_image(&[1.0; 6]), &k()).unwrap_err();
        assert!(e.message.contains("24 bytes"), "{}", e.message);
        let e = decode_depth(&png16(&[1000; 6], 3, 2), &k()).unwrap_err();
        assert!(e.message.contains("3x2"), "{}", e.message);
        let e = decode_depth(
            &Image {
                format: "exr".into(),
                data: String::new(),
            },
            &k(),
        )
        .unwrap_err();
        assert_eq!(e.field.as_deref(), Some("depth.format"));
    }

    #[test]
    fn run_lengths_round_trip_and_must_cover_the_box() {
        let bits = [false, true, true, false, true, true];
        let runs = bits_rle(&bits);
        assert_eq!(runs, vec![1, 2, 1, 2]);
        assert_eq!(rle_bits(&runs, 6).unwrap(), bits);
        assert_eq!(bits_rle(&[true, true]), vec![0, 2]);
        assert!(rle_bits(&[1, 2], 6).is_err());
    }

    #[test]
    fn detections_name_the_bad_item_and_field() {
        let good = DetectionIn {
            category: "bed".into(),
            confidence: 0.8,
            bbox: [0, 0, 2, 2],
            rle: Some(vec![1, 3]),
        };
        let d = detections(std::slice::from_ref(&good), &k()).unwrap();
        assert_eq!((d[0].mask.area(), d[0].label), (3, Label::Object(Category::Bed)));
        let cases = [
            (
                DetectionIn {
                    category: "unicorn".into(),
                    ..good.clone()
                },
                "detections[1].category",
            ),
            (
                DetectionIn {
                    bbox: [3, 0, 2, 2],
                    ..good.clone()
                },
                "detections[1].box",
            ),
            (
                DetectionIn {
                    confidence: 1.5,
                    ..good.clone()
                },
                "detections[1].confidence",
            ),
            (
                DetectionIn {
                    rle: Some(vec![5]),
                    ..good.clone()
                },
                "detections[1].rle",
            ),
        ];
        for (bad_one, field) in cases {
            let e = detections(&[good.clone(), bad_one], &k()).unwrap_err();
            assert_eq!(e.field.as_deref(), Some(field), "{}", e.message);
        }
    }
}
