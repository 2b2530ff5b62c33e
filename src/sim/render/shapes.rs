//! Objects as a few boxes and prisms each, per [`ShapeKind`], all inside the
//! object's box so its instance pixels stay within its ground-truth extent.
//!
//! Orientation convention (shared with the generator, `docs/scenes.md`): an
//! object's front faces its local +y, so its back (headboard, toilet tank,
//! sofa and chair backs, the back of a TV, cabinet or shelf) is at local -y;
//! `size` is `[along local x, depth along local y, height]`. A bathtub's taps
//! are at its local -x end.
//!
//! The shape functions below are written in a drawing frame with the front
//! at -y (or, for long things, the head at -x); [`Local::turned`] rotates
//! that frame onto the convention.

use glam::Vec3;

use super::mesh::{MeshBuilder, Obb};
use super::palette::{self as pal, hash32, mix, pick, scale, vary};
use crate::scene::{Category, Object, ShapeKind};

/// An object's local frame: origin at the centre of its footprint on its
/// bottom face, axes rotated by its yaw.
struct Local {
    origin: Vec3,
    ax: Vec3,
    ay: Vec3,
    yaw: f32,
    /// Full extents (length along x, depth along y, height).
    l: f32,
    d: f32,
    h: f32,
    id: u32,
}

impl Local {
    /// The drawing frame of `o`, turned by `quarter_turns` x 90 degrees
    /// about z relative to the object's own axes (odd turns swap length and
    /// depth).
    fn turned(o: &Object, id: u32, quarter_turns: u32) -> Local {
        let yaw = o.yaw + quarter_turns as f32 * std::f32::consts::FRAC_PI_2;
        let (s, c) = yaw.sin_cos();
        let size = o.size.map(|v| if v.is_finite() { v.max(0.01) } else { 0.01 });
        let (l, d) = if quarter_turns % 2 == 1 {
            (size[1], size[0])
        } else {
            (size[0], size[1])
        };
        Local {
            origin: Vec3::new(o.center[0], o.center[1], o.center[2] - size[2] * 0.5),
            ax: Vec3::new(c, s, 0.0),
            ay: Vec3::new(-s, c, 0.0),
            yaw,
            l,
            d,
            h: size[2],
            id,
        }
    }

    fn point(&self, x: f32, y: f32, z: f32) -> Vec3 {
        self.origin + self.ax * x + self.ay * y + Vec3::Z * z
    }

    /// A box spanning local `[x0, x1] x [y0, y1] x [z0, z1]`.
    fn part(&self, b: &mut MeshBuilder, x: [f32; 2], y: [f32; 2], z: [f32; 2], colour: [u8; 3]) {
        let (x0, x1) = (x[0].min(x[1]), x[0].max(x[1]));
        let (y0, y1) = (y[0].min(y[1]), y[0].max(y[1]));
        let (z0, z1) = (z[0].min(z[1]), z[0].max(z[1]));
        if x1 - x0 < 1e-4 || y1 - y0 < 1e-4 || z1 - z0 < 1e-4 {
            return;
        }
        let centre = self.point((x0 + x1) * 0.5, (y0 + y1) * 0.5, (z0 + z1) * 0.5);
        let half = Vec3::new((x1 - x0) * 0.5, (y1 - y0) * 0.5, (z1 - z0) * 0.5);
        b.cuboid(
            Obb {
                centre,
                half,
                yaw: self.yaw,
            },
            colour,
            self.id,
        );
    }

    /// An upright frustum centred at local `(x, y)`, radii as fractions are
    /// already in metres.
    #[allow(clippy::too_many_arguments)]
    fn frustum(
        &self,
        b: &mut MeshBuilder,
        x: f32,
        y: f32,
        z0: f32,
        z1: f32,
        r0: [f32; 2],
        r1: [f32; 2],
        colour: [u8; 3],
    ) {
        if z1 - z0 < 1e-4 {
            return;
        }
        b.frustum(self.point(x, y, z0), r0, r1, z1 - z0, 10, self.yaw, colour, self.id);
    }

    fn ellipsoid(&self, b: &mut MeshBuilder, c: [f32; 3], r: [f32; 3], colour: [u8; 3]) {
        b.ellipsoid(self.point(c[0], c[1], c[2]), Vec3::from(r), self.yaw, colour, self.id);
    }

