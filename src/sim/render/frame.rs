//! What a frame holds and how its layers are chosen and counted.

use std::collections::HashMap;

/// Which images a render produces. Depth, instance ids and stair ids come
/// from the same z-buffer; asking only for depth skips colour and id writes
/// entirely.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layers {
    pub rgb: bool,
    pub depth: bool,
    pub instance: bool,
    /// Stair ids: which stair's steps each pixel sees.
    pub stairs: bool,
}

impl Layers {
    /// RGB, depth and instance ids (no stair ids).
    pub const ALL: Layers = Layers {
        rgb: true,
        depth: true,
        instance: true,
        stairs: false,
    };
    /// Every layer: RGB, depth, instance ids and stair ids, what the
    /// environment renders each step for the agent and its simulated detector.
    pub const SENSORS: Layers = Layers {
        rgb: true,
        depth: true,
        instance: true,
        stairs: true,
    };
    /// Depth only (the agent's mapping input; the fastest mode).
    pub const DEPTH: Layers = Layers {
        rgb: false,
        depth: true,
        instance: false,
        stairs: false,
    };
    /// Colour only (a view drawn on request).
    pub const RGB: Layers = Layers {
        rgb: true,
        depth: false,
        instance: false,
        stairs: false,
    };
    /// Depth, instance ids and stair ids: the env's per-step sensors and
    /// detector input (the colour image is drawn on request).
    pub const PERCEPTION: Layers = Layers {
        rgb: false,
        depth: true,
        instance: true,
        stairs: true,
    };
    /// RGB and depth, what the agent itself sees.
    pub const RGB_DEPTH: Layers = Layers {
        rgb: true,
        depth: true,
        instance: false,
        stairs: false,
    };
    /// Instance ids only (counting what is in view).
    pub const INSTANCE: Layers = Layers {
        rgb: false,
        depth: false,
        instance: true,
        stairs: false,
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
    /// `Scene::objects()`, 0 for structure or nothing. Stairs are structure
    /// here (0): their ids are a layer of their own.
    pub instance: &'a [u32],
    /// Stair id per pixel: 1-based index into `Scene::stairs` of the stair
    /// whose steps the pixel sees, 0 elsewhere (stairwell walls included).
    pub stairs: &'a [u16],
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
