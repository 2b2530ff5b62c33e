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

/// HM3D ObjectNav goal labels as the Habitat datasets spell them.
const HM3D_LABELS: &[(&str, Category)] = &[
    ("chair", Category::Chair),
    ("bed", Category::Bed),
    ("plant", Category::Plant),
    ("toilet", Category::Toilet),
    ("tv_monitor", Category::TvMonitor),
    ("sofa", Category::Sofa),
];

/// The 21 MP3D ObjectNav goal labels (Habitat's `mpcat40` subset).
const MP3D_LABELS: &[(&str, Category)] = &[
    ("chair", Category::Chair),
    ("table", Category::Table),
    ("picture", Category::Picture),
    ("cabinet", Category::Cabinet),
    ("cushion", Category::Cushion),
    ("sofa", Category::Sofa),
    ("bed", Category::Bed),
    ("chest_of_drawers", Category::ChestOfDrawers),
    ("plant", Category::Plant),
    ("sink", Category::Sink),
    ("toilet", Category::Toilet),
    ("stool", Category::Stool),
    ("towel", Category::Towel),
    ("tv_monitor", Category::TvMonitor),
    ("shower", Category::Shower),
    ("bathtub", Category::Bathtub),
    ("counter", Category::Counter),
    ("fireplace", Category::Fireplace),
    ("gym_equipment", Category::GymEquipment),
    ("seating", Category::Seating),
    ("clothes", Category::Clothes),
];

/// The 16 ProcTHOR ObjectNav targets (procthor-rl `robothor_habitat2022`).
pub const PROCTHOR_TARGETS: [&str; 16] = [
    "AlarmClock",
    "Apple",
    "BaseballBat",
    "BasketBall",
    "Bed",
    "Bowl",
    "Chair",
    "GarbageCan",
    "HousePlant",
    "Laptop",
    "Mug",
    "Sofa",
    "SprayBottle",
    "Television",
    "Toilet",
    "Vase",
];

/// AI2-THOR `objectType` names mapped onto our categories. The 16 ObjectNav
/// targets map one-to-one and no other type maps onto a target's category, so
/// an imported house has exactly the goal instances ProcTHOR's own ObjectNav
/// would count. Types not listed here become [`Category::Other`].
const PROCTHOR_TYPES: &[(&str, Category)] = &[
    // the 16 targets
    ("AlarmClock", Category::AlarmClock),
    ("Apple", Category::Apple),
    ("BaseballBat", Category::BaseballBat),
    ("BasketBall", Category::Basketball),
    ("Bed", Category::Bed),
    ("Bowl", Category::Bowl),
    ("Chair", Category::Chair),
    ("GarbageCan", Category::GarbageCan),
    ("HousePlant", Category::Plant),
    ("Laptop", Category::Laptop),
    ("Mug", Category::Mug),
    ("Sofa", Category::Sofa),
    ("SprayBottle", Category::SprayBottle),
    ("Television", Category::TvMonitor),
    ("Toilet", Category::Toilet),
    ("Vase", Category::Vase),
    // furniture and fixtures with a close MP3D-style category
    ("ArmChair", Category::Seating),
    ("Ottoman", Category::Seating),
    ("Stool", Category::Stool),
    ("Footstool", Category::Stool),
    ("DiningTable", Category::DiningTable),
    ("CoffeeTable", Category::Table),
    ("SideTable", Category::Table),
    ("Desk", Category::Desk),
    ("Dresser", Category::ChestOfDrawers),
    ("TVStand", Category::Cabinet),
    ("Cabinet", Category::Cabinet),
    ("Safe", Category::Cabinet),
    ("Shelf", Category::Shelf),
    ("ShelvingUnit", Category::Shelf),
    ("CounterTop", Category::Counter),
    ("Sink", Category::Sink),
    ("SinkBasin", Category::Sink),
    ("Fridge", Category::Refrigerator),
    ("StoveBurner", Category::Stove),
    ("Bathtub", Category::Bathtub),
    ("BathtubBasin", Category::Bathtub),
    ("ShowerHead", Category::Shower),
    ("ShowerDoor", Category::Shower),
    ("ShowerGlass", Category::Shower),
    ("ShowerCurtain", Category::Shower),
    ("FloorLamp", Category::Lamp),
    ("DeskLamp", Category::Lamp),
    ("Painting", Category::Picture),
    ("Poster", Category::Picture),
    ("Towel", Category::Towel),
    ("HandTowel", Category::Towel),
    ("Pillow", Category::Cushion),
    ("Boots", Category::Clothes),
    ("Dumbbell", Category::GymEquipment),
];

