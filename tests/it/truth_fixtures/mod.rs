//! Hand-built scenes for the ground-truth tests: rooms, walls with doors,
//! a stair between two floors.
#![allow(dead_code)]

use pigeon::scene::{Category, Floor, Object, Opening, OpeningKind, Room, RoomType, Scene, SceneSource, Stair, Wall};

pub fn room(id: &str, t: RoomType, x0: f32, y0: f32, x1: f32, y1: f32) -> Room {
    Room {
        id: id.into(),
        room_type: t,
        polygon: vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1]],
    }
}

pub fn wall(id: &str, a: [f32; 2], b: [f32; 2], doors: &[(f32, f32)]) -> Wall {
    Wall {
        id: id.into(),
        a,
        b,
        thickness: 0.1,
        height: 2.5,
        openings: doors
            .iter()
            .map(|&(s, e)| Opening {
                kind: OpeningKind::Door,
                start: s,
                end: e,
                bottom: 0.0,
                top: 2.0,
            })
            .collect(),
    }
}

/// The four walls around a rectangle.
pub fn box_walls(prefix: &str, x0: f32, y0: f32, x1: f32, y1: f32) -> Vec<Wall> {
    vec![
        wall(&format!("{prefix}s"), [x0, y0], [x1, y0], &[]),
        wall(&format!("{prefix}e"), [x1, y0], [x1, y1], &[]),
        wall(&format!("{prefix}n"), [x1, y1], [x0, y1], &[]),
        wall(&format!("{prefix}w"), [x0, y1], [x0, y0], &[]),
    ]
}

pub fn object(id: &str, c: Category, center: [f32; 3], size: [f32; 3], yaw: f32) -> Object {
    Object {
        id: id.into(),
        category: c,
        center,
        size,
        yaw,
        shape: None,
        source_type: None,
    }
}

pub fn scene(id: &str, floors: Vec<Floor>, stairs: Vec<Stair>) -> Scene {
    Scene {
        format_version: 1,
        id: id.into(),
        source: SceneSource::Native,
        floors,
        stairs,
    }
}

pub fn floor(elevation: f32, rooms: Vec<Room>, walls: Vec<Wall>, objects: Vec<Object>) -> Floor {
    Floor {
        elevation,
        ceiling_height: 2.5,
        rooms,
        walls,
        objects,
    }
}

/// One empty w x h room with a small plant at `goal`.
pub fn open_room(w: f32, h: f32, goal: [f32; 2]) -> Scene {
    let f = floor(
        0.0,
        vec![room("r", RoomType::LivingRoom, 0.0, 0.0, w, h)],
        box_walls("w", 0.0, 0.0, w, h),
        vec![object(
            "plant",
            Category::Plant,
            [goal[0], goal[1], 0.5],
            [0.1, 0.1, 1.0],
            0.0,
        )],
    );
    scene("open", vec![f], vec![])
}

/// A 10 x 10 room split by a wall from (5, 0) to (5, 6) (the top 4 m open),
/// a plant at `goal`.
pub fn wall_corner(goal: [f32; 2]) -> Scene {
    let mut walls = box_walls("w", 0.0, 0.0, 10.0, 10.0);
    walls.push(wall("mid", [5.0, 0.0], [5.0, 6.0], &[]));
    let f = floor(
        0.0,
        vec![room("r", RoomType::LivingRoom, 0.0, 0.0, 10.0, 10.0)],
        walls,
        vec![object(
            "plant",
            Category::Plant,
            [goal[0], goal[1], 0.5],
            [0.1, 0.1, 1.0],
            0.0,
        )],
    );
    scene("corner", vec![f], vec![])
}

/// Two 5 x 4 rooms side by side, the wall between them at x = 5 with a door
/// from y = 1.5 to 2.4 when `door`; a toilet in the right room.
pub fn two_rooms(door: bool) -> Scene {
    let mut walls = box_walls("w", 0.0, 0.0, 10.0, 4.0);
    let doors: &[(f32, f32)] = if door { &[(1.5, 2.4)] } else { &[] };
    walls.push(wall("mid", [5.0, 0.0], [5.0, 4.0], doors));
    let f = floor(
        0.0,
        vec![
            room("left", RoomType::Bedroom, 0.0, 0.0, 5.0, 4.0),
            room("right", RoomType::Bathroom, 5.0, 0.0, 10.0, 4.0),
        ],
        walls,
        vec![object(
            "toilet",
            Category::Toilet,
            [9.6, 2.0, 0.375],
            [0.7, 0.4, 0.75],
            std::f32::consts::PI,
        )],
    );
    scene("two-rooms", vec![f], vec![])
}

/// Two 10 x 6 floors; a stair on floor 0 from (2, 3) climbing +x, 1 m wide,
/// 3 m run, 2.5 m rise; a bed on floor 1 with its footprint x in [7.5, 9.5].
pub fn two_floors() -> Scene {
    let f0 = floor(
        0.0,
        vec![room("hall0", RoomType::Hallway, 0.0, 0.0, 10.0, 6.0)],
        box_walls("a", 0.0, 0.0, 10.0, 6.0),
        vec![object("chair", Category::Chair, [8.0, 1.0, 0.45], [0.5, 0.5, 0.9], 0.0)],
    );
    let f1 = floor(
        2.5,
        vec![room("hall1", RoomType::Hallway, 0.0, 0.0, 10.0, 6.0)],
        box_walls("b", 0.0, 0.0, 10.0, 6.0),
        vec![object("bed", Category::Bed, [8.5, 3.0, 2.8], [2.0, 1.6, 0.6], 0.0)],
    );
    let stair = Stair {
        id: "stair".into(),
        lower_floor: 0,
        upper_floor: 1,
        bottom: [2.0, 3.0],
        yaw: 0.0,
        width: 1.0,
        run: 3.0,
        rise: 2.5,
        steps: 15,
    };
    scene("two-floors", vec![f0, f1], vec![stair])
}

