//! Pictures to files: the one JPEG and the one PNG encoder that corpus
//! shards, VLM requests, detector calls and recordings share, so an image
//! sent to a model at evaluation is compressed exactly as a corpus image
//! with the same settings was.
//!
//! Both are deterministic: the same pixels and settings give the same bytes.
//! For the simulator's renders (flat-shaded regions) PNG is the better
//! codec on every count: lossless, smaller than JPEG at quality 90, and
//! 6-10x faster to encode (`docs/benchmarks.md ## eval`); JPEG stays the
//! corpus default because trainers' image pipelines expect it and camera
//! frames from a real robot are photo-like.

use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::{ExtendedColorType, ImageEncoder, ImageError, RgbImage};
use serde::{Deserialize, Serialize};

/// How a picture is compressed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum ImageEncoding {
    /// Lossy, small for photo-like frames; what VLM trainers usually get.
    #[default]
    Jpeg,
    /// Lossless (markers and thin lines stay crisp); smaller than JPEG for renders.
    Png,
}

impl ImageEncoding {
    /// File extension, as in a shard image's `path`.
    pub fn extension(self) -> &'static str {
        match self {
            ImageEncoding::Jpeg => "jpg",
            ImageEncoding::Png => "png",
        }
    }

    /// MIME type, as in a data URL.
    pub fn mime(self) -> &'static str {
        match self {
            ImageEncoding::Jpeg => "image/jpeg",
            ImageEncoding::Png => "image/png",
        }
    }

    /// `format` of a `foxglove.CompressedImage`.
    pub fn foxglove_format(self) -> &'static str {
        match self {
            ImageEncoding::Jpeg => "jpeg",
            ImageEncoding::Png => "png",
        }
    }
}

/// Default JPEG quality (1-100).
pub const DEFAULT_JPEG_QUALITY: u8 = 90;

/// How to compress: a recipe's `[images]` table, or the images of a VLM request.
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

/// `img` as a file, compressed as `options` say.
pub fn encode(img: &RgbImage, options: &ImageOptions) -> Result<Vec<u8>, ImageError> {
    match options.encoding {
        ImageEncoding::Jpeg => jpeg(img, options.jpeg_quality),
        ImageEncoding::Png => png(img),
    }
}

/// `img` as a JPEG file. jpeg-encoder rather than image's own encoder: 3-4x
/// faster at the same size and quality (measured: docs/benchmarks.md). Chroma is
/// always subsampled 4:2:0, as libjpeg and Pillow do by default: the
/// encoder would keep full-resolution chroma at quality 90 and above, which
/// costs twice the blocks for colour detail the flat-shaded renders do not
/// have (docs/dataset.md, "Images").
pub fn jpeg(img: &RgbImage, quality: u8) -> Result<Vec<u8>, ImageError> {
    let mut out = Vec::with_capacity(64 * 1024);
    let mut encoder = jpeg_encoder::Encoder::new(&mut out, quality.clamp(1, 100));
    encoder.set_sampling_factor(jpeg_encoder::SamplingFactor::F_2_2);
    encoder
        .encode(
            img.as_raw(),
            side(img.width())?,
            side(img.height())?,
            jpeg_encoder::ColorType::Rgb,
        )
        .map_err(|e| ImageError::IoError(std::io::Error::other(e)))?;
    Ok(out)
}

/// `img` as a PNG file: fast deflate with adaptive filters, which on renders
/// is both the quickest setting and within a few percent of the smallest.
pub fn png(img: &RgbImage) -> Result<Vec<u8>, ImageError> {
    let mut out = Vec::with_capacity(32 * 1024);
    PngEncoder::new_with_quality(&mut out, CompressionType::Fast, FilterType::Adaptive).write_image(
        img.as_raw(),
        img.width(),
        img.height(),
        ExtendedColorType::Rgb8,
    )?;
    Ok(out)
}

/// A side as JPEG stores it (at most 65,535 pixels).
fn side(pixels: u32) -> Result<u16, ImageError> {
    u16::try_from(pixels)
        .map_err(|_| ImageError::IoError(std::io::Error::other(format!("{pixels} pixels is too wide for JPEG"))))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gradient() -> RgbImage {
        RgbImage::from_fn(64, 48, |x, y| image::Rgb([(x * 4) as u8, (y * 5) as u8, 128]))
    }

    fn options(encoding: ImageEncoding, jpeg_quality: u8) -> ImageOptions {
        ImageOptions { encoding, jpeg_quality }
    }

    #[test]
    fn codec_both_encodings_round_trip_deterministically() {
        let img = gradient();
        for encoding in [ImageEncoding::Jpeg, ImageEncoding::Png] {
            let bytes = encode(&img, &options(encoding, 80)).unwrap();
            assert_eq!(bytes, encode(&img, &options(encoding, 80)).unwrap(), "deterministic");
            let back = image::load_from_memory(&bytes).unwrap().to_rgb8();
            assert_eq!(back.dimensions(), (64, 48));
            if encoding == ImageEncoding::Png {
                assert_eq!(back, img, "PNG is lossless");
            }
        }
    }

    #[test]
    fn codec_quality_changes_jpeg_size() {
        let img = gradient();
        let small = encode(&img, &options(ImageEncoding::Jpeg, 20)).unwrap();
        let large = encode(&img, &options(ImageEncoding::Jpeg, 98)).unwrap();
        assert!(small.len() < large.len(), "{} vs {}", small.len(), large.len());
    }

    #[test]
    fn codec_jpeg_refuses_a_side_too_wide() {
        let img = RgbImage::new(70_000, 1);
        let err = jpeg(&img, 90).unwrap_err().to_string();
        assert!(err.contains("70000 pixels is too wide for JPEG"), "{err}");
    }
}
