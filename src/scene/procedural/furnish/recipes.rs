//! What goes in each type of room, and how it is arranged.
//!
//! Sizes start from [`Category::typical_size`] with a little jitter. The
//! front of every piece is its local +y (a bed's foot, a sofa's seat, a TV's
//! screen, a toilet's bowl); for beds and toilets, whose typical size lists
//! the long side first, the generator swaps the two plan extents so that
//! `size[0]` is the width across the front.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::super::rect::Rect;
use super::space::{Facing, Frame, Piece, Space};
use super::{jitter, wall_spots};
use crate::scene::category::{Category, RoomType};

/// One room being furnished, with what the recipe needs to know of the house.
pub struct RoomJob<'a> {
    pub ty: RoomType,
    pub space: &'a mut Space,
    pub rng: &'a mut ChaCha8Rng,
    /// 0..=1, the share of optional pieces that are tried.
    pub clutter: f32,
    /// The house has no kitchen: the living room gets a kitchenette.
    pub kitchenette: bool,
    /// The floor has no dining room: the kitchen gets a table if it can.
    pub eat_in: bool,
}

impl RoomJob<'_> {
    fn maybe(&mut self, p: f32) -> bool {
        let p = (p * (0.5 + self.clutter)).clamp(0.0, 1.0);
        self.rng.random_bool(f64::from(p))
    }

    fn size(&mut self, c: Category, frac: f32) -> [f32; 3] {
        let s = c.typical_size();
        [
            jitter(self.rng, s[0], frac),
            jitter(self.rng, s[1], frac),
            jitter(self.rng, s[2], frac),
        ]
    }

    /// Stand a piece against some wall; `front` metres before it stay free.
    fn on_wall(&mut self, c: Category, src: &'static str, size: [f32; 3], front: f32) -> bool {
        let clear = self.space.clear;
        for frame in wall_spots(self.rng, &clear, size[0], 6) {
            let piece = Piece::from_back(c, src, size, frame.facing, frame.back).with_front(front);
            if self.space.try_place(vec![piece]) {
                return true;
            }
        }
        false
    }

    /// A plant (or another small piece) in some corner.
    fn in_corner(&mut self, c: Category, src: &'static str, size: [f32; 3]) -> bool {
        let clear = self.space.clear;
        let spots = wall_spots(self.rng, &clear, size[0], 0);
        for frame in spots {
            let piece = Piece::from_back(c, src, size, frame.facing, frame.back);
            if self.space.try_place(vec![piece]) {
                return true;
            }
        }
        false
    }

    fn plant(&mut self) -> bool {
        let mut s = self.size(Category::Plant, 0.2);
        s[1] = s[0];
        s[2] = self.rng.random_range(0.6..1.5);
        self.in_corner(Category::Plant, "potted_plant", s)
    }
}

/// Furnish one room; `false` if a piece the room type requires did not fit.
pub fn furnish(job: &mut RoomJob<'_>) -> bool {
    match job.ty {
        RoomType::LivingRoom => living_room(job),
        RoomType::Kitchen => kitchen(job),
        RoomType::DiningRoom => dining_room(job),
        RoomType::Bedroom => bedroom(job),
        RoomType::Bathroom => bathroom(job),
        RoomType::Office => office(job),
        RoomType::Hallway => hallway(job),
        RoomType::Laundry => laundry(job),
        RoomType::Storage | RoomType::Other => storage(job),
    }
}

fn living_room(job: &mut RoomJob<'_>) -> bool {
    if job.kitchenette {
        kitchen_run(job);
    }
    let ok = tv_and_sofa(job);
    if job.maybe(0.5) {
        let size = [0.8, 0.8, 0.85];
        job.on_wall(Category::Chair, "armchair", size, 0.5);
    }
    let planted = job.plant();
    if job.kitchenette {
        table_with_chairs(job, Category::Table, [1.0, 0.75, 0.75], 2);
    }
    if job.maybe(0.4) {
        let s = job.size(Category::Shelf, 0.15);
        job.on_wall(Category::Shelf, "bookshelf", s, 0.5);
    }
    if job.maybe(0.3) {
        let s = job.size(Category::Lamp, 0.1);
        job.in_corner(Category::Lamp, "floor_lamp", s);
    }
    if job.maybe(0.3) {
        job.plant();
    }
    ok && planted
}

