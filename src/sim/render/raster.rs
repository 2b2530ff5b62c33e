//! The scanline z-buffer rasterizer.
//!
//! Per frame: cull chunks against the view frustum by their bounding boxes,
//! draw the rest front to back, skipping those hidden behind what is drawn
//! already ([`super::occlusion`]), move the surviving vertices into camera space, drop back faces using the
//! triangle's plane (no vertex work), clip at the near plane, and fill rows of
//! pixel centres. Depth is tested on 1/z, which is affine in screen space;
//! each triangle's 1/z plane is taken from its exact camera-space plane, so
//! near-plane clipping never disturbs depth. One pass writes 1/z, colour and
//! instance id; a final pass turns 1/z into planar depth.

use glam::Vec3;

use super::camera::{Camera, CameraFrame, Pose};
use super::frame::{FrameRef, Layers};
use super::mesh::{SceneMesh, Triangle};
use super::occlusion::{Footprint, Tiles, View, footprint};
use super::palette;

/// Renders frames of one camera, keeping its buffers between frames so that a
/// warmed-up renderer allocates nothing.
#[derive(Debug)]
pub struct Renderer {
    camera: Camera,
    w: usize,
    h: usize,
    focal: f32,
    inv_z: Vec<f32>,
    depth: Vec<f32>,
    rgb: Vec<u8>,
    instance: Vec<u32>,
    stairs: Vec<u16>,
    /// The layers the last render produced (what [`Renderer::frame`] returns).
    last: Option<Layers>,
    /// Index of the triangle seen at each pixel (the triangle count where
    /// none is); colour and id are resolved from it after the pass.
    visible: Vec<u32>,
    /// Pixel-centre x coordinates `i + 0.5` of one row, for vectorised spans.
    xs: Vec<f32>,
    cam: Vec<Vec3>,
    /// Coarse depth per tile, for skipping hidden chunks.
    tiles: Tiles,
    /// The frame's chunks in view: nearest depth, index, screen footprint.
    order: Vec<(f32, u32, Footprint)>,
    /// Draw front to back and skip hidden chunks (on unless switched off).
    occlusion: bool,
}

/// The 1/z plane of a triangle in screen space: `A x + B y + C`.
#[derive(Clone, Copy)]
struct Plane {
    a: f32,
    b: f32,
    c: f32,
}

impl Renderer {
    /// A renderer for `camera`, with its frame buffers allocated.
    pub fn new(camera: &Camera) -> Renderer {
        let (w, h) = (camera.width as usize, camera.height as usize);
        Renderer {
            camera: camera.clone(),
            w,
            h,
            focal: camera.focal_px(),
            inv_z: vec![0.0; w * h],
            depth: vec![0.0; w * h],
            rgb: vec![0; w * h * 3],
            instance: vec![0; w * h],
            stairs: vec![0; w * h],
            last: None,
            visible: vec![0; w * h],
            xs: (0..w).map(|i| i as f32 + 0.5).collect(),
            cam: Vec::new(),
            tiles: Tiles::new(w, h),
            order: Vec::new(),
            occlusion: true,
        }
    }

    /// Switch occlusion culling off (or on again). Off, every chunk in the
    /// view frustum is drawn in mesh order: the same depth and nearly the
    /// same ids (surfaces at exactly equal depth may swap), at about 1.3x
    /// the cost. For comparing the two, in `pigeon bench render` and tests.
    pub fn set_occlusion_culling(&mut self, on: bool) {
        self.occlusion = on;
    }

