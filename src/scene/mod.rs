//! Scenes: the houses the agent lives in (SPEC §3).
//!
//! `model` holds the types every other module reads; `category` the one table
//! of object categories and room types. Sources (procedural generator,
//! ProcTHOR importer, native JSON) each live in their own file and produce a
//! [`Scene`].

pub mod category;
pub mod model;
pub mod procthor;

pub use category::{Category, RoomType, HM3D_GOALS};
pub use model::{
    Floor, Object, Opening, OpeningKind, Room, Scene, SceneSource, ShapeKind, Stair, Wall,
    SCENE_FORMAT_VERSION,
};