/// A TV against a wall and a sofa facing it, a coffee table between.
fn tv_and_sofa(job: &mut RoomJob<'_>) -> bool {
    let tv = [jitter(job.rng, 1.2, 0.15), 0.4, jitter(job.rng, 1.1, 0.08)];
    let sofa = [job.rng.random_range(1.7..2.3f32), jitter(job.rng, 0.9, 0.08), 0.85];
    let clear = job.space.clear;
    let frames = wall_spots(job.rng, &clear, tv[0], 4);
    for frame in frames {
        let n = job.space.pieces.len();
        let tv_piece =
            Piece::from_back(Category::TvMonitor, "tv_on_stand", tv, frame.facing, frame.back).with_front(0.6);
        // try to keep the TV aligned with the room's middle
        if !job.space.try_place(vec![tv_piece]) {
            continue;
        }
        let room_depth = if frame.facing.along_x() {
            clear.height()
        } else {
            clear.width()
        };
        let against_opposite = room_depth - tv[1] - sofa[1];
        let mut gaps = vec![2.4, 2.2, 2.7, 2.0, 3.0, 1.8];
        if (1.7..=3.6).contains(&against_opposite) {
            gaps.insert(0, against_opposite);
        }
        for gap in gaps {
            let b = tv[1] + gap + sofa[1];
            let back = frame.point(0.0, b);
            let sofa_piece =
                Piece::from_back(Category::Sofa, "sofa", sofa, frame.facing.opposite(), back).with_front(0.35);
            if job.space.try_place(vec![sofa_piece]) {
                if gap >= 1.75 {
                    let ct = [jitter(job.rng, 1.0, 0.1), 0.55, 0.45];
                    let ct_back = frame.point(0.0, tv[1] + gap - 0.4);
                    let table = Piece::from_back(Category::Table, "coffee_table", ct, frame.facing.opposite(), ct_back);
                    job.space.try_place(vec![table]);
                }
                // nothing else goes between the TV and the sofa
                let half = sofa[0].max(tv[0]) * 0.5;
                let p = frame.point(-half, tv[1]);
                let q = frame.point(half, tv[1] + gap);
                job.space.pieces[n].reserve.push(Rect::new(p[0], p[1], q[0], q[1]));
                return true;
            }
        }
        job.space.truncate(n);
    }
    false
}