    /// The camera this renderer draws with.
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// Draw `mesh` from `pose`, producing the requested layers.
    pub fn render(&mut self, mesh: &SceneMesh, pose: &Pose, layers: Layers) -> FrameRef<'_> {
        let fr = self.camera.frame(pose);
        self.render_from(mesh, &fr, layers)
    }

    /// Draw `mesh` from a camera frame (as [`CameraFrame::looking`] makes
    /// from an observation's pose), producing the requested layers.
    pub fn render_from(&mut self, mesh: &SceneMesh, fr: &CameraFrame, layers: Layers) -> FrameRef<'_> {
        if layers.rgb || layers.instance || layers.stairs {
            self.draw::<true>(mesh, fr);
        } else {
            self.draw::<false>(mesh, fr);
        }
        self.finish(mesh, layers);
        self.last = Some(layers);
        self.frame()
    }

    /// The last rendered frame again (its buffers stay until the next
    /// render); every layer is empty before the first render.
    pub fn frame(&self) -> FrameRef<'_> {
        let layers = self.last.unwrap_or(Layers {
            rgb: false,
            depth: false,
            instance: false,
            stairs: false,
        });
        FrameRef {
            width: self.w as u32,
            height: self.h as u32,
            rgb: if layers.rgb { &self.rgb } else { &[] },
            depth: if layers.depth { &self.depth } else { &[] },
            instance: if layers.instance { &self.instance } else { &[] },
            stairs: if layers.stairs { &self.stairs } else { &[] },
        }
    }

    /// Turn 1/z into depth and resolve colour and ids from the triangle seen
    /// at each pixel.
    fn finish(&mut self, mesh: &SceneMesh, layers: Layers) {
        if layers.depth {
            for (d, &iz) in self.depth.iter_mut().zip(&self.inv_z) {
                *d = if iz > 0.0 { 1.0 / iz } else { f32::INFINITY };
            }
        }
        // `visible` holds the background entry where nothing was drawn
        let bg = palette::BACKGROUND;
        let background = [u32::from_le_bytes([bg[0], bg[1], bg[2], 0])];
        // a mesh that was never built has no tables: everything is background
        let (colours, ids): (&[u32], &[u32]) = if mesh.colour_lut.is_empty() || mesh.instance_lut.is_empty() {
            (&background, &[0])
        } else {
            (&mesh.colour_lut, &mesh.instance_lut)
        };
        let last = colours.len().min(ids.len()) - 1;
        if layers.rgb {
            let n = self.visible.len();
            let rgb = &mut self.rgb[..n * 3];
            // write 4 bytes per pixel (the 4th is overwritten by the next one)
            for (k, &t) in self.visible[..n - 1].iter().enumerate() {
                let c = colours[(t as usize).min(last)].to_le_bytes();
                rgb[k * 3..k * 3 + 4].copy_from_slice(&c);
            }
            let c = colours[(self.visible[n - 1] as usize).min(last)].to_le_bytes();
            rgb[(n - 1) * 3..n * 3].copy_from_slice(&c[..3]);
        }
        if layers.instance {
            for (id, &t) in self.instance.iter_mut().zip(&self.visible) {
                *id = ids[(t as usize).min(last)];
            }
        }
        if layers.stairs {
            let stairs: &[u16] = if mesh.stair_lut.is_empty() {
                &[0]
            } else {
                &mesh.stair_lut
            };
            let last = stairs.len() - 1;
            for (id, &t) in self.stairs.iter_mut().zip(&self.visible) {
                *id = stairs[(t as usize).min(last)];
            }
        }
    }

    fn draw<const VIS: bool>(&mut self, mesh: &SceneMesh, fr: &CameraFrame) {
        self.inv_z.fill(0.0);
        if VIS {
            self.visible.fill(mesh.triangles.len() as u32);
        }
        if mesh.positions.is_empty() {
            return;
        }
        if self.cam.len() < mesh.positions.len() {
            self.cam.resize(mesh.positions.len(), Vec3::ZERO);
        }
        let (near, far) = (self.camera.near, self.camera.far);
        let tx = self.w as f32 * 0.5 / self.focal * 1.01 + 1e-3;
        let ty = self.h as f32 * 0.5 / self.focal * 1.01 + 1e-3;
        // frustum side planes through the eye, inward normals in world space
        let sides = [
            fr.right + fr.forward * tx,
            -fr.right + fr.forward * tx,
            fr.down + fr.forward * ty,
            -fr.down + fr.forward * ty,
        ];
        if !self.occlusion {
            for (k, chunk) in mesh.chunks.iter().enumerate() {
                if box_in_view(fr, &sides, chunk.lo, chunk.hi, near, far) {
                    self.chunk::<VIS>(mesh, k, fr, tx, ty);
                }
            }
            return;
        }
        let view = View {
            near,
            tx,
            ty,
            focal: self.focal,
            w: self.w,
            h: self.h,
        };
        let mut order = std::mem::take(&mut self.order);
        order.clear();
        for (k, chunk) in mesh.chunks.iter().enumerate() {
            if box_in_view(fr, &sides, chunk.lo, chunk.hi, near, far) {
                let (foot, z_min) = footprint(fr, chunk.lo, chunk.hi, &view);
                if foot != Footprint::Off {
                    order.push((z_min, k as u32, foot));
                }
            }
        }
        order.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        self.tiles.clear();
        for &(_, k, foot) in &order {
            if !self.tiles.hidden(foot, &self.inv_z, self.w) {
                self.chunk::<VIS>(mesh, k as usize, fr, tx, ty);
                self.tiles.drawn(foot);
            }
        }
        self.order = order;
    }

    /// Draw chunk `k`: its vertices into camera space, then its triangles.
    fn chunk<const VIS: bool>(&mut self, mesh: &SceneMesh, k: usize, fr: &CameraFrame, tx: f32, ty: f32) {
        let chunk = &mesh.chunks[k];
        let (v0, v1) = (chunk.verts.start as usize, chunk.verts.end as usize);
        for (c, p) in self.cam[v0..v1].iter_mut().zip(&mesh.positions[v0..v1]) {
            *c = fr.to_camera(*p);
        }
        let (t0, t1) = (chunk.tris.start as usize, chunk.tris.end as usize);
        for (t, tri) in mesh.triangles[t0..t1].iter().enumerate() {
            self.triangle::<VIS>(fr, tri, (t0 + t) as u32, tx, ty);
        }
    }

    #[inline]
    fn triangle<const VIS: bool>(&mut self, fr: &CameraFrame, tri: &Triangle, index: u32, tx: f32, ty: f32) {
        let d = tri.offset - tri.normal.dot(fr.eye);
        if d > -1e-6 {
            return; // back face or edge-on
        }
        let (near, far) = (self.camera.near, self.camera.far);
        let p = [
            self.cam[tri.v[0] as usize],
            self.cam[tri.v[1] as usize],
            self.cam[tri.v[2] as usize],
        ];
        if p[0].z < near && p[1].z < near && p[2].z < near {
            return;
        }
        if p[0].z > far && p[1].z > far && p[2].z > far {
            return;
        }
        // wholly outside one side of the view
        if (p[0].x > tx * p[0].z && p[1].x > tx * p[1].z && p[2].x > tx * p[2].z)
            || (p[0].x < -tx * p[0].z && p[1].x < -tx * p[1].z && p[2].x < -tx * p[2].z)
            || (p[0].y > ty * p[0].z && p[1].y > ty * p[1].z && p[2].y > ty * p[2].z)
            || (p[0].y < -ty * p[0].z && p[1].y < -ty * p[1].z && p[2].y < -ty * p[2].z)
        {
            return;
        }
        let n = fr.dir_to_camera(tri.normal);
        let f = self.focal;
        let (cx, cy) = (self.w as f32 * 0.5, self.h as f32 * 0.5);
        let plane = Plane {
            a: n.x / (f * d),
            b: n.y / (f * d),
            c: (n.z - (n.x * cx + n.y * cy) / f) / d,
        };
        let project = |q: Vec3| [cx + f * q.x / q.z, cy + f * q.y / q.z];
        let inside = [p[0].z >= near, p[1].z >= near, p[2].z >= near];
        if inside[0] && inside[1] && inside[2] {
            self.fill::<VIS>([project(p[0]), project(p[1]), project(p[2])], plane, index);
            return;
        }
        // near-plane clip: walk the edges, always interpolating from the
        // inside vertex so a shared edge clips to the same point in both
        // triangles
        let mut poly = [[0.0f32; 2]; 4];
        let mut k = 0;
        for i in 0..3 {
            let j = (i + 1) % 3;
            if inside[i] {
                poly[k] = project(p[i]);
                k += 1;
            }
            if inside[i] != inside[j] {
                let (a, b) = if inside[i] { (p[i], p[j]) } else { (p[j], p[i]) };
                let t = (a.z - near) / (a.z - b.z);
                let q = a + (b - a) * t;
                poly[k] = project(Vec3::new(q.x, q.y, near));
                k += 1;
            }
        }
        for i in 1..k.saturating_sub(1) {
            self.fill::<VIS>([poly[0], poly[i], poly[i + 1]], plane, index);
        }
    }

    /// Fill the pixel centres inside a screen triangle (half-open on the
    /// right and bottom, so shared edges are drawn once and without gaps).
    #[inline]
    fn fill<const VIS: bool>(&mut self, v: [[f32; 2]; 3], pl: Plane, index: u32) {
        let mut v = v;
        if v[1][1] < v[0][1] {
            v.swap(0, 1);
        }
        if v[2][1] < v[1][1] {
            v.swap(1, 2);
        }
        if v[1][1] < v[0][1] {
            v.swap(0, 1);
        }
        let [top, mid, bot] = v;
        if bot[1] - top[1] <= 0.0 || bot[1].is_nan() || top[1].is_nan() {
            return;
        }
        let (w, h) = (self.w, self.h);
        let row0 = ceil_index(top[1] - 0.5, h);
        let row1 = ceil_index(bot[1] - 0.5, h);
        if row0 >= row1 {
            return;
        }
        let edge = |a: [f32; 2], b: [f32; 2]| {
            let slope = if b[1] > a[1] {
                (b[0] - a[0]) / (b[1] - a[1])
            } else {
                0.0
            };
            (a, slope)
        };
        let long = edge(top, bot);
        let upper = edge(top, mid);
        let lower = edge(mid, bot);
        for j in row0..row1 {
            let y = j as f32 + 0.5;
            let xl = long.0[0] + (y - long.0[1]) * long.1;
            let e = if y < mid[1] { upper } else { lower };
            let xs = e.0[0] + (y - e.0[1]) * e.1;
            let (xa, xb) = if xl < xs { (xl, xs) } else { (xs, xl) };
            let i0 = ceil_index(xa - 0.5, w);
            let i1 = ceil_index(xb - 0.5, w);
            if i0 >= i1 {
                continue;
            }
            let base = j * w;
            let row_c = pl.b * y + pl.c;
            let zrow = &mut self.inv_z[base + i0..base + i1];
            let xrow = &self.xs[i0..i1];
            if VIS {
                let vrow = &mut self.visible[base + i0..base + i1];
                span_visible(zrow, vrow, xrow, pl.a, row_c, index);
            } else {
                for (z, &x) in zrow.iter_mut().zip(xrow) {
                    let iz = pl.a * x + row_c;
                    *z = if iz > *z { iz } else { *z };
                }
            }
        }
    }
}

