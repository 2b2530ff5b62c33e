//! Coarse occlusion for the rasterizer: a frame's chunks are drawn front to
//! back, and a chunk whose whole screen rectangle already holds nearer
//! surfaces is skipped before any of its vertices is transformed.
//!
//! Indoors most of what lies in the view frustum is hidden behind the walls
//! of the room the camera is in (the renderer's fill ran at about 3 times
//! the pixel count before this). The test is conservative: a chunk is
//! skipped only when no pixel of it could pass the depth test, so the frame
//! is the one the plain z-buffer would give, up to which of two surfaces at
//! exactly the same depth wins a pixel.

use glam::Vec3;

use super::camera::CameraFrame;

/// Tile side in pixels.
const TILE: usize = 8;

/// A chunk must be this much farther (relative, in 1/z) than what a tile
/// holds to count as hidden: a margin over the rounding of the per-pixel
/// 1/z planes.
const MARGIN: f32 = 1e-3;

/// Where a chunk's bounding box falls on the screen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Footprint {
    /// Nothing of it can cover a pixel centre.
    Off,
    /// Pixel rectangle `[x0, x1) x [y0, y1)` and the largest 1/z in the box.
    Rect {
        x0: usize,
        x1: usize,
        y0: usize,
        y1: usize,
        inv_z: f32,
    },
}

/// The smallest 1/z (the farthest surface, 0 where nothing is drawn) per
/// tile of the frame, refreshed lazily from the frame's 1/z buffer.
#[derive(Debug, Default)]
pub(super) struct Tiles {
    cols: usize,
    min_inv_z: Vec<f32>,
    dirty: Vec<bool>,
}

impl Tiles {
    /// Tiles for a `w x h` frame, all empty.
    pub(super) fn new(w: usize, h: usize) -> Tiles {
        let (cols, rows) = (w.div_ceil(TILE), h.div_ceil(TILE));
        Tiles {
            cols,
            min_inv_z: vec![0.0; cols * rows],
            dirty: vec![false; cols * rows],
        }
    }

    /// Forget the last frame (its 1/z buffer has been cleared to 0).
    pub(super) fn clear(&mut self) {
        self.min_inv_z.fill(0.0);
        self.dirty.fill(false);
    }

    /// Pixels in `foot` may have changed.
    pub(super) fn drawn(&mut self, foot: Footprint) {
        if let Footprint::Rect { x0, x1, y0, y1, .. } = foot {
            for ty in y0 / TILE..=(y1 - 1) / TILE {
                let row = ty * self.cols;
                self.dirty[row + x0 / TILE..=row + (x1 - 1) / TILE].fill(true);
            }
        }
    }

    /// Is everything in `foot` behind what the frame already holds? `inv_z`
    /// is the frame's 1/z buffer, `w` its width.
    pub(super) fn hidden(&mut self, foot: Footprint, inv_z: &[f32], w: usize) -> bool {
        let Footprint::Rect {
            x0,
            x1,
            y0,
            y1,
            inv_z: nearest,
        } = foot
        else {
            return false;
        };
        let limit = nearest * (1.0 + MARGIN);
        for ty in y0 / TILE..=(y1 - 1) / TILE {
            for tx in x0 / TILE..=(x1 - 1) / TILE {
                let t = ty * self.cols + tx;
                if self.dirty[t] {
                    self.min_inv_z[t] = tile_min(inv_z, w, tx, ty);
                    self.dirty[t] = false;
                }
                if self.min_inv_z[t] <= limit {
                    return false;
                }
            }
        }
        true
    }
}

