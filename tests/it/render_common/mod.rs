//! A hand-built two-floor house for the renderer's tests: five rooms on the
//! ground floor with door and window openings, a stair up to an open upper
//! floor, and at least one object of every shape kind.

#![allow(dead_code)]

use std::f32::consts::{FRAC_PI_2, PI};

use pigeon::scene::{
    Category, Floor, Object, Opening, OpeningKind, Room, RoomType, Scene, SceneSource, ShapeKind, Stair, Wall,
};

fn rect(x0: f32, y0: f32, x1: f32, y1: f32) -> Vec<[f32; 2]> {
    vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1]]
}

fn room(id: &str, t: RoomType, p: Vec<[f32; 2]>) -> Room {
    Room {
        id: id.into(),
        room_type: t,
        polygon: p,
    }
}

fn door(start: f32, end: f32) -> Opening {
    Opening {
        kind: OpeningKind::Door,
        start,
        end,
        bottom: 0.0,
        top: 2.05,
    }
}

fn window(start: f32, end: f32) -> Opening {
    Opening {
        kind: OpeningKind::Window,
        start,
        end,
        bottom: 0.9,
        top: 2.0,
    }
}

fn wall(id: &str, a: [f32; 2], b: [f32; 2], h: f32, openings: Vec<Opening>) -> Wall {
    Wall {
        id: id.into(),
        a,
        b,
        thickness: 0.12,
        height: h,
        openings,
    }
}

fn obj(id: &str, c: Category, xy: [f32; 2], floor_z: f32, yaw: f32, shape: Option<ShapeKind>) -> Object {
    let size = c.typical_size();
    Object {
        id: id.into(),
        category: c,
        center: [xy[0], xy[1], floor_z + size[2] * 0.5],
        size,
        yaw,
        shape,
        source_type: None,
    }
}

trait Sized3 {
    fn sized(self, size: [f32; 3]) -> Self;
}

impl Sized3 for Object {
    /// Replace the size, keeping the object standing on the same floor.
    fn sized(mut self, size: [f32; 3]) -> Object {
        let bottom = self.center[2] - self.size[2] * 0.5;
        self.size = size;
        self.center[2] = bottom + size[2] * 0.5;
        self
    }
}

