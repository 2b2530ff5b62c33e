//! Procedural houses: the embedded default scene source.
//!
//! `generate(seed, cfg)` is deterministic for a seed (ChaCha8). It draws a
//! room program ([`program`]), lays the floors out ([`layout`]), puts stairs
//! in the hallway ([`stairs`]), walls, doors and windows ([`walls`],
//! [`doors`]), then furnishes every room ([`furnish`]). A draw that cannot
//! be completed (a program that does not fit, a room whose required pieces
//! do not fit, a house missing an HM3D goal category, a structural problem)
//! is discarded and drawn again from the next ChaCha stream of the same seed,
//! so the result still depends on the seed alone. See `docs/scenes.md`.

pub mod build;
pub mod config;
pub mod doors;
pub mod furnish;
pub mod layout;
pub mod program;
pub mod rect;
pub mod stairs;
pub mod walls;

pub use config::{ConfigError, CountRange, ProceduralConfig, SpanRange};

use crate::scene::model::Scene;

/// Written into `SceneSource::Procedural::generator_version`; bump it when
/// the same seed starts producing a different house.
pub const GENERATOR_VERSION: &str = "pigeon-procedural/1";

/// Draws tried with the user's config before giving up on it.
const ATTEMPTS: u64 = 200;

/// Why no house could be generated for a config.
#[derive(Debug, Clone, thiserror::Error)]
pub enum GenerateError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(
        "no house fits the procedural config for seed {seed} after {attempts} draws (try a wider floor_area or fewer rooms)"
    )]
    NoFit { seed: u64, attempts: u64 },
}

/// Generate the house for `seed`, checking `cfg` first; errors when the
/// config is invalid or no house fits it.
pub fn try_generate(seed: u64, cfg: &ProceduralConfig) -> Result<Scene, GenerateError> {
    cfg.check()?;
    (0..ATTEMPTS)
        .find_map(|attempt| build::attempt(seed, attempt, cfg))
        .ok_or(GenerateError::NoFit {
            seed,
            attempts: ATTEMPTS,
        })
}

/// Generate the house for `seed`. Never fails: if `cfg` is invalid or
/// nothing fits it, the default config is used instead (with a warning).
pub fn generate(seed: u64, cfg: &ProceduralConfig) -> Scene {
    match try_generate(seed, cfg) {
        Ok(scene) => scene,
        Err(err) => {
            tracing::warn!("{err}; generating seed {seed} with the default config");
            let default = ProceduralConfig::default();
            (0..)
                .find_map(|attempt| build::attempt(seed, attempt, &default))
                .expect("an unbounded search over draws always ends with a house")
        }
    }
}
