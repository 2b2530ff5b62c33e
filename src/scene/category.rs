//! Our object categories and room types.
//!
//! One table, one place: every dataset's labels (HM3D, MP3D, ProcTHOR) are
//! mapped onto these names, and these names are what appear in episode files,
//! prompts, answers and reports (`snake_case`, e.g. `tv_monitor`).

use serde::{Deserialize, Serialize};

use super::model::ShapeKind;

macro_rules! categories {
    ($( $variant:ident => $name:literal, [$sx:expr, $sy:expr, $sz:expr], $shape:ident; )*) => {
        /// An object category. Serialised as its snake_case name.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
        #[serde(rename_all = "snake_case")]
        pub enum Category { $( $variant, )* }

        impl Category {
            /// Every category, in table order.
            pub const ALL: &'static [Category] = &[ $( Category::$variant, )* ];

            /// The snake_case name used in every file and message.
            pub fn name(self) -> &'static str {
                match self { $( Category::$variant => $name, )* }
            }

            /// A typical full size `[length, depth, height]` in metres, used by the
            /// procedural generator and when a source gives no size.
            pub fn typical_size(self) -> [f32; 3] {
                match self { $( Category::$variant => [$sx, $sy, $sz], )* }
            }

            /// The shape the renderer draws when an object names none.
            pub fn default_shape(self) -> ShapeKind {
                match self { $( Category::$variant => ShapeKind::$shape, )* }
            }
        }
    };
}

categories! {
    Chair => "chair", [0.5, 0.5, 0.9], Chair;
    Bed => "bed", [2.0, 1.6, 0.6], Bed;
    Plant => "plant", [0.45, 0.45, 1.0], Plant;
    Toilet => "toilet", [0.7, 0.4, 0.75], Toilet;
    TvMonitor => "tv_monitor", [1.1, 0.25, 1.0], Tv;
    Sofa => "sofa", [2.0, 0.9, 0.85], Sofa;
    Table => "table", [1.2, 0.8, 0.75], Table;
    DiningTable => "dining_table", [1.6, 0.9, 0.75], Table;
    Desk => "desk", [1.2, 0.6, 0.75], Table;
    Cabinet => "cabinet", [0.8, 0.45, 0.9], Cabinet;
    ChestOfDrawers => "chest_of_drawers", [1.0, 0.5, 0.9], Cabinet;
    Shelf => "shelf", [0.9, 0.35, 1.8], Shelf;
    Counter => "counter", [2.0, 0.6, 0.9], Counter;
    Sink => "sink", [0.6, 0.45, 0.85], Sink;
    Refrigerator => "refrigerator", [0.8, 0.7, 1.8], Refrigerator;
    Stove => "stove", [0.7, 0.6, 0.9], Cabinet;
    Bathtub => "bathtub", [1.7, 0.75, 0.55], Bathtub;
    Shower => "shower", [0.9, 0.9, 2.0], Box;
    Stool => "stool", [0.4, 0.4, 0.65], Stool;
    Lamp => "lamp", [0.35, 0.35, 1.6], Lamp;
    Fireplace => "fireplace", [1.4, 0.5, 1.1], Box;
    Picture => "picture", [0.8, 0.05, 0.6], Box;
    Towel => "towel", [0.5, 0.1, 0.7], Box;
    Cushion => "cushion", [0.45, 0.45, 0.15], Box;
    Clothes => "clothes", [0.5, 0.4, 0.3], Box;
    GymEquipment => "gym_equipment", [1.6, 0.7, 1.3], Box;
    Seating => "seating", [0.7, 0.7, 0.9], Chair;
    GarbageCan => "garbage_can", [0.35, 0.35, 0.5], Box;
    Laptop => "laptop", [0.35, 0.25, 0.03], Box;
    Vase => "vase", [0.2, 0.2, 0.35], Box;
    AlarmClock => "alarm_clock", [0.16, 0.09, 0.2], Box;
    Apple => "apple", [0.09, 0.09, 0.09], Ball;
    BaseballBat => "baseball_bat", [0.85, 0.08, 0.08], Box;
    Basketball => "basketball", [0.24, 0.24, 0.24], Ball;
    Bowl => "bowl", [0.2, 0.2, 0.08], Box;
    Mug => "mug", [0.1, 0.1, 0.1], Box;
    SprayBottle => "spray_bottle", [0.08, 0.08, 0.25], Box;
    Other => "other", [0.4, 0.4, 0.4], Box;
}

/// The six HM3D ObjectNav goal categories; every procedural house holds them.
pub const HM3D_GOALS: [Category; 6] = [
    Category::Chair,
    Category::Bed,
    Category::Plant,
    Category::Toilet,
    Category::TvMonitor,
    Category::Sofa,
];

impl Category {
    /// Parse a category by its snake_case name.
    pub fn from_name(name: &str) -> Option<Category> {
        Category::ALL.iter().copied().find(|c| c.name() == name)
    }
}

impl std::fmt::Display for Category {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Category {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Category::from_name(s).ok_or_else(|| {
            let names: Vec<_> = Category::ALL.iter().map(|c| c.name()).collect();
            format!("unknown category '{s}' (known: {})", names.join(", "))
        })
    }
}

/// The type of a room, which drives object placement and floor colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RoomType {
    LivingRoom,
    Kitchen,
    DiningRoom,
    Bedroom,
    Bathroom,
    Hallway,
    Office,
    Laundry,
    Storage,
    Other,
}

impl RoomType {
    /// Every room type, in table order.
    pub const ALL: &'static [RoomType] = &[
        RoomType::LivingRoom,
        RoomType::Kitchen,
        RoomType::DiningRoom,
        RoomType::Bedroom,
        RoomType::Bathroom,
        RoomType::Hallway,
        RoomType::Office,
        RoomType::Laundry,
        RoomType::Storage,
        RoomType::Other,
    ];

    /// The snake_case name used in every file and message.
    pub fn name(self) -> &'static str {
        match self {
            RoomType::LivingRoom => "living_room",
            RoomType::Kitchen => "kitchen",
            RoomType::DiningRoom => "dining_room",
            RoomType::Bedroom => "bedroom",
            RoomType::Bathroom => "bathroom",
            RoomType::Hallway => "hallway",
            RoomType::Office => "office",
            RoomType::Laundry => "laundry",
            RoomType::Storage => "storage",
            RoomType::Other => "other",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_through_serde() {
        for &c in Category::ALL {
            let json = serde_json::to_string(&c).unwrap();
            assert_eq!(json, format!("\"{}\"", c.name()));
            assert_eq!(Category::from_name(c.name()), Some(c));
        }
        for &r in RoomType::ALL {
            let json = serde_json::to_string(&r).unwrap();
            assert_eq!(json, format!("\"{}\"", r.name()));
        }
    }
}
