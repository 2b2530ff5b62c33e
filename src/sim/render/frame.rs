//! What a frame holds and how its layers are chosen and counted.

use std::collections::HashMap;

/// Which images a render produces. Depth and instance ids come from the same
/// z-buffer; asking only for depth skips colour and id writes entirely.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layers {
    pub rgb: bool,
    pub depth: bool,
    pub instance: bool,
}

impl Layers {
    /// RGB, depth and instance ids.
    pub const ALL: Layers = Layers {
        rgb: true,
        depth: true,
        instance: true,
    };
    /// Depth only (the agent's mapping input; the fastest mode).
    pub const DEPTH: Layers = Layers {
        rgb: false,
        depth: true,
        instance: false,
    };
    /// RGB and depth, what the agent itself sees.
    pub const RGB_DEPTH: Layers = Layers {
        rgb: true,
        depth: true,
        instance: false,
    };
}

/// A rendered frame, borrowed from the [`super::Renderer`] that drew it (its
/// buffers are reused by the next render). Row-major, top row first. A layer
/// that was not asked for is an empty slice.
#[derive(Debug, Clone, Copy)]
pub struct FrameRef<'a> {
    pub width: u32,
    pub height: u32,
    /// `width * height * 3` bytes, RGB.
    pub rgb: &'a [u8],
    /// Planar depth along the optical axis, metres; `f32::INFINITY` where no
    /// surface was hit (sky through a window). Raw: not clamped to the
    /// sensor's 0.5-5.0 m range, which is the consumer's job.
    pub depth: &'a [f32],
    /// Instance id per pixel: 1-based position of the object in
    /// `Scene::objects()`, 0 for structure or nothing.
    pub instance: &'a [u32],
}

/// Exact pixel count of every object id in an instance image (id 0, the
/// structure, is left out). This is the confirmation reward's target.
pub fn instance_pixel_counts(instance: &[u32]) -> HashMap<u32, u32> {
    let mut counts = HashMap::new();
    for &id in instance {
        if id != 0 {
            *counts.entry(id).or_insert(0) += 1;
        }
    }
    counts
}

/// The same counts into a dense vector indexed by id (`counts[id]`), reusing
/// its storage: no allocation per frame once it has grown to the largest id.
pub fn instance_pixel_counts_into(instance: &[u32], counts: &mut Vec<u32>) {
    counts.iter_mut().for_each(|c| *c = 0);
    let max = instance.iter().copied().max().unwrap_or(0) as usize;
    if max >= counts.len() {
        counts.resize(max + 1, 0);
    }
    for &id in instance {
        counts[id as usize] += 1;
    }
    if let Some(c) = counts.first_mut() {
        *c = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn render_counts_agree_between_sparse_and_dense() {
        let ids = [0, 3, 3, 1, 0, 3, 7];
        let sparse = instance_pixel_counts(&ids);
        let mut dense = Vec::new();
        instance_pixel_counts_into(&ids, &mut dense);
        assert_eq!(sparse.len(), 3);
        assert_eq!(sparse[&3], 3);
        for (id, n) in dense.iter().enumerate().skip(1) {
            assert_eq!(sparse.get(&(id as u32)).copied().unwrap_or(0), *n);
        }
        assert_eq!(dense[0], 0);
    }
}
