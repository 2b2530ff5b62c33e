//! The scanline z-buffer rasterizer.
//!
//! Per frame: cull chunks against the view frustum by their bounding boxes,
//! move the surviving vertices into camera space, drop back faces using the
//! triangle's plane (no vertex work), clip at the near plane, and fill rows of
//! pixel centres. Depth is tested on 1/z, which is affine in screen space;
//! each triangle's 1/z plane is taken from its exact camera-space plane, so
//! near-plane clipping never disturbs depth. One pass writes 1/z, colour and
//! instance id; a final pass turns 1/z into planar depth.

use glam::Vec3;

use super::camera::{Camera, CameraFrame, Pose};
use super::frame::{FrameRef, Layers};
use super::mesh::{SceneMesh, Triangle};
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
    cam: Vec<Vec3>,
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
            cam: Vec::new(),
        }
    }

    /// The camera this renderer draws with.
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// Draw `mesh` from `pose`, producing the requested layers.
    pub fn render(&mut self, mesh: &SceneMesh, pose: &Pose, layers: Layers) -> FrameRef<'_> {
        match (layers.rgb, layers.instance) {
            (true, true) => self.draw::<true, true>(mesh, pose),
            (true, false) => self.draw::<true, false>(mesh, pose),
            (false, true) => self.draw::<false, true>(mesh, pose),
            (false, false) => self.draw::<false, false>(mesh, pose),
        }
        self.finish(layers)
    }

    fn finish(&mut self, layers: Layers) -> FrameRef<'_> {
        if layers.depth || layers.rgb {
            let bg = palette::BACKGROUND;
            if layers.depth {
                for (d, &iz) in self.depth.iter_mut().zip(&self.inv_z) {
                    *d = if iz > 0.0 { 1.0 / iz } else { f32::INFINITY };
                }
            }
            if layers.rgb {
                for (px, &iz) in self.rgb.chunks_exact_mut(3).zip(&self.inv_z) {
                    if iz <= 0.0 {
                        px.copy_from_slice(&bg);
                    }
                }
            }
        }
        FrameRef {
            width: self.w as u32,
            height: self.h as u32,
            rgb: if layers.rgb { &self.rgb } else { &[] },
            depth: if layers.depth { &self.depth } else { &[] },
            instance: if layers.instance { &self.instance } else { &[] },
        }
    }

    fn draw<const RGB: bool, const INST: bool>(&mut self, mesh: &SceneMesh, pose: &Pose) {
        self.inv_z.fill(0.0);
        if INST {
            self.instance.fill(0);
        }
        if self.cam.len() < mesh.positions.len() {
            self.cam.resize(mesh.positions.len(), Vec3::ZERO);
        }
        let fr = self.camera.frame(pose);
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
        for chunk in &mesh.chunks {
            if !box_in_view(&fr, &sides, chunk.lo, chunk.hi, near, far) {
                continue;
            }
            let (v0, v1) = (chunk.verts.start as usize, chunk.verts.end as usize);
            for (c, p) in self.cam[v0..v1].iter_mut().zip(&mesh.positions[v0..v1]) {
                *c = fr.to_camera(*p);
            }
            let (t0, t1) = (chunk.tris.start as usize, chunk.tris.end as usize);
            for tri in &mesh.triangles[t0..t1] {
                self.triangle::<RGB, INST>(&fr, tri, tx, ty);
            }
        }
    }

    #[inline]
    fn triangle<const RGB: bool, const INST: bool>(&mut self, fr: &CameraFrame, tri: &Triangle, tx: f32, ty: f32) {
        let d = tri.offset - tri.normal.dot(fr.eye);
        if d > -1e-6 {
            return; // back face or edge-on
        }
        let (near, far) = (self.camera.near, self.camera.far);
        let p = [self.cam[tri.v[0] as usize], self.cam[tri.v[1] as usize], self.cam[tri.v[2] as usize]];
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
            self.fill::<RGB, INST>([project(p[0]), project(p[1]), project(p[2])], plane, tri);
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
            self.fill::<RGB, INST>([poly[0], poly[i], poly[i + 1]], plane, tri);
        }
    }

    /// Fill the pixel centres inside a screen triangle (half-open on the
    /// right and bottom, so shared edges are drawn once and without gaps).
    #[inline]
    fn fill<const RGB: bool, const INST: bool>(&mut self, v: [[f32; 2]; 3], pl: Plane, tri: &Triangle) {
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
        if !(bot[1] - top[1] > 0.0) {
            return;
        }
        let (w, h) = (self.w, self.h);
        let row0 = ((top[1] - 0.5).ceil().max(0.0) as usize).min(h);
        let row1 = ((bot[1] - 0.5).ceil().max(0.0) as usize).min(h);
        if row0 >= row1 {
            return;
        }
        let edge = |a: [f32; 2], b: [f32; 2]| {
            let slope = if b[1] > a[1] { (b[0] - a[0]) / (b[1] - a[1]) } else { 0.0 };
            (a, slope)
        };
        let long = edge(top, bot);
        let upper = edge(top, mid);
        let lower = edge(mid, bot);
        let colour = tri.colour;
        let id = tri.instance;
        for j in row0..row1 {
            let y = j as f32 + 0.5;
            let xl = long.0[0] + (y - long.0[1]) * long.1;
            let e = if y < mid[1] { upper } else { lower };
            let xs = e.0[0] + (y - e.0[1]) * e.1;
            let (xa, xb) = if xl < xs { (xl, xs) } else { (xs, xl) };
            let i0 = ((xa - 0.5).ceil().max(0.0) as usize).min(w);
            let i1 = ((xb - 0.5).ceil().max(0.0) as usize).min(w);
            if i0 >= i1 {
                continue;
            }
            let base = j * w;
            let row_c = pl.b * y + pl.c;
            let zrow = &mut self.inv_z[base + i0..base + i1];
            let mut x = i0 as f32 + 0.5;
            if !RGB && !INST {
                for z in zrow.iter_mut() {
                    let iz = pl.a * x + row_c;
                    if iz > *z {
                        *z = iz;
                    }
                    x += 1.0;
                }
                continue;
            }
            let idrow = &mut self.instance[base + i0..base + i1];
            let rgbrow = &mut self.rgb[(base + i0) * 3..(base + i1) * 3];
            for ((z, idp), px) in zrow.iter_mut().zip(idrow.iter_mut()).zip(rgbrow.chunks_exact_mut(3)) {
                let iz = pl.a * x + row_c;
                if iz > *z {
                    *z = iz;
                    if INST {
                        *idp = id;
                    }
                    if RGB {
                        px.copy_from_slice(&colour);
                    }
                }
                x += 1.0;
            }
        }
    }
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