/// One piece of a kitchen run: category, generator name, size.
type RunPiece = (Category, &'static str, [f32; 3]);

/// Counter, stove, sink and fridge along one wall (or split over two).
fn kitchen_run(job: &mut RoomJob<'_>) -> bool {
    let depth = 0.62;
    let fridge = [0.75, 0.7, 1.85];
    let counter_a = [job.rng.random_range(0.6..1.4f32), depth, 0.9];
    let stove = [0.6, depth, 0.9];
    let sink = [0.8, depth, 0.9];
    let counter_b = [job.rng.random_range(0.4..1.0f32), depth, 0.9];
    let full: Vec<RunPiece> = vec![
        (Category::Refrigerator, "refrigerator", fridge),
        (Category::Counter, "counter", counter_a),
        (Category::Stove, "stove", stove),
        (Category::Counter, "counter", counter_b),
        (Category::Sink, "kitchen_sink", sink),
    ];
    // longest first; then without the second counter; then split in two
    let variants: Vec<Vec<Vec<RunPiece>>> = vec![
        vec![full.clone()],
        vec![vec![full[0], full[1], full[2], full[4]]],
        vec![vec![full[0], full[1]], vec![full[2], full[4]]],
        vec![vec![full[1], full[2]], vec![full[0]], vec![full[4]]],
        vec![vec![full[2], full[4]], vec![full[0]]],
    ];
    let n = job.space.pieces.len();
    for runs in variants {
        let mut all = true;
        for run in &runs {
            if !place_run(job, run) {
                all = false;
                break;
            }
        }
        if all {
            return true;
        }
        job.space.truncate(n);
    }
    false
}

fn place_run(job: &mut RoomJob<'_>, run: &[RunPiece]) -> bool {
    let total: f32 = run.iter().map(|p| p.2[0]).sum();
    let clear = job.space.clear;
    for frame in wall_spots(job.rng, &clear, total, 4) {
        let mut a = total * 0.5;
        let mut group = Vec::new();
        for &(c, src, size) in run {
            let back = frame.point(a - size[0] * 0.5, 0.0);
            a -= size[0];
            group.push(Piece::from_back(c, src, size, frame.facing, back).with_front(0.9));
        }
        if job.space.try_place(group) {
            return true;
        }
    }
    false
}

/// A table somewhere in the room with chairs around it facing it; at least
/// `min_chairs` must fit or nothing is placed.
fn table_with_chairs(job: &mut RoomJob<'_>, c: Category, size: [f32; 3], min_chairs: usize) -> bool {
    let clear = job.space.clear;
    let chair = [0.46, 0.46, 0.9];
    for attempt in 0..24 {
        let facing = if (clear.width() >= clear.height()) == (attempt % 4 != 3) {
            Facing::PosY
        } else {
            Facing::PosX
        };
        let (half_w, half_h) = if facing.along_x() {
            (size[0] * 0.5, size[1] * 0.5)
        } else {
            (size[1] * 0.5, size[0] * 0.5)
        };
        let mx = (clear.width() * 0.5 - half_w - 0.55).max(0.0) * 0.6;
        let my = (clear.height() * 0.5 - half_h - 0.55).max(0.0) * 0.6;
        let cc = clear.center();
        let center = if attempt == 0 {
            cc
        } else {
            [
                cc[0] + job.rng.random_range(-mx..=mx),
                cc[1] + job.rng.random_range(-my..=my),
            ]
        };
        let v = facing.vector();
        let back = [center[0] - v[0] * size[1] * 0.5, center[1] - v[1] * size[1] * 0.5];
        let table = Piece::from_back(
            c,
            if c == Category::DiningTable {
                "dining_table"
            } else {
                "table"
            },
            size,
            facing,
            back,
        );
        let n = job.space.pieces.len();
        if !job.space.try_place(vec![table.clone()]) {
            continue;
        }
        let f = table.frame();
        let per_side = (((size[0] + 0.1) / 0.62).floor() as usize).clamp(1, 3);
        let mut spots: Vec<Frame> = Vec::new();
        for k in 0..per_side {
            let a = (k as f32 + 0.5) * size[0] / per_side as f32 - size[0] * 0.5;
            // in front of the table, facing back at it
            spots.push(Frame {
                back: f.point(a, size[1] + 0.05 + chair[1]),
                facing: facing.opposite(),
            });
            spots.push(Frame {
                back: f.point(a, -0.05 - chair[1]),
                facing,
            });
        }
        let end = size[0] * 0.5 + 0.05 + chair[1];
        spots.push(Frame {
            back: f.point(end, size[1] * 0.5),
            facing: facing.left().opposite(),
        });
        spots.push(Frame {
            back: f.point(-end, size[1] * 0.5),
            facing: facing.left(),
        });
        let mut chairs = 0;
        for spot in spots {
            let p = Piece::from_back(Category::Chair, "chair", chair, spot.facing, spot.back);
            if job.space.try_place(vec![p]) {
                chairs += 1;
            }
        }
        if chairs >= min_chairs {
            return true;
        }
        job.space.truncate(n);
    }
    false
}

fn kitchen(job: &mut RoomJob<'_>) -> bool {
    let ok = kitchen_run(job);
    if job.eat_in {
        let size = [jitter(job.rng, 1.1, 0.1), 0.75, 0.75];
        table_with_chairs(job, Category::Table, size, 2);
    }
    if job.maybe(0.5) {
        let s = job.size(Category::GarbageCan, 0.1);
        job.in_corner(Category::GarbageCan, "garbage_can", s);
    }
    if job.maybe(0.25) {
        job.plant();
    }
    ok
}

fn dining_room(job: &mut RoomJob<'_>) -> bool {
    let mut ok = false;
    for len in [1.8, 1.6, 1.4, 1.2] {
        let size = [jitter(job.rng, len, 0.03), jitter(job.rng, 0.9, 0.05), 0.75];
        if table_with_chairs(job, Category::DiningTable, size, 4.min((len / 0.4) as usize)) {
            ok = true;
            break;
        }
    }
    if !ok {
        ok = table_with_chairs(job, Category::DiningTable, [1.1, 0.8, 0.75], 2);
    }
    if job.maybe(0.5) {
        let s = job.size(Category::Cabinet, 0.15);
        job.on_wall(Category::Cabinet, "sideboard", [s[0] * 1.5, s[1], s[2]], 0.6);
    }
    if job.maybe(0.6) {
        job.plant();
    }
    ok
}

fn bedroom(job: &mut RoomJob<'_>) -> bool {
    let clear = job.space.clear;
    let short = clear.width().min(clear.height());
    let widths: Vec<f32> = [1.8, 1.6, 1.4, 1.0, 0.9]
        .into_iter()
        .filter(|&w| w + 0.6 <= short)
        .collect();
    let start = job.rng.random_range(0..widths.len().clamp(1, 2));
    let mut placed = false;
    'bed: for &w in widths.iter().skip(start) {
        let size = [w, jitter(job.rng, 2.05, 0.02), 0.55];
        for frame in wall_spots(job.rng, &clear, w, 6) {
            let bed = Piece::from_back(Category::Bed, "bed", size, frame.facing, frame.back).with_front(0.5);
            let (hw, len) = (w * 0.5, size[1]);
            // room to get in: both sides, else one side (bed in a corner)
            let sides = [
                vec![(hw, hw + 0.55), (-hw - 0.55, -hw)],
                vec![(hw, hw + 0.6)],
                vec![(-hw - 0.6, -hw)],
            ];
            for side in sides {
                let mut b = bed.clone();
                for (a0, a1) in side {
                    let z = b.local_rect(a0, a1, 0.5, len);
                    b.reserve.push(z);
                }
                if job.space.try_place(vec![b.clone()]) {
                    let f = b.frame();
                    for s in [1.0f32, -1.0] {
                        let ns = [0.45, 0.4, 0.55];
                        let back = f.point(s * (hw + 0.05 + ns[0] * 0.5), 0.0);
                        let p = Piece::from_back(Category::Cabinet, "nightstand", ns, frame.facing, back);
                        job.space.try_place(vec![p]);
                    }
                    placed = true;
                    break 'bed;
                }
            }
        }
    }
    if job.maybe(0.8) {
        let size = [job.rng.random_range(1.0..1.6f32), 0.6, 2.0];
        job.on_wall(Category::Cabinet, "wardrobe", size, 0.7);
    }
    if job.maybe(0.3) {
        let s = job.size(Category::ChestOfDrawers, 0.1);
        job.on_wall(Category::ChestOfDrawers, "chest_of_drawers", s, 0.6);
    }
    if job.maybe(0.25) {
        desk_with_chair(job);
    }
    if job.maybe(0.35) {
        job.plant();
    }
    placed
}

