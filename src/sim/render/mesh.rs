//! The world-space triangle mesh of a scene, built once and drawn every frame.
//!
//! Triangles are grouped into chunks (one wall, one room's floor, one object,
//! ...) with a world bounding box, so a frame skips whole chunks outside the
//! view before touching their triangles. Each triangle carries its unit
//! normal and plane offset (for back-face culling and exact per-pixel depth),
//! its shaded colour and its instance id.

use std::ops::Range;

use glam::Vec3;

use super::palette;
use super::{shapes, structure};
use crate::scene::Scene;

/// One drawable triangle.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Triangle {
    pub v: [u32; 3],
    /// Unit normal pointing to the side the triangle is seen from.
    pub normal: Vec3,
    /// Plane offset: `normal . p == offset` for points p on the triangle.
    pub offset: f32,
    /// Colour after the fixed-light shading.
    pub colour: [u8; 3],
    pub instance: u32,
}

/// A run of vertices and triangles with their world bounding box.
#[derive(Debug, Clone)]
pub(crate) struct Chunk {
    pub lo: Vec3,
    pub hi: Vec3,
    pub verts: Range<u32>,
    pub tris: Range<u32>,
}

/// A scene as triangles in world space; build once per scene with
/// [`SceneMesh::build`] and hand it to [`super::Renderer::render`] every frame.
#[derive(Debug, Clone, Default)]
pub struct SceneMesh {
    pub(crate) positions: Vec<Vec3>,
    pub(crate) triangles: Vec<Triangle>,
    pub(crate) chunks: Vec<Chunk>,
    /// Per triangle, then one more entry for "nothing hit": colour as
    /// little-endian RGB0 and instance id, looked up after the raster pass.
    pub(crate) colour_lut: Vec<u32>,
    pub(crate) instance_lut: Vec<u32>,
    /// Per triangle, then one more for "nothing hit": stair index + 1 for a
    /// stair's steps, 0 for everything else.
    pub(crate) stair_lut: Vec<u16>,
    stairs: usize,
}

impl SceneMesh {
    /// Build the mesh: structure (floors, ceilings, walls with openings, door
    /// and window frames, stairs, the ground outside) with instance id 0, and
    /// every object with its 1-based position in `Scene::objects()` order.
    /// A stair's steps also carry its 1-based stair id (the stair layer).
    pub fn build(scene: &Scene) -> SceneMesh {
        let mut b = MeshBuilder::default();
        structure::add_structure(&mut b, scene);
        for (i, (_, object)) in scene.objects().enumerate() {
            b.begin();
            shapes::add_object(&mut b, object, i as u32 + 1);
            b.end();
        }
        let mut mesh = std::mem::take(&mut b.mesh);
        mesh.colour_lut = mesh
            .triangles
            .iter()
            .map(|t| u32::from_le_bytes([t.colour[0], t.colour[1], t.colour[2], 0]))
            .collect();
        let bg = palette::BACKGROUND;
        mesh.colour_lut.push(u32::from_le_bytes([bg[0], bg[1], bg[2], 0]));
        mesh.instance_lut = mesh.triangles.iter().map(|t| t.instance).chain([0]).collect();
        mesh.stair_lut = vec![0; mesh.triangles.len() + 1];
        for (range, id) in std::mem::take(&mut b.stair_spans) {
            mesh.stair_lut[range.start as usize..range.end as usize].fill(id);
        }
        mesh.stairs = scene.stairs.len();
        mesh
    }

    /// Number of stairs the mesh was built with (stair ids are `1..=count`).
    pub fn stair_count(&self) -> usize {
        self.stairs
    }

    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// Every triangle's world corners and instance id, for reference
    /// renderers (ray casting in tests) and exporters.
    pub fn triangles(&self) -> impl Iterator<Item = ([Vec3; 3], u32)> + '_ {
        self.triangles.iter().map(|t| {
            (
                [
                    self.positions[t.v[0] as usize],
                    self.positions[t.v[1] as usize],
                    self.positions[t.v[2] as usize],
                ],
                t.instance,
            )
        })
    }

    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }
}

/// An oriented box: centre, half extents in its own frame and yaw about z.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Obb {
    pub centre: Vec3,
    pub half: Vec3,
    pub yaw: f32,
}

/// Accumulates vertices and triangles chunk by chunk.
#[derive(Debug, Default)]
pub(crate) struct MeshBuilder {
    pub mesh: SceneMesh,
    chunk_start: Option<(u32, u32)>,
    /// Triangle ranges of each stair's steps with its 1-based stair id.
    stair_spans: Vec<(Range<u32>, u16)>,
}