/// Labels from Habitat-style datasets are compared case-insensitively with
/// spaces and hyphens read as underscores (`"TV monitor"` is `tv_monitor`).
fn label_matches(table_label: &str, label: &str) -> bool {
    let label = label.trim();
    table_label.len() == label.len()
        && table_label.bytes().zip(label.bytes()).all(|(t, l)| {
            let l = match l {
                b' ' | b'-' => b'_',
                other => other.to_ascii_lowercase(),
            };
            t == l
        })
}

impl Category {
    /// The category of an HM3D ObjectNav goal label; `None` for labels outside
    /// the six HM3D goals.
    pub fn from_hm3d(label: &str) -> Option<Category> {
        HM3D_LABELS
            .iter()
            .find(|(name, _)| label_matches(name, label))
            .map(|&(_, c)| c)
    }

    /// The category of an MP3D ObjectNav goal label (the 21 categories);
    /// `None` for other labels.
    pub fn from_mp3d(label: &str) -> Option<Category> {
        MP3D_LABELS
            .iter()
            .find(|(name, _)| label_matches(name, label))
            .map(|&(_, c)| c)
    }

    /// The category of an AI2-THOR/ProcTHOR `objectType`, compared
    /// case-insensitively. Every type has one: those without a close category
    /// (kitchenware, small props, appliances) become [`Category::Other`].
    pub fn from_procthor(object_type: &str) -> Category {
        let object_type = object_type.trim();
        PROCTHOR_TYPES
            .iter()
            .find(|(name, _)| name.eq_ignore_ascii_case(object_type))
            .map_or(Category::Other, |&(_, c)| c)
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

impl RoomType {
    /// The room type of a ProcTHOR `roomType` (ProcTHOR uses Kitchen,
    /// LivingRoom, Bedroom and Bathroom; a few other spellings are accepted).
    /// Unknown types become [`RoomType::Other`] rather than an error, because a
    /// room's type only colours it and guides placement.
    pub fn from_procthor(room_type: &str) -> RoomType {
        const TABLE: &[(&str, RoomType)] = &[
            ("LivingRoom", RoomType::LivingRoom),
            ("Kitchen", RoomType::Kitchen),
            ("DiningRoom", RoomType::DiningRoom),
            ("Bedroom", RoomType::Bedroom),
            ("Bathroom", RoomType::Bathroom),
            ("Hallway", RoomType::Hallway),
            ("Office", RoomType::Office),
            ("LaundryRoom", RoomType::Laundry),
            ("Laundry", RoomType::Laundry),
            ("Storage", RoomType::Storage),
            ("Closet", RoomType::Storage),
        ];
        let room_type = room_type.trim();
        TABLE
            .iter()
            .find(|(name, _)| name.eq_ignore_ascii_case(room_type))
            .map_or(RoomType::Other, |&(_, r)| r)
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
    #[test]
    fn procthor_targets_map_one_to_one_onto_distinct_categories() {
        let mapped: Vec<Category> = PROCTHOR_TARGETS.iter().map(|t| Category::from_procthor(t)).collect();
        assert!(mapped.iter().all(|&c| c != Category::Other), "{mapped:?}");
        let mut distinct = mapped.clone();
        distinct.sort();
        distinct.dedup();
        assert_eq!(distinct.len(), 16);
        // no non-target type lands on a target's category
        for (name, c) in PROCTHOR_TYPES {
            if !PROCTHOR_TARGETS.contains(name) {
                assert!(!mapped.contains(c), "{name} maps onto target category {c}");
            }
        }
        assert_eq!(Category::from_procthor("Television"), Category::TvMonitor);
        assert_eq!(Category::from_procthor("housePlant"), Category::Plant);
        assert_eq!(Category::from_procthor("Spatula"), Category::Other);
    }

    #[test]
    fn hm3d_and_mp3d_labels_map() {
        for c in HM3D_GOALS {
            assert_eq!(Category::from_hm3d(c.name()), Some(c));
        }
        assert_eq!(Category::from_hm3d("TV monitor"), Some(Category::TvMonitor));
        assert_eq!(Category::from_hm3d("table"), None);
        assert_eq!(MP3D_LABELS.len(), 21);
        for (label, c) in MP3D_LABELS {
            assert_eq!(Category::from_mp3d(label), Some(*c));
            assert_eq!(c.name(), *label);
        }
        assert_eq!(Category::from_mp3d("Chest of drawers"), Some(Category::ChestOfDrawers));
        assert_eq!(Category::from_mp3d("apple"), None);
    }

    #[test]
    fn procthor_room_types_map() {
        assert_eq!(RoomType::from_procthor("LivingRoom"), RoomType::LivingRoom);
        assert_eq!(RoomType::from_procthor("Kitchen"), RoomType::Kitchen);
        assert_eq!(RoomType::from_procthor("Bedroom"), RoomType::Bedroom);
        assert_eq!(RoomType::from_procthor("Bathroom"), RoomType::Bathroom);
        assert_eq!(RoomType::from_procthor("Garage"), RoomType::Other);
    }
}