fn desk_with_chair(job: &mut RoomJob<'_>) -> bool {
    let desk = [job.rng.random_range(1.0..1.5f32), jitter(job.rng, 0.65, 0.08), 0.75];
    let chair = [0.5, 0.5, 0.95];
    let clear = job.space.clear;
    for frame in wall_spots(job.rng, &clear, desk[0], 4) {
        let d = Piece::from_back(Category::Desk, "desk", desk, frame.facing, frame.back);
        let back = frame.point(0.0, desk[1] + 0.15 + chair[1]);
        let mut c = Piece::from_back(Category::Chair, "desk_chair", chair, frame.facing.opposite(), back);
        let behind = c.local_rect(-0.3, 0.3, -0.4, 0.0);
        c.reserve.push(behind);
        if job.space.try_place(vec![d, c]) {
            return true;
        }
    }
    false
}

fn bathroom(job: &mut RoomJob<'_>) -> bool {
    let toilet = [0.4, 0.7, 0.75];
    let ok = job.on_wall(Category::Toilet, "toilet", toilet, 0.55);
    let sink = [jitter(job.rng, 0.6, 0.1), 0.45, 0.85];
    job.on_wall(Category::Sink, "washbasin", sink, 0.55);
    let clear = job.space.clear;
    let long = clear.width().max(clear.height());
    let tub = [jitter(job.rng, 1.7, 0.03), 0.75, 0.55];
    let bathed = long >= tub[0] + 0.05 && job.rng.random_bool(0.6) && job.in_corner(Category::Bathtub, "bathtub", tub);
    if !bathed {
        job.in_corner(Category::Shower, "shower", [0.9, 0.9, 2.0]);
    }
    if job.maybe(0.3) {
        let s = job.size(Category::GarbageCan, 0.1);
        job.in_corner(Category::GarbageCan, "bin", [s[0] * 0.7, s[1] * 0.7, s[2] * 0.7]);
    }
    ok
}