impl MeshBuilder {
    /// Start a chunk; everything added until [`MeshBuilder::end`] shares one
    /// bounding box.
    pub fn begin(&mut self) {
        self.chunk_start = Some((self.mesh.positions.len() as u32, self.mesh.triangles.len() as u32));
    }

    /// Close the current chunk (empty chunks are dropped).
    pub fn end(&mut self) {
        let Some((v0, t0)) = self.chunk_start.take() else {
            return;
        };
        let (v1, t1) = (self.mesh.positions.len() as u32, self.mesh.triangles.len() as u32);
        if t1 == t0 {
            return;
        }
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        for p in &self.mesh.positions[v0 as usize..v1 as usize] {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        self.mesh.chunks.push(Chunk {
            lo,
            hi,
            verts: v0..v1,
            tris: t0..t1,
        });
    }

    /// Number of triangles added so far.
    pub fn triangle_count(&self) -> u32 {
        self.mesh.triangles.len() as u32
    }

    /// The triangles added since `from` are stair `index`'s steps.
    pub fn mark_stair(&mut self, from: u32, index: usize) {
        let id = u16::try_from(index + 1).unwrap_or(u16::MAX);
        self.stair_spans.push((from..self.triangle_count(), id));
    }

    fn vertex(&mut self, p: Vec3) -> u32 {
        self.mesh.positions.push(p);
        self.mesh.positions.len() as u32 - 1
    }

    /// A triangle whose normal is turned to agree with `facing`. Degenerate
    /// triangles are dropped.
    pub fn triangle(&mut self, p: [Vec3; 3], facing: Vec3, base: [u8; 3], instance: u32) {
        let Some(n) = unit_facing((p[1] - p[0]).cross(p[2] - p[0]), facing) else {
            return;
        };
        let v = [self.vertex(p[0]), self.vertex(p[1]), self.vertex(p[2])];
        self.mesh.triangles.push(Triangle {
            v,
            normal: n,
            offset: n.dot(p[0]),
            colour: palette::shade(base, n),
            instance,
        });
    }

    /// A planar convex polygon (given in order) facing `facing`, as a fan of
    /// triangles sharing its vertices and one plane.
    pub fn polygon(&mut self, p: &[Vec3], facing: Vec3, base: [u8; 3], instance: u32) {
        if p.len() < 3 {
            return;
        }
        // Newell's normal: robust for any planar polygon
        let mut n = Vec3::ZERO;
        for i in 0..p.len() {
            let (a, b) = (p[i], p[(i + 1) % p.len()]);
            n += Vec3::new(
                (a.y - b.y) * (a.z + b.z),
                (a.z - b.z) * (a.x + b.x),
                (a.x - b.x) * (a.y + b.y),
            );
        }
        let Some(n) = unit_facing(n, facing) else {
            return;
        };
        let centre = p.iter().copied().sum::<Vec3>() / p.len() as f32;
        let offset = n.dot(centre);
        let colour = palette::shade(base, n);
        let first = self.mesh.positions.len() as u32;
        self.mesh.positions.extend_from_slice(p);
        for i in 1..p.len() - 1 {
            let (a, b, c) = (p[0], p[i], p[i + 1]);
            if (b - a).cross(c - a).length() < 1e-10 {
                continue;
            }
            self.mesh.triangles.push(Triangle {
                v: [first, first + i as u32, first + i as u32 + 1],
                normal: n,
                offset,
                colour,
                instance,
            });
        }
    }

    /// A closed oriented box, one colour per face in the order
    /// -x, +x, -y, +y, bottom, top (box-local axes).
    pub fn cuboid_faces(&mut self, b: Obb, colours: [[u8; 3]; 6], instance: u32) {
        let (s, c) = b.yaw.sin_cos();
        let ax = Vec3::new(c, s, 0.0);
        let ay = Vec3::new(-s, c, 0.0);
        let az = Vec3::Z;
        let corner =
            |sx: f32, sy: f32, sz: f32| b.centre + ax * (sx * b.half.x) + ay * (sy * b.half.y) + az * (sz * b.half.z);
        let faces: [(Vec3, [Vec3; 4]); 6] = [
            (
                -ax,
                [
                    corner(-1., -1., -1.),
                    corner(-1., 1., -1.),
                    corner(-1., 1., 1.),
                    corner(-1., -1., 1.),
                ],
            ),
            (
                ax,
                [
                    corner(1., -1., -1.),
                    corner(1., 1., -1.),
                    corner(1., 1., 1.),
                    corner(1., -1., 1.),
                ],
            ),
            (
                -ay,
                [
                    corner(-1., -1., -1.),
                    corner(1., -1., -1.),
                    corner(1., -1., 1.),
                    corner(-1., -1., 1.),
                ],
            ),
            (
                ay,
                [
                    corner(-1., 1., -1.),
                    corner(1., 1., -1.),
                    corner(1., 1., 1.),
                    corner(-1., 1., 1.),
                ],
            ),
            (
                -az,
                [
                    corner(-1., -1., -1.),
                    corner(1., -1., -1.),
                    corner(1., 1., -1.),
                    corner(-1., 1., -1.),
                ],
            ),
            (
                az,
                [
                    corner(-1., -1., 1.),
                    corner(1., -1., 1.),
                    corner(1., 1., 1.),
                    corner(-1., 1., 1.),
                ],
            ),
        ];
        for (k, (n, q)) in faces.into_iter().enumerate() {
            self.polygon(&q, n, colours[k], instance);
        }
    }

    /// A closed oriented box of one colour.
    pub fn cuboid(&mut self, b: Obb, colour: [u8; 3], instance: u32) {
        self.cuboid_faces(b, [colour; 6], instance);
    }

    /// A closed frustum with elliptical cross-sections (`sides`-gon): bottom
    /// centre, bottom and top radii along the local x and y axes, height, yaw.
    /// Cylinders, cones, pots and lamp shades are all this.
    #[allow(clippy::too_many_arguments)]
    pub fn frustum(
        &mut self,
        bottom: Vec3,
        r0: [f32; 2],
        r1: [f32; 2],
        height: f32,
        sides: usize,
        yaw: f32,
        colour: [u8; 3],
        instance: u32,
    ) {
        let (s, c) = yaw.sin_cos();
        let ax = Vec3::new(c, s, 0.0);
        let ay = Vec3::new(-s, c, 0.0);
        let ring = |r: [f32; 2], z: f32, k: usize| {
            let a = (k as f32 + 0.5) / sides as f32 * std::f32::consts::TAU;
            bottom + ax * (r[0] * a.cos()) + ay * (r[1] * a.sin()) + Vec3::Z * z
        };
        let centre = bottom + Vec3::Z * (height * 0.5);
        for k in 0..sides {
            let q = [
                ring(r0, 0.0, k),
                ring(r0, 0.0, k + 1),
                ring(r1, height, k + 1),
                ring(r1, height, k),
            ];
            let mid = (q[0] + q[1] + q[2] + q[3]) * 0.25;
            let out = mid - centre;
            let facing = Vec3::new(out.x, out.y, 0.0);
            if r1[0] > 1e-4 {
                self.polygon(&q, facing, colour, instance);
            } else {
                self.triangle([q[0], q[1], q[2]], facing, colour, instance);
            }
        }
        let bottom_ring: Vec<Vec3> = (0..sides).map(|k| ring(r0, 0.0, k)).collect();
        self.polygon(&bottom_ring, -Vec3::Z, colour, instance);
        if r1[0] > 1e-4 {
            let top_ring: Vec<Vec3> = (0..sides).map(|k| ring(r1, height, k)).collect();
            self.polygon(&top_ring, Vec3::Z, colour, instance);
        }
    }

    /// A low-polygon ellipsoid (stacked frusta), `radius` per local axis.
    pub fn ellipsoid(&mut self, centre: Vec3, radius: Vec3, yaw: f32, colour: [u8; 3], instance: u32) {
        const BANDS: usize = 6;
        const SIDES: usize = 10;
        let (s, c) = yaw.sin_cos();
        let ax = Vec3::new(c, s, 0.0);
        let ay = Vec3::new(-s, c, 0.0);
        let point = |band: usize, k: usize| {
            let phi = std::f32::consts::PI * band as f32 / BANDS as f32; // 0 at the top
            let th = (k as f32 + 0.5 * (band % 2) as f32) / SIDES as f32 * std::f32::consts::TAU;
            centre
                + ax * (radius.x * phi.sin() * th.cos())
                + ay * (radius.y * phi.sin() * th.sin())
                + Vec3::Z * (radius.z * phi.cos())
        };
        for band in 0..BANDS {
            for k in 0..SIDES {
                let a = point(band, k);
                let b = point(band, k + 1);
                let c2 = point(band + 1, k);
                let d = point(band + 1, k + 1);
                let mid = (a + b + c2 + d) * 0.25 - centre;
                if band > 0 {
                    self.triangle([a, b, d], mid, colour, instance);
                }
                if band + 1 < BANDS {
                    self.triangle([a, d, c2], mid, colour, instance);
                }
            }
        }
    }
}

/// `n` made a unit vector turned to agree with `facing`, or `None` for a
/// degenerate (near-zero) normal.
fn unit_facing(n: Vec3, facing: Vec3) -> Option<Vec3> {
    let len = n.length();
    if len < 1e-10 {
        return None;
    }
    let n = n / len;
    Some(if n.dot(facing) < 0.0 { -n } else { n })
}