    /// Half extents, for brevity.
    fn hl(&self) -> f32 {
        self.l * 0.5
    }
    fn hd(&self) -> f32 {
        self.d * 0.5
    }
}

pub(crate) fn add_object(b: &mut MeshBuilder, o: &Object, instance: u32) {
    let h = hash32(o.id.as_bytes()) ^ pal::mix32(instance);
    let shape = o.shape.unwrap_or(o.category.default_shape());
    // drawing frames: long things have their head at -x, fronted things
    // their front at -y; both are turned onto "front at local +y"
    let turns = match shape {
        ShapeKind::Bed | ShapeKind::Toilet => 1,
        ShapeKind::Bathtub
        | ShapeKind::Plant
        | ShapeKind::Table
        | ShapeKind::Lamp
        | ShapeKind::Stool
        | ShapeKind::Ball => 0,
        _ => 2,
    };
    let f = Local::turned(o, instance, turns);
    match shape {
        ShapeKind::Bed => bed(b, &f, h),
        ShapeKind::Sofa => sofa(b, &f, h),
        ShapeKind::Chair => chair(b, &f, h),
        ShapeKind::Toilet => toilet(b, &f, h),
        ShapeKind::Tv => tv(b, &f, h),
        ShapeKind::Plant => plant(b, &f, h),
        ShapeKind::Table => table(b, &f, h, o.category),
        ShapeKind::Cabinet => cabinet(b, &f, h, o.category),
        ShapeKind::Sink => sink(b, &f, h),
        ShapeKind::Refrigerator => refrigerator(b, &f, h),
        ShapeKind::Counter => counter(b, &f, h),
        ShapeKind::Bathtub => bathtub(b, &f, h),
        ShapeKind::Shelf => shelf(b, &f, h),
        ShapeKind::Lamp => lamp(b, &f, h),
        ShapeKind::Stool => stool(b, &f, h),
        ShapeKind::Ball => ball(b, &f, h, o.category),
        ShapeKind::Box => plain_box(b, &f, h, o.category),
    }
}

fn bed(b: &mut MeshBuilder, f: &Local, h: u32) {
    let (hl, hd, ht) = (f.hl(), f.hd(), f.h);
    let wood = vary(pal::WOOD, h);
    let top = if ht >= 0.8 { (0.6 * ht).min(0.55) } else { 0.62 * ht };
    let board = 0.06f32.min(0.1 * f.l);
    let base_top = top * 0.55;
    f.part(b, [-hl + board, hl], [-hd, hd], [0.0, base_top], wood);
    f.part(b, [-hl, -hl + board], [-hd, hd], [0.0, ht], scale(wood, 0.85));
    f.part(b, [hl - board * 0.7, hl], [-hd, hd], [0.0, (top * 0.95).min(ht)], wood);
    let sheet = [238, 236, 228];
    f.part(
        b,
        [-hl + board, hl - board * 0.7],
        [-hd + 0.03, hd - 0.03],
        [base_top, top],
        sheet,
    );
    let blanket = vary(pick(&pal::BEDDING, h), h >> 5);
    let cover_from = -hl + board + 0.42 * (f.l - board);
    f.part(
        b,
        [cover_from, hl - board * 0.7 + 0.005],
        [-hd + 0.01, hd - 0.01],
        [base_top + 0.02, top + 0.025],
        blanket,
    );
    let fold = mix(blanket, [250, 250, 250], 0.35);
    f.part(
        b,
        [cover_from - 0.005, cover_from + 0.12],
        [-hd + 0.008, hd - 0.008],
        [base_top + 0.03, top + 0.035],
        fold,
    );
    let pillow_top = (top + 0.1).min(ht);
    let (px0, px1) = (-hl + board + 0.05, -hl + board + 0.05 + (0.38f32).min(0.2 * f.l));
    let pillow = [246, 246, 250];
    if f.d > 1.15 {
        f.part(b, [px0, px1], [-hd + 0.08, -0.04], [top, pillow_top], pillow);
        f.part(b, [px0, px1], [0.04, hd - 0.08], [top, pillow_top], pillow);
    } else {
        f.part(b, [px0, px1], [-hd + 0.08, hd - 0.08], [top, pillow_top], pillow);
    }
}