/// Depth-test one span and record the triangle index where it wins. Written
/// in blocks of 8 with branch-free selects so the compiler vectorises it.
#[inline]
fn span_visible(z: &mut [f32], t: &mut [u32], x: &[f32], a: f32, c: f32, index: u32) {
    const B: usize = 8;
    let n = z.len().min(t.len()).min(x.len());
    let (z, t, x) = (&mut z[..n], &mut t[..n], &x[..n]);
    let mut zc = z.chunks_exact_mut(B);
    let mut tc = t.chunks_exact_mut(B);
    let mut xc = x.chunks_exact(B);
    for ((zb, tb), xb) in (&mut zc).zip(&mut tc).zip(&mut xc) {
        for l in 0..B {
            let iz = a * xb[l] + c;
            let mask = ((iz > zb[l]) as u32).wrapping_neg();
            zb[l] = if iz > zb[l] { iz } else { zb[l] };
            tb[l] = (tb[l] & !mask) | (index & mask);
        }
    }
    for ((zp, tp), &xp) in zc
        .into_remainder()
        .iter_mut()
        .zip(tc.into_remainder().iter_mut())
        .zip(xc.remainder())
    {
        let iz = a * xp + c;
        let mask = ((iz > *zp) as u32).wrapping_neg();
        *zp = if iz > *zp { iz } else { *zp };
        *tp = (*tp & !mask) | (index & mask);
    }
}

