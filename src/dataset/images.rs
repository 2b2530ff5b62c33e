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

/// Images a [`RecentImages`] keeps.
const RECENT: usize = 8;

/// The last few images encoded, with their bytes. A decision often shows
/// exactly the image another one just showed (the same view, the same
/// markers: a stagnation check right after a selection, a floor switch and
/// the selection it leads to); in a collection piece 121 of 710 images were
/// such repeats. Keep one of these per episode and encode through it.
#[derive(Debug, Default)]
pub struct RecentImages {
    /// (width, height, sampled fingerprint, pixels, encoded bytes), newest last.
    entries: Vec<(u32, u32, u64, image::RgbImage, Vec<u8>)>,
}

impl RecentImages {
    pub fn new() -> RecentImages {
        RecentImages::default()
    }

    /// The encoded bytes of `img`: those of an equal image encoded before
    /// with `options` (the cache is for one set of options), or new ones.
    pub fn encode(&mut self, img: &image::RgbImage, options: &ImageOptions) -> Result<Vec<u8>, String> {
        let print = fingerprint(img);
        let (w, h) = img.dimensions();
        if let Some(k) = self
            .entries
            .iter()
            .position(|e| e.0 == w && e.1 == h && e.2 == print && e.3.as_raw() == img.as_raw())
        {
            let entry = self.entries.remove(k);
            let bytes = entry.4.clone();
            self.entries.push(entry);
            return Ok(bytes);
        }
        let bytes = crate::codec::encode(img, options).map_err(|e| e.to_string())?;
        if self.entries.len() == RECENT {
            self.entries.remove(0);
        }
        self.entries.push((w, h, print, img.clone(), bytes.clone()));
        Ok(bytes)
    }
}

/// A cheap digest of a few thousand bytes spread over the image, so that a
/// lookup compares whole images only when they are likely equal.
fn fingerprint(img: &image::RgbImage) -> u64 {
    let raw = img.as_raw();
    let step = (raw.len() / 2048).max(1);
    raw.iter().step_by(step).fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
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
    fn dataset_images_recent_images_give_the_bytes_a_fresh_encoding_gives() {
        let options = ImageOptions {
            encoding: ImageEncoding::Jpeg,
            jpeg_quality: 90,
        };
        let images: Vec<image::RgbImage> = (0..12u32)
            .map(|k| image::RgbImage::from_fn(64, 48, |x, y| image::Rgb([(x * k) as u8, (y * 5) as u8, k as u8])))
            .collect();
        let mut recent = RecentImages::new();
        // each image, then again at once (kept), then all again (the first
        // ones let go of by then): always the bytes of a fresh encoding
        for pass in 0..2 {
            for img in &images {
                let fresh = crate::codec::encode(img, &options).unwrap();
                assert_eq!(recent.encode(img, &options).unwrap(), fresh, "pass {pass}");
                assert_eq!(recent.encode(img, &options).unwrap(), fresh, "pass {pass}, again");
            }
        }
        assert_eq!(recent.entries.len(), RECENT);
        // a byte the fingerprint does not sample still makes another image
        let mut other = images[11].clone();
        let raw: &mut [u8] = &mut other;
        raw[1] ^= 0x55;
        assert_eq!(fingerprint(&other), fingerprint(&images[11]));
        let bytes = recent.encode(&other, &options).unwrap();
        assert_eq!(bytes, crate::codec::encode(&other, &options).unwrap());
        assert_ne!(bytes, crate::codec::encode(&images[11], &options).unwrap());
    }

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