fn sofa(b: &mut MeshBuilder, f: &Local, h: u32) {
    let (hl, hd, ht) = (f.hl(), f.hd(), f.h);
    let fabric = vary(pick(&pal::FABRICS, h), h >> 7);
    let dark = scale(fabric, 0.8);
    let arm = (0.18f32).min(0.12 * f.l);
    let back = (0.22f32).min(0.3 * f.d);
    let leg = 0.08f32.min(0.1 * ht);
    let seat = 0.5 * ht;
    f.part(
        b,
        [-hl + 0.03, hl - 0.03],
        [-hd + 0.03, hd - 0.03],
        [0.0, leg],
        pal::DARK_WOOD,
    );
    f.part(b, [-hl + arm, hl - arm], [-hd, hd - back], [leg, seat - 0.1 * ht], dark);
    f.part(b, [-hl, -hl + arm], [-hd, hd], [leg, 0.7 * ht], fabric);
    f.part(b, [hl - arm, hl], [-hd, hd], [leg, 0.7 * ht], fabric);
    f.part(b, [-hl + arm, hl - arm], [hd - back, hd], [leg, ht], fabric);
    let n = if f.l > 1.4 {
        3
    } else if f.l > 0.9 {
        2
    } else {
        1
    };
    let inner = f.l - 2.0 * arm;
    let w = inner / n as f32;
    for i in 0..n {
        let x0 = -hl + arm + w * i as f32;
        let c = if i % 2 == 0 { fabric } else { scale(fabric, 0.95) };
        f.part(
            b,
            [x0 + 0.01, x0 + w - 0.01],
            [-hd + 0.01, hd - back],
            [seat - 0.1 * ht, seat],
            c,
        );
        f.part(
            b,
            [x0 + 0.02, x0 + w - 0.02],
            [hd - back - 0.1, hd - back],
            [seat, 0.9 * ht],
            scale(fabric, 1.06),
        );
    }
}

fn chair(b: &mut MeshBuilder, f: &Local, h: u32) {
    let (hl, hd, ht) = (f.hl(), f.hd(), f.h);
    let wood = vary(pick(&[pal::WOOD, pal::DARK_WOOD, [180, 140, 96], [60, 60, 64]], h), h);
    let seat_c = vary(pick(&pal::FABRICS, h >> 4), h >> 9);
    let leg = 0.04f32.min(0.1 * f.l);
    let seat = 0.5 * ht;
    for (x, y) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
        let (cx, cy) = (x * (hl - leg), y * (hd - leg));
        f.part(
            b,
            [cx - leg * 0.5, cx + leg * 0.5],
            [cy - leg * 0.5, cy + leg * 0.5],
            [0.0, seat - 0.04],
            wood,
        );
    }
    f.part(b, [-hl, hl], [-hd, hd], [seat - 0.04, seat], wood);
    f.part(
        b,
        [-hl + 0.02, hl - 0.02],
        [-hd + 0.02, hd - 0.06],
        [seat, seat + 0.03],
        seat_c,
    );
    let back = 0.04f32.min(0.1 * f.d);
    for x in [-1.0, 1.0] {
        let cx = x * (hl - leg);
        f.part(b, [cx - leg * 0.5, cx + leg * 0.5], [hd - back, hd], [seat, ht], wood);
    }
    f.part(b, [-hl, hl], [hd - back, hd], [seat + 0.55 * (ht - seat), ht], wood);
    f.part(
        b,
        [-hl + leg, hl - leg],
        [hd - back * 0.8, hd - back * 0.2],
        [seat + 0.2 * (ht - seat), seat + 0.3 * (ht - seat)],
        wood,
    );
}

fn toilet(b: &mut MeshBuilder, f: &Local, _h: u32) {
    let (hl, hd, ht) = (f.hl(), f.hd(), f.h);
    let white = pal::PORCELAIN;
    let tank = 0.24 * f.l;
    f.part(b, [-hl, -hl + tank], [-hd, hd], [0.5 * ht, 0.95 * ht], white);
    f.part(
        b,
        [-hl - 0.005, -hl + tank + 0.01],
        [-hd, hd],
        [0.95 * ht, ht],
        scale(white, 0.97),
    );
    f.part(
        b,
        [-hl + 0.04, 0.2 * f.l],
        [-0.22 * f.d, 0.22 * f.d],
        [0.0, 0.4 * ht],
        white,
    );
    let cx = 0.08 * f.l;
    let r = [hl - cx - 0.01, 0.46 * f.d];
    f.frustum(b, cx, 0.0, 0.25 * ht, 0.52 * ht, [r[0] * 0.7, r[1] * 0.7], r, white);
    f.frustum(
        b,
        cx,
        0.0,
        0.52 * ht,
        0.56 * ht,
        [r[0] * 0.98, r[1] * 0.98],
        [r[0] * 0.98, r[1] * 0.98],
        [214, 214, 212],
    );
}