fn office(job: &mut RoomJob<'_>) -> bool {
    let ok = desk_with_chair(job);
    if job.maybe(0.7) {
        let s = job.size(Category::Shelf, 0.15);
        job.on_wall(Category::Shelf, "bookshelf", s, 0.6);
    }
    if job.maybe(0.5) {
        job.plant();
    }
    if job.maybe(0.3) {
        job.on_wall(Category::Cabinet, "filing_cabinet", [0.5, 0.6, 0.75], 0.6);
    }
    ok
}

fn hallway(job: &mut RoomJob<'_>) -> bool {
    if job.maybe(0.5) {
        job.on_wall(Category::Cabinet, "shoe_cabinet", [0.8, 0.35, 0.9], 0.0);
    }
    if job.maybe(0.5) {
        let mut s = job.size(Category::Plant, 0.2);
        s[0] = s[0].min(0.4);
        s[1] = s[0];
        job.in_corner(Category::Plant, "potted_plant", s);
    }
    true
}

fn laundry(job: &mut RoomJob<'_>) -> bool {
    job.on_wall(Category::Other, "washing_machine", [0.6, 0.6, 0.85], 0.7);
    if job.maybe(0.6) {
        job.on_wall(Category::Other, "dryer", [0.6, 0.6, 0.85], 0.7);
    }
    if job.maybe(0.5) {
        job.on_wall(Category::Sink, "utility_sink", [0.6, 0.5, 0.85], 0.6);
    }
    if job.maybe(0.4) {
        let s = job.size(Category::Shelf, 0.1);
        job.on_wall(Category::Shelf, "shelf", [s[0], s[1], s[2]], 0.5);
    }
    true
}

fn storage(job: &mut RoomJob<'_>) -> bool {
    for _ in 0..2 {
        let s = job.size(Category::Shelf, 0.15);
        job.on_wall(Category::Shelf, "storage_shelf", s, 0.6);
    }
    if job.maybe(0.5) {
        let s = job.size(Category::Cabinet, 0.1);
        job.on_wall(Category::Cabinet, "cabinet", s, 0.6);
    }
    true
}
