//! How responses are scored: the `[reward]` table of a pigeon TOML config.

use serde::{Deserialize, Serialize};

/// Reward settings shared by `pigeon serve` and `pigeon score`.
///
/// The defaults are EasyR1's conventions (format weight 0.1) and the tags of
/// docs/rewards.md; `selection_mode` switches between the paper's reward ablations.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct RewardConfig {
    /// Weight w of the format score: overall = (1 - w) * accuracy + w * format.
    pub format_weight: f64,
    /// Name of the reasoning tag (`think` means `<think>...</think>`).
    pub think_tag: String,
    /// Name of the answer tag (`answer` means `<answer>...</answer>`).
    pub answer_tag: String,
    /// How marker selections (frontier_select, stair_select) are rewarded.
    pub selection_mode: SelectionMode,
}

/// Reward of a marker selection (the paper's ablation of reward types).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SelectionMode {
    /// (d_max - d_j) / (d_max - d_min): closer candidates earn more.
    #[default]
    Soft,
    /// 1 for a candidate at the minimum distance, else 0.
    Binary,
    /// A reproducible pseudo-random number in [0, 1) per (response, answer):
    /// the "random reward" baseline, a signal that carries no information.
    Random,
}

/// A `[reward]` setting that cannot be used, naming the key.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("reward config `{key}`: {message}")]
pub struct ConfigError {
    /// The key under `[reward]` at fault (or `reward` for the table itself).
    pub key: String,
    /// What is wrong with it.
    pub message: String,
}

/// EasyR1's format weight, the default.
pub const DEFAULT_FORMAT_WEIGHT: f64 = 0.1;

impl Default for RewardConfig {
    fn default() -> Self {
        RewardConfig {
            format_weight: DEFAULT_FORMAT_WEIGHT,
            think_tag: "think".to_string(),
            answer_tag: "answer".to_string(),
            selection_mode: SelectionMode::Soft,
        }
    }
}

impl RewardConfig {
    /// Check what serde cannot: the weight is a fraction, the tag names are
    /// plain names (letters, digits, `_ . : -`) and differ from each other.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let w = self.format_weight;
        if !(w.is_finite() && (0.0..=1.0).contains(&w)) {
            return Err(ConfigError {
                key: "format_weight".into(),
                message: format!("must be between 0 and 1 (got {w})"),
            });
        }
        for (key, tag) in [("think_tag", &self.think_tag), ("answer_tag", &self.answer_tag)] {
            if tag.is_empty() || !tag.bytes().all(is_tag_name_byte) {
                return Err(ConfigError {
                    key: key.into(),
                    message: format!(
                        "`{tag}` is not a tag name (letters, digits, `_`, `.`, `:`, `-`; without `<` `>`)"
                    ),
                });
            }
        }
        if self.think_tag.eq_ignore_ascii_case(&self.answer_tag) {
            return Err(ConfigError {
                key: "answer_tag".into(),
                message: "must differ from think_tag".into(),
            });
        }
        Ok(())
    }

    /// Read the `[reward]` table of a whole pigeon config file (other tables
    /// belong to other commands and are left alone); a missing table gives the
    /// defaults. The result is validated.
    pub fn from_toml_str(text: &str) -> Result<RewardConfig, ConfigError> {
        let table: toml::Table = toml::from_str(text).map_err(|e| ConfigError {
            key: "reward".into(),
            message: format!("the file is not valid TOML: {e}"),
        })?;
        let cfg = match table.get("reward") {
            None => RewardConfig::default(),
            Some(value) => value.clone().try_into().map_err(|e: toml::de::Error| ConfigError {
                key: "reward".into(),
                message: e.message().to_string(),
            })?,
        };
        cfg.validate()?;
        Ok(cfg)
    }
}

/// Bytes a tag name may contain (also what the response scanner reads as a name).
pub(crate) fn is_tag_name_byte(b: u8) -> bool {
    b.is_ascii_alphanumeric() || matches!(b, b'_' | b'.' | b':' | b'-')
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_the_reward_table_only() {
        let cfg = RewardConfig::from_toml_str(
            "[server]\naddr = \"0.0.0.0:1\"\n[reward]\nformat_weight = 0.5\nselection_mode = \"binary\"\n",
        )
        .unwrap();
        assert_eq!(cfg.format_weight, 0.5);
        assert_eq!(cfg.selection_mode, SelectionMode::Binary);
        assert_eq!(cfg.think_tag, "think");
    }

    #[test]
    fn unknown_key_is_refused() {
        let e = RewardConfig::from_toml_str("[reward]\nformat_wieght = 0.5\n").unwrap_err();
        assert!(e.message.contains("format_wieght"), "{e}");
    }

    #[test]
    fn bad_values_name_their_key() {
        let cfg = RewardConfig {
            format_weight: 1.5,
            ..RewardConfig::default()
        };
        assert_eq!(cfg.validate().unwrap_err().key, "format_weight");
        let cfg = RewardConfig {
            answer_tag: "<answer>".into(),
            ..RewardConfig::default()
        };
        assert_eq!(cfg.validate().unwrap_err().key, "answer_tag");
    }
}