fn tv(b: &mut MeshBuilder, f: &Local, _h: u32) {
    let (hl, hd, ht) = (f.hl(), f.hd(), f.h);
    let thick = 0.05f32.min(f.d);
    let on_stand = f.d >= 0.12 && ht > 0.5 * f.l;
    let panel_bottom = if on_stand { 0.38 * ht } else { 0.0 };
    let py = if on_stand { 0.0 } else { hd - thick };
    f.part(
        b,
        [-hl, hl],
        [py - thick * 0.5, py + thick * 0.5],
        [panel_bottom, ht],
        pal::BLACK,
    );
    let bezel = 0.025f32.min(0.05 * f.l);
    f.part(
        b,
        [-hl + bezel, hl - bezel],
        [py - thick * 0.5 - 0.006, py - thick * 0.5],
        [panel_bottom + bezel, ht - bezel],
        pal::SCREEN,
    );
    if on_stand {
        f.part(b, [-0.25 * f.l, 0.25 * f.l], [-hd, hd], [0.0, 0.025], [50, 50, 54]);
        f.part(
            b,
            [-0.03, 0.03],
            [py + 0.0, py + thick * 0.5 + 0.02],
            [0.025, panel_bottom + 0.05],
            [60, 60, 64],
        );
    }
}

fn plant(b: &mut MeshBuilder, f: &Local, h: u32) {
    let (hl, hd, ht) = (f.hl(), f.hd(), f.h);
    let pot_h = 0.3 * ht;
    let pot = vary(pick(&[pal::TERRACOTTA, [220, 220, 214], [70, 74, 84]], h), h);
    f.frustum(
        b,
        0.0,
        0.0,
        0.0,
        pot_h,
        [0.26 * f.l, 0.26 * f.d],
        [0.34 * f.l, 0.34 * f.d],
        pot,
    );
    f.frustum(
        b,
        0.0,
        0.0,
        pot_h - 0.02,
        pot_h,
        [0.31 * f.l, 0.31 * f.d],
        [0.31 * f.l, 0.31 * f.d],
        [70, 50, 36],
    );
    f.part(b, [-0.02, 0.02], [-0.02, 0.02], [pot_h, 0.55 * ht], [80, 96, 50]);
    let leaf = vary(pal::LEAF, h >> 3);
    let fol_h = ht - pot_h;
    f.ellipsoid(
        b,
        [0.0, 0.0, pot_h + 0.55 * fol_h],
        [hl * 0.95, hd * 0.95, 0.45 * fol_h],
        leaf,
    );
    f.ellipsoid(
        b,
        [0.18 * f.l, -0.1 * f.d, pot_h + 0.35 * fol_h],
        [hl * 0.6, hd * 0.6, 0.3 * fol_h],
        scale(leaf, 0.85),
    );
    f.ellipsoid(
        b,
        [-0.15 * f.l, 0.12 * f.d, pot_h + 0.75 * fol_h],
        [hl * 0.55, hd * 0.55, 0.25 * fol_h],
        scale(leaf, 1.12),
    );
}

fn table(b: &mut MeshBuilder, f: &Local, h: u32, category: Category) {
    let (hl, hd, ht) = (f.hl(), f.hd(), f.h);
    let wood = vary(
        pick(&[pal::WOOD, [176, 132, 86], pal::DARK_WOOD, [210, 206, 198]], h),
        h,
    );
    let top = 0.04f32.min(0.1 * ht);
    let leg = 0.06f32.min(0.12 * f.l.min(f.d));
    f.part(b, [-hl, hl], [-hd, hd], [ht - top, ht], wood);
    f.part(
        b,
        [-hl + leg, hl - leg],
        [-hd + leg, hd - leg],
        [ht - top - 0.07, ht - top],
        scale(wood, 0.85),
    );
    for (x, y) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
        let (cx, cy) = (x * (hl - leg), y * (hd - leg));
        f.part(
            b,
            [cx - leg * 0.5, cx + leg * 0.5],
            [cy - leg * 0.5, cy + leg * 0.5],
            [0.0, ht - top],
            scale(wood, 0.9),
        );
    }
    if category == Category::Desk {
        // a drawer block under one end reads as a desk
        f.part(
            b,
            [hl - 0.4f32.min(0.35 * f.l), hl - leg],
            [-hd + leg, hd - leg],
            [0.1 * ht, ht - top],
            scale(wood, 0.92),
        );
    }
}