/// The test house. Ground floor 10 x 8 m: living room and kitchen in front
/// (y < 4), bedroom, bathroom and hallway behind; a stair in the hallway
/// climbs +y to an upper floor (elevation 3.0, a 0.3 m slab above the
/// ground-floor ceiling).
pub fn hand_house() -> Scene {
    let h0 = 2.7;
    let ground_rooms = vec![
        room("living", RoomType::LivingRoom, rect(0.0, 0.0, 6.0, 4.0)),
        room("kitchen", RoomType::Kitchen, rect(6.0, 0.0, 10.0, 4.0)),
        room("bedroom", RoomType::Bedroom, rect(0.0, 4.0, 5.0, 8.0)),
        room("bathroom", RoomType::Bathroom, rect(5.0, 4.0, 7.0, 8.0)),
        room("hallway", RoomType::Hallway, rect(7.0, 4.0, 10.0, 8.0)),
    ];
    let ground_walls = vec![
        wall(
            "s",
            [0.0, 0.0],
            [10.0, 0.0],
            h0,
            vec![window(1.5, 3.0), door(4.5, 5.4), window(7.5, 9.0)],
        ),
        wall("e", [10.0, 0.0], [10.0, 8.0], h0, vec![window(1.0, 2.5)]),
        wall("n", [10.0, 8.0], [0.0, 8.0], h0, vec![window(7.0, 8.5)]),
        wall("w", [0.0, 8.0], [0.0, 0.0], h0, vec![window(5.0, 7.0)]),
        wall("i1", [6.0, 0.0], [6.0, 4.0], h0, vec![door(2.6, 3.5)]),
        wall(
            "i2",
            [0.0, 4.0],
            [10.0, 4.0],
            h0,
            vec![door(3.8, 4.7), door(5.6, 6.4), door(7.8, 9.0)],
        ),
        wall("i3", [5.0, 4.0], [5.0, 8.0], h0, vec![]),
        wall("i4", [7.0, 4.0], [7.0, 8.0], h0, vec![]),
    ];
    let z = 0.0;
    let objects = vec![
        obj("sofa", Category::Sofa, [2.5, 0.6], z, 0.0, None),
        obj("tv", Category::TvMonitor, [2.5, 3.75], z, PI, None),
        obj("coffee_table", Category::Table, [2.5, 2.0], z, 0.0, None),
        obj("plant", Category::Plant, [0.45, 0.45], z, 0.0, None),
        obj("lamp", Category::Lamp, [5.5, 0.4], z, 0.0, None),
        obj("shelf", Category::Shelf, [0.3, 2.4], z, -FRAC_PI_2, None),
        obj("ball", Category::Basketball, [4.2, 2.6], z, 0.0, None),
        obj("counter", Category::Counter, [8.0, 3.6], z, PI, None),
        obj("fridge", Category::Refrigerator, [9.55, 2.2], z, FRAC_PI_2, None),
        obj("stove", Category::Stove, [6.5, 3.6], z, PI, None),
        obj("kitchen_sink", Category::Sink, [9.6, 0.5], z, FRAC_PI_2, None),
        obj("dining_table", Category::DiningTable, [8.0, 1.6], z, 0.0, None),
        obj("chair_a", Category::Chair, [7.6, 0.85], z, 0.0, None),
        obj("chair_b", Category::Chair, [8.4, 2.35], z, PI, None),
        obj("stool", Category::Stool, [6.6, 1.2], z, 0.0, None),
        obj("bed", Category::Bed, [2.5, 6.9], z, PI, None).sized([1.6, 2.0, 0.6]),
        obj("drawers", Category::ChestOfDrawers, [0.4, 5.2], z, -FRAC_PI_2, None),
        obj("nightstand", Category::Cabinet, [1.0, 7.7], z, PI, None),
        obj("toilet", Category::Toilet, [6.5, 7.55], z, PI, None).sized([0.42, 0.7, 0.75]),
        obj("bathtub", Category::Bathtub, [6.55, 5.9], z, FRAC_PI_2, None),
        obj("bath_sink", Category::Sink, [5.3, 6.5], z, -FRAC_PI_2, None),
        obj("crate", Category::Other, [7.6, 7.5], z, 0.3, Some(ShapeKind::Box)),
    ];
    let stair = Stair {
        id: "stair".into(),
        lower_floor: 0,
        upper_floor: 1,
        bottom: [9.3, 4.5],
        yaw: FRAC_PI_2,
        width: 0.9,
        run: 3.0,
        rise: 3.0,
        steps: 15,
    };
    let z1 = 3.0;
    let h1 = 2.6;
    let upper = Floor {
        elevation: z1,
        ceiling_height: h1,
        rooms: vec![room("office", RoomType::Office, rect(0.0, 0.0, 10.0, 8.0))],
        walls: vec![
            wall("us", [0.0, 0.0], [10.0, 0.0], h1, vec![window(2.0, 4.0)]),
            wall("ue", [10.0, 0.0], [10.0, 8.0], h1, vec![]),
            wall("un", [10.0, 8.0], [0.0, 8.0], h1, vec![window(3.0, 5.0)]),
            wall("uw", [0.0, 8.0], [0.0, 0.0], h1, vec![]),
        ],
        objects: vec![
            obj("desk", Category::Desk, [3.0, 0.45], z1, 0.0, None),
            obj("desk_chair", Category::Chair, [3.0, 1.1], z1, PI, None),
            obj("gym", Category::GymEquipment, [6.0, 6.0], z1, 0.5, None),
            obj("picture", Category::Picture, [5.0, 7.9], z1 + 1.2, PI, None),
            obj("sofa_up", Category::Sofa, [2.0, 6.5], z1, PI, None),
        ],
    };
    Scene {
        format_version: 1,
        id: "hand_house".into(),
        source: SceneSource::Native,
        floors: vec![
            Floor {
                elevation: 0.0,
                ceiling_height: h0,
                rooms: ground_rooms,
                walls: ground_walls,
                objects,
            },
            upper,
        ],
        stairs: vec![stair],
    }
}
