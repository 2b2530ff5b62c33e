//! Image encoding for shards: JPEG (default, quality from the recipe) or PNG,
//! stored as Hugging Face `Image` structs `{bytes, path}`.
//!
//! `bytes` always holds the whole file, so a reader never needs `path`; the
//! path is an informative relative name, `{sample_id}_{k}.{jpg|png}`, which
//! tells `datasets` and PIL the format and gives exported images a unique,
//! traceable name. Encoding is deterministic: the same pixels and options
//! give the same bytes.

pub use crate::codec::{DEFAULT_JPEG_QUALITY, ImageEncoding, ImageOptions};

/// One compressed image as it goes into the `images` column.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EncodedImage {
    /// The whole JPEG or PNG file.
    pub bytes: Vec<u8>,
    /// `{sample_id}_{k}.{ext}`: informative only.
    pub path: String,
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

    #[test]
    fn dataset_images_decode_size_reads_what_codec_wrote() {
        let img = image::RgbImage::from_fn(64, 48, |x, y| image::Rgb([(x * 4) as u8, (y * 5) as u8, 128]));
        for encoding in [ImageEncoding::Jpeg, ImageEncoding::Png] {
            let options = ImageOptions {
                encoding,
                jpeg_quality: 80,
            };
            let bytes = crate::codec::encode(&img, &options).unwrap();
            assert_eq!(decode_size(&bytes).unwrap(), (64, 48));
        }
        assert!(decode_size(b"not an image").is_err());
    }

    #[test]
    fn dataset_images_path_names_sample_index_and_format() {
        assert_eq!(image_path("s1", 2, ImageEncoding::Png), "s1_2.png");
        assert_eq!(image_path("s1", 0, ImageEncoding::Jpeg), "s1_0.jpg");
    }
}