/// Door or drawer fronts on the -y face of a body spanning `x`, `z`.
fn fronts(b: &mut MeshBuilder, f: &Local, x: [f32; 2], z: [f32; 2], colour: [u8; 3], drawers: bool) {
    let hd = f.hd();
    let (y_face, y_panel, y_handle) = (-hd + 0.03, -hd + 0.015, -hd);
    let gap = 0.006;
    let width = x[1] - x[0];
    let handle = pal::METAL;
    if drawers {
        let n = ((z[1] - z[0]) / 0.22).round().max(2.0) as usize;
        let hgt = (z[1] - z[0]) / n as f32;
        for i in 0..n {
            let (z0, z1) = (z[0] + hgt * i as f32 + gap, z[0] + hgt * (i + 1) as f32 - gap);
            f.part(b, [x[0] + gap, x[1] - gap], [y_panel, y_face], [z0, z1], colour);
            let mz = (z0 + z1) * 0.5;
            let mx = (x[0] + x[1]) * 0.5;
            f.part(
                b,
                [mx - 0.08, mx + 0.08],
                [y_handle, y_panel],
                [mz - 0.012, mz + 0.012],
                handle,
            );
        }
    } else {
        let n = (width / 0.45).round().max(1.0) as usize;
        let w = width / n as f32;
        for i in 0..n {
            let (x0, x1) = (x[0] + w * i as f32 + gap, x[0] + w * (i + 1) as f32 - gap);
            f.part(b, [x0, x1], [y_panel, y_face], [z[0] + gap, z[1] - gap], colour);
            let hx = if i % 2 == 0 { x1 - 0.05 } else { x0 + 0.05 };
            let hz = z[1] - 0.12f32.min(0.25 * (z[1] - z[0]));
            f.part(
                b,
                [hx - 0.012, hx + 0.012],
                [y_handle, y_panel],
                [hz - 0.07, hz],
                handle,
            );
        }
    }
}

fn cabinet(b: &mut MeshBuilder, f: &Local, h: u32, category: Category) {
    let (hl, hd, ht) = (f.hl(), f.hd(), f.h);
    let body = vary(
        pick(&[[236, 232, 222], pal::WOOD, [176, 132, 86], [120, 130, 140]], h),
        h,
    );
    let plinth = 0.06f32.min(0.1 * ht);
    f.part(
        b,
        [-hl + 0.02, hl - 0.02],
        [-hd + 0.05, hd],
        [0.0, plinth],
        scale(body, 0.6),
    );
    if category == Category::Stove {
        let steel = [200, 200, 204];
        f.part(b, [-hl, hl], [-hd + 0.03, hd], [plinth, ht - 0.02], steel);
        f.part(b, [-hl, hl], [-hd + 0.03, hd], [ht - 0.02, ht - 0.008], pal::BLACK);
        f.part(
            b,
            [-hl + 0.06, hl - 0.06],
            [-hd + 0.015, -hd + 0.03],
            [plinth + 0.08, ht - 0.2],
            [40, 40, 44],
        );
        f.part(
            b,
            [-hl + 0.08, hl - 0.08],
            [-hd, -hd + 0.015],
            [ht - 0.16, ht - 0.13],
            pal::METAL,
        );
        for (x, y) in [(-0.22, -0.2), (0.22, -0.2), (-0.22, 0.22), (0.22, 0.22)] {
            let r = 0.09f32.min(0.15 * f.l);
            f.frustum(b, x * f.l, y * f.d, ht - 0.012, ht, [r, r], [r, r], [70, 70, 70]);
        }
        return;
    }
    f.part(b, [-hl, hl], [-hd + 0.03, hd], [plinth, ht], body);
    let drawers = category == Category::ChestOfDrawers;
    fronts(b, f, [-hl, hl], [plinth, ht - 0.01], scale(body, 1.05), drawers);
}