/// The smallest 1/z of tile (tx, ty).
fn tile_min(inv_z: &[f32], w: usize, tx: usize, ty: usize) -> f32 {
    let h = inv_z.len() / w;
    let (c0, c1) = (tx * TILE, ((tx + 1) * TILE).min(w));
    // a plain compare (1/z is never NaN) rather than `f32::min`, whose NaN
    // rule keeps the loop from vectorising
    let mut m = [f32::INFINITY; TILE];
    for r in ty * TILE..((ty + 1) * TILE).min(h) {
        for (k, &z) in inv_z[r * w + c0..r * w + c1].iter().enumerate() {
            let slot = &mut m[k % TILE];
            *slot = if z < *slot { z } else { *slot };
        }
    }
    m.into_iter().fold(f32::INFINITY, |a, b| if b < a { b } else { a })
}

/// The view volume in camera space: the near plane and the four sides
/// (half-slopes `tx`, `ty` of the frustum, as the rasterizer culls with).
#[derive(Debug, Clone, Copy)]
pub(super) struct View {
    pub near: f32,
    pub tx: f32,
    pub ty: f32,
    pub focal: f32,
    pub w: usize,
    pub h: usize,
}

/// The box's corners in camera space, corner k taking hi on axis a when bit a of k is set.
const FACES: [[usize; 4]; 6] = [
    [0, 2, 6, 4],
    [1, 3, 7, 5],
    [0, 1, 5, 4],
    [2, 3, 7, 6],
    [0, 1, 3, 2],
    [4, 5, 7, 6],
];

