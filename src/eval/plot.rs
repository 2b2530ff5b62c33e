//! `DIR/report.png`: SR and SPL per goal category (and overall) as bars
//! with their 95 % intervals as whiskers, the episode count under each
//! group: the report at a glance.

use ab_glyph::{FontRef, PxScale};
use anyhow::{Context, Result};
use image::{Rgb, RgbImage};
use imageproc::drawing::{draw_filled_rect_mut, draw_line_segment_mut, draw_text_mut, text_size};
use imageproc::rect::Rect;

use super::report::{Group, Report};
use super::stats::Interval;

const BACKGROUND: Rgb<u8> = Rgb([255, 255, 255]);
const INK: Rgb<u8> = Rgb([30, 30, 36]);
const GRID: Rgb<u8> = Rgb([222, 222, 228]);
const SR: Rgb<u8> = Rgb([46, 110, 196]);
const SPL: Rgb<u8> = Rgb([238, 140, 40]);
const WHISKER: Rgb<u8> = Rgb([20, 20, 20]);

const GROUP_W: u32 = 120;
const LEFT: u32 = 70;
const RIGHT: u32 = 30;
const TOP: u32 = 100;
const PLOT_H: u32 = 360;
const BOTTOM: u32 = 90;

/// Draw the report's picture.
pub fn draw(report: &Report) -> Result<RgbImage> {
    let font = FontRef::try_from_slice(include_bytes!("../../assets/fonts/DejaVuSans-Bold.ttf"))
        .context("loading the vendored font")?;
    let mut groups: Vec<(String, &Group)> = vec![("overall".to_string(), &report.overall)];
    groups.extend(report.per_category.iter().map(|(k, g)| (k.clone(), g)));
    let title = report
        .run
        .model
        .as_deref()
        .unwrap_or(report.run.policy.as_str())
        .to_string();
    let subtitle = format!(
        "{} episodes: success rate and SPL per goal category, 95 % intervals",
        report.overall.episodes
    );
    let (title_w, _) = text_size(PxScale::from(20.0), &font, &title);
    let (subtitle_w, _) = text_size(PxScale::from(15.0), &font, &subtitle);
    let width = (LEFT + RIGHT + GROUP_W * groups.len() as u32)
        .max(LEFT + title_w.max(subtitle_w) + RIGHT)
        .max(560);
    let height = TOP + PLOT_H + BOTTOM;
    let mut img = RgbImage::from_pixel(width, height, BACKGROUND);
    let y_of = |v: f64| TOP as f32 + PLOT_H as f32 * (1.0 - v.clamp(0.0, 1.0) as f32);

    draw_text_mut(&mut img, INK, LEFT as i32, 10, PxScale::from(20.0), &font, &title);
    draw_text_mut(&mut img, INK, LEFT as i32, 36, PxScale::from(15.0), &font, &subtitle);
    // legend
    let legend_y = 64;
    for (k, (colour, name)) in [(SR, "success rate (Wilson)"), (SPL, "SPL (bootstrap)")]
        .into_iter()
        .enumerate()
    {
        let x = LEFT as i32 + k as i32 * 240;
        draw_filled_rect_mut(&mut img, Rect::at(x, legend_y).of_size(16, 16), colour);
        draw_text_mut(&mut img, INK, x + 22, legend_y, PxScale::from(16.0), &font, name);
    }
    // axis and grid
    for tick in 0..=5 {
        let v = tick as f64 / 5.0;
        let y = y_of(v);
        draw_line_segment_mut(&mut img, (LEFT as f32, y), ((width - RIGHT) as f32, y), GRID);
        let label = format!("{v:.1}");
        let (tw, th) = text_size(PxScale::from(15.0), &font, &label);
        draw_text_mut(
            &mut img,
            INK,
            LEFT as i32 - tw as i32 - 8,
            y as i32 - th as i32 / 2 - 2,
            PxScale::from(15.0),
            &font,
            &label,
        );
    }
    let base = y_of(0.0);
    draw_line_segment_mut(&mut img, (LEFT as f32, base), ((width - RIGHT) as f32, base), INK);
    draw_line_segment_mut(&mut img, (LEFT as f32, TOP as f32), (LEFT as f32, base), INK);

    // overall apart from the categories
    let split = (LEFT + GROUP_W) as f32;
    for y in (TOP..base as u32).step_by(8) {
        draw_line_segment_mut(&mut img, (split, y as f32), (split, (y + 4) as f32), INK);
    }
    for (k, (name, g)) in groups.iter().enumerate() {
        let x0 = LEFT + GROUP_W * k as u32;
        let bar_w = 36u32;
        let gap = (GROUP_W - 2 * bar_w) / 3;
        for (b, (i, colour)) in [(&g.success_rate, SR), (&g.spl, SPL)].into_iter().enumerate() {
            let x = x0 + gap + b as u32 * (bar_w + gap);
            bar(&mut img, x, bar_w, i, colour, &y_of, base);
            // the value under its bar, in the bar's colour
            let value = format!("{:.2}", i.value);
            let scale = PxScale::from(13.0);
            let (tw, _) = text_size(scale, &font, &value);
            let cx = (x + bar_w / 2) as i32;
            draw_text_mut(
                &mut img,
                colour,
                cx - tw as i32 / 2,
                base as i32 + 6,
                scale,
                &font,
                &value,
            );
        }
        for (line, text) in [(0, name.clone()), (1, format!("n={}", g.episodes))] {
            let scale = PxScale::from(if line == 0 { 15.0 } else { 13.0 });
            let (tw, _) = text_size(scale, &font, &text);
            let cx = x0 as i32 + GROUP_W as i32 / 2;
            draw_text_mut(
                &mut img,
                INK,
                cx - tw as i32 / 2,
                base as i32 + 28 + line * 20,
                scale,
                &font,
                &text,
            );
        }
    }
    Ok(img)
}

/// One bar from 0 to the value, and its interval as a whisker with caps.
fn bar(img: &mut RgbImage, x: u32, w: u32, i: &Interval, colour: Rgb<u8>, y_of: &dyn Fn(f64) -> f32, base: f32) {
    let top = y_of(i.value);
    let h = (base - top).round() as u32;
    if h > 0 {
        draw_filled_rect_mut(img, Rect::at(x as i32, top.round() as i32).of_size(w, h), colour);
    }
    let cx = (x + w / 2) as f32;
    let (lo, hi) = (y_of(i.low), y_of(i.high));
    for dx in [-1.0, 0.0, 1.0] {
        draw_line_segment_mut(img, (cx + dx, lo), (cx + dx, hi), WHISKER);
    }
    for y in [lo, hi] {
        for dy in [0.0, 1.0] {
            draw_line_segment_mut(img, (cx - 8.0, y + dy), (cx + 8.0, y + dy), WHISKER);
        }
    }
}