fn sink(b: &mut MeshBuilder, f: &Local, h: u32) {
    let (hl, hd, ht) = (f.hl(), f.hd(), f.h);
    let body = vary(pick(&[[236, 232, 222], [176, 132, 86], [90, 110, 130]], h), h);
    let top = 0.86 * ht;
    f.part(
        b,
        [-hl + 0.02, hl - 0.02],
        [-hd + 0.05, hd],
        [0.0, 0.06],
        scale(body, 0.6),
    );
    f.part(b, [-hl, hl], [-hd + 0.03, hd], [0.06, top - 0.04], body);
    fronts(b, f, [-hl, hl], [0.06, top - 0.05], scale(body, 1.05), false);
    let white = pal::PORCELAIN;
    let rim = 0.07f32.min(0.15 * f.d);
    let back = 0.12f32.min(0.3 * f.d);
    f.part(b, [-hl, hl], [-hd, -hd + rim], [top - 0.04, top], white);
    f.part(b, [-hl, hl], [hd - back, hd], [top - 0.04, top], white);
    f.part(b, [-hl, -hl + rim], [-hd + rim, hd - back], [top - 0.04, top], white);
    f.part(b, [hl - rim, hl], [-hd + rim, hd - back], [top - 0.04, top], white);
    f.part(
        b,
        [-hl + rim, hl - rim],
        [-hd + rim, hd - back],
        [top - 0.16, top - 0.13],
        [200, 206, 212],
    );
    let fy = hd - back * 0.5;
    f.part(b, [-0.015, 0.015], [fy - 0.015, fy + 0.015], [top, ht], pal::METAL);
    f.part(
        b,
        [-0.015, 0.015],
        [fy - 0.12f32.min(back + 0.05), fy],
        [ht - 0.03, ht],
        pal::METAL,
    );
}

fn refrigerator(b: &mut MeshBuilder, f: &Local, h: u32) {
    let (hl, hd, ht) = (f.hl(), f.hd(), f.h);
    let body = vary(pick(&[[232, 234, 236], [190, 192, 196], [40, 40, 44]], h), h);
    f.part(b, [-hl, hl], [-hd + 0.04, hd], [0.0, ht], scale(body, 0.96));
    let split = 0.64 * ht;
    f.part(
        b,
        [-hl + 0.005, hl - 0.005],
        [-hd + 0.02, -hd + 0.04],
        [0.02, split - 0.008],
        body,
    );
    f.part(
        b,
        [-hl + 0.005, hl - 0.005],
        [-hd + 0.02, -hd + 0.04],
        [split + 0.008, ht - 0.01],
        body,
    );
    let hx = hl - 0.07;
    let handle = if body[0] < 100 { pal::METAL } else { [120, 122, 128] };
    f.part(
        b,
        [hx - 0.015, hx + 0.015],
        [-hd, -hd + 0.02],
        [split - 0.45f32.min(0.3 * ht), split - 0.08],
        handle,
    );
    f.part(
        b,
        [hx - 0.015, hx + 0.015],
        [-hd, -hd + 0.02],
        [split + 0.06, split + 0.3f32.min(0.25 * ht)],
        handle,
    );
}

fn counter(b: &mut MeshBuilder, f: &Local, h: u32) {
    let (hl, hd, ht) = (f.hl(), f.hd(), f.h);
    let body = vary(
        pick(&[[236, 232, 222], [176, 132, 86], [96, 120, 110], [70, 80, 96]], h),
        h,
    );
    let stone = vary(pick(&[[70, 70, 74], [220, 216, 206], [150, 140, 128]], h >> 6), h >> 11);
    let top = 0.04f32.min(0.08 * ht);
    f.part(
        b,
        [-hl + 0.02, hl - 0.02],
        [-hd + 0.07, hd],
        [0.0, 0.08],
        scale(body, 0.6),
    );
    f.part(b, [-hl, hl], [-hd + 0.05, hd], [0.08, ht - top], body);
    fronts(b, f, [-hl, hl], [0.08, ht - top - 0.01], scale(body, 1.05), false);
    // the fronts sit 2 cm further back than on a cabinet, under the overhanging top
    f.part(b, [-hl, hl], [-hd, hd], [ht - top, ht], stone);
}

