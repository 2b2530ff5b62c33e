//! Image encoding for shards: JPEG (default, quality from the recipe) or PNG,
//! stored as Hugging Face `Image` structs `{bytes, path}`.
//!
//! `bytes` always holds the whole file, so a reader never needs `path`; the
//! path is an informative relative name, `{sample_id}_{k}.{jpg|png}`, which
//! tells `datasets` and PIL the format and gives exported images a unique,
//! traceable name. Encoding is deterministic: the same pixels and options
//! give the same bytes.

use std::io::Cursor;

use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::{ExtendedColorType, ImageEncoder, RgbImage};
use serde::{Deserialize, Serialize};

/// Default JPEG quality (1-100).
pub const DEFAULT_JPEG_QUALITY: u8 = 90;

/// How a view is compressed inside a shard.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ImageEncoding {
    /// Lossy, small; what VLM trainers usually get.
    #[default]
    Jpeg,
    /// Lossless (markers and thin lines stay crisp), larger for photo-like frames.
    Png,
}

impl ImageEncoding {
    /// File extension used in the image's `path`.
    pub fn extension(self) -> &'static str {
        match self {
            ImageEncoding::Jpeg => "jpg",
            ImageEncoding::Png => "png",
        }
    }
}

/// Encoding settings (from the recipe's `[images]` table).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ImageOptions {
    pub encoding: ImageEncoding,
    /// 1-100; used only for JPEG.
    pub jpeg_quality: u8,
}

impl Default for ImageOptions {
    fn default() -> Self {
        ImageOptions {
            encoding: ImageEncoding::Jpeg,
            jpeg_quality: DEFAULT_JPEG_QUALITY,
        }
    }
}

/// One compressed image as it goes into the `images` column.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EncodedImage {
    /// The whole JPEG or PNG file.
    pub bytes: Vec<u8>,
    /// `{sample_id}_{k}.{ext}`: informative only.
    pub path: String,
}

/// Compress one view.
pub fn encode_image(img: &RgbImage, options: &ImageOptions) -> Result<Vec<u8>, image::ImageError> {
    let mut out = Cursor::new(Vec::with_capacity(64 * 1024));
    match options.encoding {
        // jpeg-encoder, not image's own encoder: 3-4x faster at the same
        // size and quality (research/crates.md), and a row encodes ~2.6 views
        ImageEncoding::Jpeg => jpeg_encoder::Encoder::new(&mut out, options.jpeg_quality.clamp(1, 100))
            .encode(
                img.as_raw(),
                dim(img.width())?,
                dim(img.height())?,
                jpeg_encoder::ColorType::Rgb,
            )
            .map_err(|e| image::ImageError::IoError(std::io::Error::other(e)))?,
        ImageEncoding::Png => PngEncoder::new_with_quality(&mut out, CompressionType::Fast, FilterType::Adaptive)
            .write_image(img.as_raw(), img.width(), img.height(), ExtendedColorType::Rgb8)?,
    }
    Ok(out.into_inner())
}

/// A side as JPEG stores it (at most 65,535 pixels).
fn dim(side: u32) -> Result<u16, image::ImageError> {
    u16::try_from(side)
        .map_err(|_| image::ImageError::IoError(std::io::Error::other(format!("{side} pixels is too wide for JPEG"))))
}

/// The `path` of image `k` of a sample.
pub fn image_path(sample_id: &str, k: usize, encoding: ImageEncoding) -> String {
    format!("{sample_id}_{k}.{}", encoding.extension())
}

/// Decode stored image bytes fully (as a trainer would), returning the size.
pub fn decode_size(bytes: &[u8]) -> Result<(u32, u32), String> {
    let img = image::load_from_memory(bytes).map_err(|e| e.to_string())?;
    Ok((img.width(), img.height()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gradient() -> RgbImage {
        RgbImage::from_fn(64, 48, |x, y| image::Rgb([(x * 4) as u8, (y * 5) as u8, 128]))
    }

    #[test]
    fn dataset_images_round_trip_in_both_encodings() {
        let img = gradient();
        for encoding in [ImageEncoding::Jpeg, ImageEncoding::Png] {
            let options = ImageOptions {
                encoding,
                jpeg_quality: 80,
            };
            let bytes = encode_image(&img, &options).unwrap();
            assert_eq!(decode_size(&bytes).unwrap(), (64, 48));
            assert_eq!(bytes, encode_image(&img, &options).unwrap(), "deterministic");
            let back = image::load_from_memory(&bytes).unwrap().to_rgb8();
            if encoding == ImageEncoding::Png {
                assert_eq!(back, img, "PNG is lossless");
            }
        }
    }

    #[test]
    fn dataset_images_quality_changes_jpeg_size() {
        let img = gradient();
        let small = encode_image(
            &img,
            &ImageOptions {
                encoding: ImageEncoding::Jpeg,
                jpeg_quality: 20,
            },
        )
        .unwrap();
        let large = encode_image(
            &img,
            &ImageOptions {
                encoding: ImageEncoding::Jpeg,
                jpeg_quality: 98,
            },
        )
        .unwrap();
        assert!(small.len() < large.len(), "{} vs {}", small.len(), large.len());
        assert!(decode_size(b"not an image").is_err());
    }
}
