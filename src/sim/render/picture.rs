//! Frames as pictures: RGB as is, depth through the turbo colour map, ids as
//! hashed colours; and writing PNGs without leaving half-written files.

use std::path::Path;

use anyhow::{Context, Result};
use image::RgbImage;

use super::frame::FrameRef;
use super::palette;

/// The RGB layer as an image. Errors if the frame was rendered without RGB.
pub fn rgb_image(frame: &FrameRef<'_>) -> Result<RgbImage> {
    RgbImage::from_raw(frame.width, frame.height, frame.rgb.to_vec())
        .context("the frame has no RGB layer (render with Layers::ALL or RGB_DEPTH)")
}

/// Google's turbo colour map (polynomial fit), `x` in `[0, 1]`.
pub fn turbo(x: f32) -> [u8; 3] {
    let x = x.clamp(0.0, 1.0);
    let r = 0.135_721_38 + x * (4.615_392_6 + x * (-42.660_32 + x * (132.131_08 + x * (-152.942_39 + x * 59.286_38))));
    let g =
        0.091_402_61 + x * (2.194_188_4 + x * (4.842_966_6 + x * (-14.185_033 + x * (4.277_298_6 + x * 2.829_566))));
    let b = 0.106_673_3 + x * (12.641_946 + x * (-60.582_05 + x * (110.362_77 + x * (-89.903_11 + x * 27.348_25))));
    [r, g, b].map(|c| (c.clamp(0.0, 1.0) * 255.0).round() as u8)
}

/// Depth as a turbo picture from 0 (dark blue) to `max_m` metres (dark red);
/// deeper pixels take the far colour and pixels with no surface are black.
pub fn depth_image(width: u32, height: u32, depth: &[f32], max_m: f32) -> Result<RgbImage> {
    anyhow::ensure!(
        depth.len() == (width * height) as usize,
        "the frame has no depth layer (render with Layers::DEPTH or ALL)"
    );
    let mut img = RgbImage::new(width, height);
    for (px, &d) in img.pixels_mut().zip(depth) {
        px.0 = if d.is_finite() { turbo(d / max_m) } else { [0, 0, 0] };
    }
    Ok(img)
}

/// A stable, well-spread colour for an instance id; 0 (structure) is black.
pub fn instance_colour(id: u32) -> [u8; 3] {
    if id == 0 {
        return [0, 0, 0];
    }
    let h = palette::mix32(id.wrapping_mul(0x9e37_79b9));
    // keep every channel away from black so small objects stay visible
    [
        (h & 0xff) as u8 | 0x30,
        ((h >> 8) & 0xff) as u8 | 0x30,
        ((h >> 16) & 0xff) as u8 | 0x30,
    ]
}

/// Instance ids as hashed colours.
pub fn instance_image(width: u32, height: u32, ids: &[u32]) -> Result<RgbImage> {
    anyhow::ensure!(
        ids.len() == (width * height) as usize,
        "the frame has no instance layer (render with Layers::ALL)"
    );
    let mut img = RgbImage::new(width, height);
    for (px, &id) in img.pixels_mut().zip(ids) {
        px.0 = instance_colour(id);
    }
    Ok(img)
}

/// Write a PNG next to its destination and rename it into place, so a reader
/// never sees a half-written picture.
pub fn save_png(img: &RgbImage, path: &Path) -> Result<()> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .with_context(|| format!("{} is not a file path", path.display()))?;
    let tmp = dir.join(format!(".{}.tmp", name.to_string_lossy()));
    if let Err(err) = img.save_with_format(&tmp, image::ImageFormat::Png) {
        let _ = std::fs::remove_file(&tmp);
        return Err(err).with_context(|| format!("writing {}", tmp.display()));
    }
    std::fs::rename(&tmp, path).with_context(|| format!("renaming {} to {}", tmp.display(), path.display()))?;
    Ok(())
}

/// Tile pictures into a grid of `columns`, each scaled to `tile_width` and
/// captioned underneath, for looking at many frames at once.
pub fn contact_sheet(tiles: &[(RgbImage, String)], columns: usize, tile_width: u32) -> Result<RgbImage> {
    use ab_glyph::{FontRef, PxScale};
    use imageproc::drawing::draw_text_mut;

    anyhow::ensure!(
        !tiles.is_empty() && columns > 0,
        "a contact sheet needs at least one picture"
    );
    let font = FontRef::try_from_slice(include_bytes!("../../../assets/fonts/DejaVuSans-Bold.ttf"))
        .context("loading the vendored font")?;
    let (w0, h0) = tiles[0].0.dimensions();
    let tile_h = (tile_width as f32 * h0 as f32 / w0 as f32).round() as u32;
    let caption_h = 22;
    let pad = 6;
    let rows = tiles.len().div_ceil(columns);
    let sheet_w = columns as u32 * (tile_width + pad) + pad;
    let sheet_h = rows as u32 * (tile_h + caption_h + pad) + pad;
    let mut sheet = RgbImage::from_pixel(sheet_w, sheet_h, image::Rgb([24, 24, 28]));
    for (k, (img, caption)) in tiles.iter().enumerate() {
        let (c, r) = ((k % columns) as u32, (k / columns) as u32);
        let x = pad + c * (tile_width + pad);
        let y = pad + r * (tile_h + caption_h + pad);
        let small = image::imageops::resize(img, tile_width, tile_h, image::imageops::FilterType::Triangle);
        image::imageops::overlay(&mut sheet, &small, x as i64, y as i64);
        draw_text_mut(
            &mut sheet,
            image::Rgb([235, 235, 235]),
            x as i32 + 2,
            (y + tile_h + 3) as i32,
            PxScale::from(15.0),
            &font,
            caption,
        );
    }
    Ok(sheet)
}