fn bathtub(b: &mut MeshBuilder, f: &Local, _h: u32) {
    let (hl, hd, ht) = (f.hl(), f.hd(), f.h);
    let white = pal::PORCELAIN;
    let wall = 0.08f32.min(0.15 * f.d);
    let floor_top = 0.3 * ht;
    f.part(b, [-hl, hl], [-hd, hd], [0.0, floor_top], scale(white, 0.94));
    f.part(b, [-hl, hl], [-hd, -hd + wall], [floor_top, ht], white);
    f.part(b, [-hl, hl], [hd - wall, hd], [floor_top, ht], white);
    f.part(b, [-hl, -hl + wall], [-hd + wall, hd - wall], [floor_top, ht], white);
    f.part(b, [hl - wall, hl], [-hd + wall, hd - wall], [floor_top, ht], white);
    f.part(
        b,
        [-hl + wall, hl - wall],
        [-hd + wall, hd - wall],
        [floor_top, floor_top + 0.01],
        [196, 214, 226],
    );
    f.part(
        b,
        [-hl + wall * 0.2, -hl + wall * 0.8],
        [-0.02, 0.02],
        [ht - 0.001, ht],
        pal::METAL,
    );
}

fn shelf(b: &mut MeshBuilder, f: &Local, h: u32) {
    let (hl, hd, ht) = (f.hl(), f.hd(), f.h);
    let wood = vary(
        pick(&[pal::WOOD, [236, 232, 222], pal::DARK_WOOD, [176, 132, 86]], h),
        h,
    );
    let side = 0.03f32.min(0.1 * f.l);
    let board = 0.025f32.min(0.1 * ht);
    f.part(b, [-hl, -hl + side], [-hd, hd], [0.0, ht], wood);
    f.part(b, [hl - side, hl], [-hd, hd], [0.0, ht], wood);
    f.part(
        b,
        [-hl + side, hl - side],
        [hd - 0.015, hd],
        [0.0, ht],
        scale(wood, 0.8),
    );
    let n = ((ht / 0.38).round() as usize).max(1);
    let gap = ht / n as f32;
    let books = [
        [160, 40, 40],
        [40, 80, 150],
        [220, 190, 90],
        [50, 120, 70],
        [230, 230, 220],
        [110, 60, 120],
    ];
    for i in 0..=n {
        let z = (gap * i as f32).min(ht - board);
        f.part(
            b,
            [-hl + side, hl - side],
            [-hd, hd - 0.015],
            [z, z + board],
            scale(wood, 0.95),
        );
        if i == n {
            break;
        }
        // a row of books on each board, leaving gaps
        let mut x = -hl + side + 0.02;
        let mut k = pal::mix32(h ^ (i as u32 * 7919));
        let room = gap - board - 0.04;
        while x < hl - side - 0.06 && room > 0.05 {
            let w = 0.025 + (k & 0x1f) as f32 / 31.0 * 0.03;
            let bh = room * (0.6 + ((k >> 5) & 0x1f) as f32 / 31.0 * 0.38);
            if (k >> 10) & 7 != 0 {
                let c = books[((k >> 13) as usize) % books.len()];
                let x1 = (x + w).min(hl - side - 0.005);
                f.part(b, [x, x1], [-hd + 0.04, hd - 0.03], [z + board, z + board + bh], c);
            }
            x += w + 0.004;
            k = pal::mix32(k.wrapping_add(0x9e37_79b9));
        }
    }
}

fn lamp(b: &mut MeshBuilder, f: &Local, h: u32) {
    let (hl, hd, ht) = (f.hl(), f.hd(), f.h);
    let base = pick(&[pal::METAL, pal::BLACK, [180, 150, 90]], h);
    f.frustum(b, 0.0, 0.0, 0.0, 0.03, [0.6 * hl, 0.6 * hd], [0.5 * hl, 0.5 * hd], base);
    f.part(b, [-0.012, 0.012], [-0.012, 0.012], [0.03, 0.72 * ht], base);
    let shade = vary([236, 218, 170], h >> 4);
    f.frustum(
        b,
        0.0,
        0.0,
        0.7 * ht,
        ht,
        [0.98 * hl, 0.98 * hd],
        [0.6 * hl, 0.6 * hd],
        shade,
    );
}