/// The scene turned by `angle` radians about the origin (plans, walls,
/// objects and stairs alike).
pub fn rotated(mut s: Scene, angle: f32) -> Scene {
    let (sn, cs) = angle.sin_cos();
    let rot = |p: [f32; 2]| [p[0] * cs - p[1] * sn, p[0] * sn + p[1] * cs];
    for f in &mut s.floors {
        for r in &mut f.rooms {
            r.polygon = r.polygon.iter().map(|&p| rot(p)).collect();
        }
        for w in &mut f.walls {
            w.a = rot(w.a);
            w.b = rot(w.b);
        }
        for o in &mut f.objects {
            let c = rot([o.center[0], o.center[1]]);
            o.center = [c[0], c[1], o.center[2]];
            o.yaw += angle;
        }
    }
    for st in &mut s.stairs {
        st.bottom = rot(st.bottom);
        st.yaw += angle;
    }
    s
}

/// The plan centre that puts a `w` x `d` footprint turned by `yaw` with its
/// largest x and largest y both at `corner`.
pub fn tucked_into(corner: [f32; 2], w: f32, d: f32, yaw: f32) -> [f32; 2] {
    let (s, c) = yaw.sin_cos();
    let ex = (0.5 * w * c).abs() + (0.5 * d * s).abs();
    let ey = (0.5 * w * s).abs() + (0.5 * d * c).abs();
    [corner[0] - ex, corner[1] - ey]
}

/// How far the bed of [`l_corner`] stands from the centre lines of the two
/// walls meeting at its corner: ProcTHOR puts furniture against a wall face
/// that has no thickness, our 0.1 m walls take 5 cm off each room, so the
/// footprint overlaps the wall band by 2.5 cm (less than a cell).
pub const TUCK: f32 = 0.025;

/// An L corner with a room wrapped round its outside, the pattern that made
/// goal regions leak through wall corners (issue 13). A 5 x 5 m bedroom A
/// (0..5, 0..5) with a 1.6 x 2.1 m bed `bed_yaw` radians turned, its footprint
/// reaching [`TUCK`] from the centre lines of the walls meeting at (5, 5);
/// an L-shaped living room C wraps round that corner (x 5..8 or y 5..8, up
/// to 8); a hallway B (y -3..0) runs below both. Every wall is exactly its
/// centre-line segment between room corners, split where rooms meet, as
/// ProcTHOR writes them (no segment lengthened to close its corner).
/// Doors: A-B at x 0.6..1.5 always; C-B at x 6.6..7.5 when `hall_door`
/// (else C has no door at all); A-C in the wall x = 5 at y 3.0..3.9 when
/// `corner_door` (within a metre of the bed, so the bed is seen through it).
pub fn l_corner(bed_yaw: f32, hall_door: bool, corner_door: bool) -> Scene {
    let corner_doors: &[(f32, f32)] = if corner_door { &[(1.1, 2.0)] } else { &[] };
    let hall_doors: &[(f32, f32)] = if hall_door { &[(0.5, 1.4)] } else { &[] };
    let walls = vec![
        wall("a_c_north", [0.0, 5.0], [5.0, 5.0], &[]),
        wall("a_c_east", [5.0, 5.0], [5.0, 0.0], corner_doors),
        wall("a_b", [5.0, 0.0], [0.0, 0.0], &[(3.5, 4.4)]),
        wall("c_b", [8.0, 0.0], [5.0, 0.0], hall_doors),
        wall("a_west", [0.0, 0.0], [0.0, 5.0], &[]),
        wall("c_west", [0.0, 5.0], [0.0, 8.0], &[]),
        wall("c_north", [0.0, 8.0], [8.0, 8.0], &[]),
        wall("c_east", [8.0, 8.0], [8.0, 0.0], &[]),
        wall("b_east", [8.0, 0.0], [8.0, -3.0], &[]),
        wall("b_south", [8.0, -3.0], [0.0, -3.0], &[]),
        wall("b_west", [0.0, -3.0], [0.0, 0.0], &[]),
    ];
    let c = tucked_into([5.0 - TUCK, 5.0 - TUCK], 1.6, 2.1, bed_yaw);
    let rooms = vec![
        room("a", RoomType::Bedroom, 0.0, 0.0, 5.0, 5.0),
        Room {
            id: "c".into(),
            room_type: RoomType::LivingRoom,
            polygon: vec![[5.0, 0.0], [8.0, 0.0], [8.0, 8.0], [0.0, 8.0], [0.0, 5.0], [5.0, 5.0]],
        },
        room("b", RoomType::Hallway, 0.0, -3.0, 8.0, 0.0),
    ];
    let bed = object("bed", Category::Bed, [c[0], c[1], 0.3], [1.6, 2.1, 0.6], bed_yaw);
    scene("l-corner", vec![floor(0.0, rooms, walls, vec![bed])], vec![])
}
