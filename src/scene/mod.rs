//! Scenes: the houses the agent lives in (docs/scenes.md).
//!
//! `model` holds the types every other module reads; `category` the one table
//! of object categories and room types. Sources (procedural generator,
//! ProcTHOR importer, native JSON) each live in their own file and produce a
//! [`Scene`]; `validate` checks any of them structurally.

pub mod category;
pub mod error;
pub mod geometry;
pub mod lookalikes;
pub mod model;
pub mod native;
pub mod procedural;
pub mod procthor;
pub mod stats;
pub mod validate;

pub use category::{Category, HM3D_GOALS, RoomType};
pub use error::{Issue, SceneError, ValidationError};
pub use lookalikes::Lookalikes;
pub use model::{
    Floor, Object, Opening, OpeningKind, Room, SCENE_FORMAT_VERSION, Scene, SceneSource, ShapeKind, Stair, Wall,
};
pub use validate::validate;