/// Where the part of box `[lo, hi]` inside the view volume falls on the
/// screen, and its nearest camera depth (for front-to-back order). The box
/// is clipped to the view first, so a room's floor reaching under the
/// camera still gets the depth of the floor the camera can see.
pub(super) fn footprint(fr: &CameraFrame, lo: Vec3, hi: Vec3, view: &View) -> (Footprint, f32) {
    let corners: [Vec3; 8] = std::array::from_fn(|k| {
        fr.to_camera(Vec3::new(
            if k & 1 == 0 { lo.x } else { hi.x },
            if k & 2 == 0 { lo.y } else { hi.y },
            if k & 4 == 0 { lo.z } else { hi.z },
        ))
    });
    // signed distances inside the view volume are >= 0
    let planes = [
        |q: Vec3, v: &View| q.z - v.near,
        |q: Vec3, v: &View| v.tx * q.z - q.x,
        |q: Vec3, v: &View| v.tx * q.z + q.x,
        |q: Vec3, v: &View| v.ty * q.z - q.y,
        |q: Vec3, v: &View| v.ty * q.z + q.y,
    ];
    let (cx, cy) = (view.w as f32 * 0.5, view.h as f32 * 0.5);
    let mut z_min = f32::INFINITY;
    let (mut xa, mut xb, mut ya, mut yb) = (f32::INFINITY, f32::NEG_INFINITY, f32::INFINITY, f32::NEG_INFINITY);
    let mut poly = [Vec3::ZERO; 12];
    let mut next = [Vec3::ZERO; 12];
    for face in FACES {
        let mut n = 4;
        for (slot, &c) in poly.iter_mut().zip(&face) {
            *slot = corners[c];
        }
        for plane in planes {
            let mut m = 0;
            for i in 0..n {
                let (a, b) = (poly[i], poly[(i + 1) % n]);
                let (da, db) = (plane(a, view), plane(b, view));
                if da >= 0.0 {
                    next[m] = a;
                    m += 1;
                }
                if (da >= 0.0) != (db >= 0.0) {
                    next[m] = a + (b - a) * (da / (da - db));
                    m += 1;
                }
            }
            n = m;
            poly[..n].copy_from_slice(&next[..n]);
            if n == 0 {
                break;
            }
        }
        for q in &poly[..n] {
            let z = q.z.max(view.near);
            z_min = z_min.min(z);
            let (sx, sy) = (cx + view.focal * q.x / z, cy + view.focal * q.y / z);
            xa = xa.min(sx);
            xb = xb.max(sx);
            ya = ya.min(sy);
            yb = yb.max(sy);
        }
    }
    if !(xa.is_finite() && xb.is_finite() && ya.is_finite() && yb.is_finite()) {
        return (Footprint::Off, z_min);
    }
    // every pixel whose centre may lie in [xa, xb] x [ya, yb]
    let x0 = (xa - 0.5).floor().max(0.0);
    let y0 = (ya - 0.5).floor().max(0.0);
    let x1 = (xb + 0.5).ceil().min(view.w as f32);
    let y1 = (yb + 0.5).ceil().min(view.h as f32);
    if x0 >= x1 || y0 >= y1 {
        return (Footprint::Off, z_min);
    }
    let foot = Footprint::Rect {
        x0: x0 as usize,
        x1: x1 as usize,
        y0: y0 as usize,
        y1: y1 as usize,
        inv_z: 1.0 / z_min,
    };
    (foot, z_min)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame() -> CameraFrame {
        CameraFrame {
            eye: Vec3::ZERO,
            right: Vec3::X,
            down: Vec3::NEG_Z,
            forward: Vec3::Y,
        }
    }

    const VIEW: View = View {
        near: 0.1,
        tx: 1.0,
        ty: 0.75,
        focal: 16.0,
        w: 32,
        h: 24,
    };

    /// A wall at depth 2 over the whole frame, drawn.
    fn wall() -> (Tiles, Vec<f32>) {
        let mut tiles = Tiles::new(VIEW.w, VIEW.h);
        let whole = Footprint::Rect {
            x0: 0,
            x1: VIEW.w,
            y0: 0,
            y1: VIEW.h,
            inv_z: 0.5,
        };
        tiles.drawn(whole);
        (tiles, vec![0.5; VIEW.w * VIEW.h])
    }

    #[test]
    fn a_box_behind_a_full_wall_is_hidden_and_one_in_front_is_not() {
        let (mut tiles, inv_z) = wall();
        let (far, z) = footprint(&frame(), Vec3::new(-0.1, 3.0, -0.1), Vec3::new(0.1, 3.2, 0.1), &VIEW);
        assert!((z - 3.0).abs() < 1e-5);
        assert!(tiles.hidden(far, &inv_z, VIEW.w));
        let (near, _) = footprint(&frame(), Vec3::new(-0.1, 1.0, -0.1), Vec3::new(0.1, 1.2, 0.1), &VIEW);
        assert!(!tiles.hidden(near, &inv_z, VIEW.w));
    }

    #[test]
    fn a_hole_in_the_wall_keeps_what_is_behind_it() {
        let (mut tiles, mut inv_z) = wall();
        inv_z[12 * VIEW.w + 16] = 0.0; // one pixel sees nothing, at the centre
        let (far, _) = footprint(&frame(), Vec3::new(-0.1, 3.0, -0.1), Vec3::new(0.1, 3.2, 0.1), &VIEW);
        assert!(!tiles.hidden(far, &inv_z, VIEW.w));
    }

    #[test]
    fn a_floor_under_the_camera_gets_the_depth_where_the_view_meets_it() {
        // a floor 1 m below the eye, from 5 m behind to 10 m ahead: the
        // lowest view ray (slope 0.75) meets it at depth 1 / 0.75
        let (foot, z) = footprint(&frame(), Vec3::new(-5.0, -5.0, -1.0), Vec3::new(5.0, 10.0, -1.0), &VIEW);
        assert!((z - 1.0 / 0.75).abs() < 1e-3, "{z}");
        let Footprint::Rect { y0, y1, .. } = foot else {
            panic!("{foot:?}")
        };
        assert_eq!(y1, VIEW.h);
        assert!(y0 >= VIEW.h / 2 - 1, "{y0}");
    }

    #[test]
    fn boxes_behind_or_beside_the_view_are_off() {
        let (a, _) = footprint(&frame(), Vec3::new(-1.0, -3.0, -1.0), Vec3::new(1.0, -2.0, 1.0), &VIEW);
        assert_eq!(a, Footprint::Off);
        let (b, _) = footprint(&frame(), Vec3::new(50.0, 1.0, -0.1), Vec3::new(51.0, 1.2, 0.1), &VIEW);
        assert_eq!(b, Footprint::Off);
    }
}
