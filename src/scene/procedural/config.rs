//! What a user may tune about procedural houses (TOML: `--config FILE.toml`).

use serde::Deserialize;

/// An inclusive range of counts, written `{ min = 3, max = 8 }` in TOML.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CountRange {
    pub min: u32,
    pub max: u32,
}

/// An inclusive range of lengths or areas, written `{ min = 40.0, max = 250.0 }`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpanRange {
    pub min: f32,
    pub max: f32,
}

/// Knobs of the generator. Every field has a default, so an empty TOML file
/// (or `ProceduralConfig::default()`) gives the standard mix of houses.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ProceduralConfig {
    /// Number of floors, 1..=3; `None` draws it (mostly one or two).
    pub floors: Option<u32>,
    /// Rooms in the whole house (hallways count), within 3..=12. Houses with
    /// more floors need more rooms: at least 3 per floor.
    pub rooms: CountRange,
    /// Area of one floor's footprint, m^2, within 40..=250.
    pub floor_area: SpanRange,
    /// Wall thickness, metres, within 0.08..=0.3.
    pub wall_thickness: SpanRange,
    /// Floor-to-ceiling height (= wall height), metres, within 2.4..=3.2.
    pub ceiling_height: SpanRange,
    /// 0..=1: how many optional pieces of furniture (shelves, lamps, extra
    /// plants) a room gets on top of the ones its type requires.
    pub clutter: f32,
}

impl Default for ProceduralConfig {
    fn default() -> Self {
        ProceduralConfig {
            floors: None,
            rooms: CountRange { min: 3, max: 12 },
            floor_area: SpanRange { min: 40.0, max: 250.0 },
            wall_thickness: SpanRange { min: 0.10, max: 0.15 },
            ceiling_height: SpanRange { min: 2.6, max: 2.8 },
            clutter: 0.5,
        }
    }
}

/// A config value outside what the generator can build.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("procedural config: field `{field}`: {message}")]
pub struct ConfigError {
    pub field: &'static str,
    pub message: String,
}

impl ProceduralConfig {
    /// Parse a TOML config and check it.
    pub fn from_toml(text: &str) -> Result<ProceduralConfig, ConfigError> {
        let cfg: ProceduralConfig = toml::from_str(text).map_err(|e| ConfigError {
            field: "(toml)",
            message: e.to_string(),
        })?;
        cfg.check()?;
        Ok(cfg)
    }

    /// Whether every value is within what the generator supports.
    pub fn check(&self) -> Result<(), ConfigError> {
        let err = |field, message: String| Err(ConfigError { field, message });
        if let Some(f) = self.floors
            && !(1..=3).contains(&f)
        {
            return err("floors", format!("{f} is not within 1..=3"));
        }
        let r = self.rooms;
        if r.min > r.max || r.min < 3 || r.max > 12 {
            return err("rooms", format!("{}..={} is not a range within 3..=12", r.min, r.max));
        }
        if let Some(f) = self.floors
            && r.max < 3 * f
        {
            return err(
                "rooms",
                format!("{f} floors need at least {} rooms, max is {}", 3 * f, r.max),
            );
        }
        let spans = [
            ("floor_area", self.floor_area, 40.0, 250.0),
            ("wall_thickness", self.wall_thickness, 0.08, 0.3),
            ("ceiling_height", self.ceiling_height, 2.4, 3.2),
        ];
        for (field, s, lo, hi) in spans {
            if !(s.min <= s.max && s.min >= lo && s.max <= hi) {
                return err(
                    field,
                    format!("{}..={} is not a range within {lo}..={hi}", s.min, s.max),
                );
            }
        }
        if !(0.0..=1.0).contains(&self.clutter) {
            return err("clutter", format!("{} is not within 0..=1", self.clutter));
        }
        Ok(())
    }
}