/// `ceil(v)` clamped to `[0, n]` as an index, without calling libm.
#[inline]
fn ceil_index(v: f32, n: usize) -> usize {
    if v.is_nan() || v <= 0.0 {
        return 0;
    }
    if v >= n as f32 {
        return n;
    }
    let i = v as usize;
    if (i as f32) < v { i + 1 } else { i }
}

/// Is any part of the box `[lo, hi]` possibly in view (conservative)?
fn box_in_view(fr: &CameraFrame, sides: &[Vec3; 4], lo: Vec3, hi: Vec3, near: f32, far: f32) -> bool {
    let farthest = |n: Vec3| {
        Vec3::new(
            if n.x >= 0.0 { hi.x } else { lo.x },
            if n.y >= 0.0 { hi.y } else { lo.y },
            if n.z >= 0.0 { hi.z } else { lo.z },
        )
    };
    if (farthest(fr.forward) - fr.eye).dot(fr.forward) < near {
        return false;
    }
    if (farthest(-fr.forward) - fr.eye).dot(fr.forward) > far {
        return false;
    }
    sides.iter().all(|&n| (farthest(n) - fr.eye).dot(n) >= 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn render_an_empty_mesh_is_all_background() {
        let camera = Camera {
            width: 8,
            height: 6,
            ..Camera::default()
        };
        let mut r = Renderer::new(&camera);
        let pose = Pose {
            x: 0.0,
            y: 0.0,
            floor: 0,
            z: 0.0,
            yaw: 0.0,
            pitch: 0.0,
        };
        let frame = r.render(&SceneMesh::default(), &pose, Layers::ALL);
        assert!(frame.depth.iter().all(|d| d.is_infinite()));
        assert!(frame.instance.iter().all(|&i| i == 0));
        assert!(frame.rgb.chunks(3).all(|p| p == palette::BACKGROUND));
    }
}