fn stool(b: &mut MeshBuilder, f: &Local, h: u32) {
    let (hl, hd, ht) = (f.hl(), f.hd(), f.h);
    let wood = vary(pick(&[pal::WOOD, pal::DARK_WOOD, [60, 60, 64]], h), h);
    let leg = 0.035f32.min(0.1 * f.l);
    for (x, y) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
        let (cx, cy) = (x * 0.55 * hl, y * 0.55 * hd);
        f.part(
            b,
            [cx - leg * 0.5, cx + leg * 0.5],
            [cy - leg * 0.5, cy + leg * 0.5],
            [0.0, ht - 0.05],
            scale(wood, 0.85),
        );
    }
    f.part(
        b,
        [-0.55 * hl, 0.55 * hl],
        [-0.55 * hd, 0.55 * hd],
        [0.3 * ht, 0.3 * ht + 0.02],
        scale(wood, 0.85),
    );
    f.frustum(
        b,
        0.0,
        0.0,
        ht - 0.05,
        ht,
        [0.95 * hl, 0.95 * hd],
        [0.98 * hl, 0.98 * hd],
        wood,
    );
}

fn ball(b: &mut MeshBuilder, f: &Local, h: u32, category: Category) {
    let c = match category {
        Category::Apple => [190, 30, 30],
        Category::Basketball => [214, 110, 40],
        _ => vary([200, 200, 80], h),
    };
    f.ellipsoid(b, [0.0, 0.0, f.h * 0.5], [f.hl(), f.hd(), f.h * 0.5], vary(c, h));
}

/// Category colours for objects drawn as one box.
fn box_colour(category: Category) -> [u8; 3] {
    match category {
        Category::Shower => [200, 226, 236],
        Category::Fireplace => [150, 90, 70],
        Category::Towel => [240, 240, 250],
        Category::Cushion => [170, 60, 60],
        Category::Clothes => [90, 90, 140],
        Category::GymEquipment => [60, 60, 66],
        Category::GarbageCan => [90, 96, 100],
        Category::Laptop => [60, 62, 68],
        Category::Vase => [90, 120, 170],
        Category::Bowl => [230, 230, 220],
        Category::Mug => [230, 80, 60],
        _ => [170, 150, 130],
    }
}

fn plain_box(b: &mut MeshBuilder, f: &Local, h: u32, category: Category) {
    let (hl, hd, ht) = (f.hl(), f.hd(), f.h);
    match category {
        Category::Picture => {
            f.part(b, [-hl, hl], [-hd + 0.003, hd - 0.003], [0.0, ht], pal::DARK_WOOD);
            let canvas = pick(&[[70, 120, 170], [200, 150, 70], [90, 150, 90], [180, 80, 90]], h);
            let m = 0.05f32.min(0.15 * f.l.min(ht));
            f.part(b, [-hl + m, hl - m], [-hd, -hd + 0.003], [m, ht - m], canvas);
            f.part(b, [-hl + m, hl - m], [hd - 0.003, hd], [m, ht - m], canvas);
        }
        Category::Fireplace => {
            f.part(
                b,
                [-hl, hl],
                [-hd + 0.004, hd],
                [0.0, ht],
                vary(box_colour(category), h),
            );
            f.part(
                b,
                [-0.3 * f.l, 0.3 * f.l],
                [-hd, -hd + 0.004],
                [0.05, 0.55 * ht],
                [30, 24, 22],
            );
        }
        Category::Shower => {
            f.part(b, [-hl, hl], [-hd, hd], [0.0, 0.08f32.min(ht)], pal::PORCELAIN);
            let glass = box_colour(category);
            f.part(b, [-hl, hl], [hd - 0.02, hd], [0.08, ht], glass);
            f.part(b, [-hl, -hl + 0.02], [-hd, hd - 0.02], [0.08, ht], scale(glass, 0.95));
            f.part(b, [hl - 0.02, hl], [-hd, hd - 0.02], [0.08, ht], scale(glass, 0.95));
            f.part(
                b,
                [-0.06, 0.06],
                [hd - 0.12, hd - 0.02],
                [ht - 0.28, ht - 0.25],
                pal::METAL,
            );
        }
        _ => f.part(b, [-hl, hl], [-hd, hd], [0.0, ht], vary(box_colour(category), h)),
    }
}
