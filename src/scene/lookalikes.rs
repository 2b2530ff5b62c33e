//! The look-alike table: per goal category, the categories a detector may
//! mistake for it and the category's confidence threshold.
//!
//! It is data, not code (`datasets/lookalikes/lookalikes.json`, schema
//! `schemas/lookalikes.schema.json`), so a user can regenerate it with a
//! language model for their own detector (docs/lookalikes.md). Two readers
//! use it: the simulated detector draws its confusions from it (a look-alike
//! of the goal may be reported as the goal), and the agent names the
//! look-alikes in a confirmation question, so the model knows what to rule
//! out. Neither is ground truth: a robot would hold the same table.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::OnceLock;

use serde::Deserialize;

use super::Category;

/// The table shipped with pigeon, compiled in.
const BUILTIN: &str = include_str!("../../datasets/lookalikes/lookalikes.json");

/// The threshold's range: an apple-sized object's to a bed's.
pub const THRESHOLD_RANGE: (f32, f32) = (0.25, 0.65);

/// Look-alikes per category, at most.
pub const MAX_LOOKALIKES: usize = 5;

/// One category's row.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LookalikeEntry {
    /// Categories a detector may report when it sees this one, or report as
    /// this one when it sees them (most confusable first).
    pub lookalikes: Vec<Category>,
    /// The category's confidence threshold in [`THRESHOLD_RANGE`]: low for
    /// small objects a detector is rarely sure of, high for large ones.
    pub threshold: f32,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    format_version: u32,
    #[serde(default)]
    #[allow(dead_code)] // read by people, kept so the file may carry it
    description: Option<String>,
    categories: BTreeMap<String, LookalikeEntry>,
}

/// The whole table.
#[derive(Debug, Clone, PartialEq)]
pub struct Lookalikes {
    entries: BTreeMap<Category, LookalikeEntry>,
}

/// A table that cannot be used; names the source, the category and the field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("look-alike table {source_name}: {item}: {reason}")]
pub struct LookalikeError {
    pub source_name: String,
    /// `categories.<name>.<field>`, or the top-level field.
    pub item: String,
    pub reason: String,
}

impl Lookalikes {
    /// The table compiled into pigeon.
    pub fn builtin() -> &'static Lookalikes {
        static TABLE: OnceLock<Lookalikes> = OnceLock::new();
        TABLE.get_or_init(|| {
            Lookalikes::parse(BUILTIN, "datasets/lookalikes/lookalikes.json").expect("the shipped table is valid")
        })
    }

    /// Read a table from a file (a user's regenerated one).
    pub fn from_file(path: &Path) -> Result<Lookalikes, LookalikeError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| LookalikeError {
            source_name: name.clone(),
            item: "file".into(),
            reason: e.to_string(),
        })?;
        Lookalikes::parse(&text, &name)
    }

    /// Parse and check a table; `source_name` names it in errors.
    pub fn parse(text: &str, source_name: &str) -> Result<Lookalikes, LookalikeError> {
        let err = |item: String, reason: String| LookalikeError {
            source_name: source_name.to_string(),
            item,
            reason,
        };
        let mut de = serde_json::Deserializer::from_str(text);
        let file: File =
            serde_path_to_error::deserialize(&mut de).map_err(|e| err(e.path().to_string(), e.inner().to_string()))?;
        if file.format_version != 1 {
            return Err(err(
                "format_version".into(),
                format!("is {}, this build reads 1", file.format_version),
            ));
        }
        let mut entries = BTreeMap::new();
        for (name, entry) in file.categories {
            let item = |field: &str| format!("categories.{name}.{field}");
            let Some(category) = Category::from_name(&name) else {
                return Err(err(format!("categories.{name}"), "is not a known category".into()));
            };
            let (lo, hi) = THRESHOLD_RANGE;
            if !(entry.threshold.is_finite() && (lo..=hi).contains(&entry.threshold)) {
                return Err(err(
                    item("threshold"),
                    format!("{} is outside [{lo}, {hi}]", entry.threshold),
                ));
            }
            if entry.lookalikes.is_empty() || entry.lookalikes.len() > MAX_LOOKALIKES {
                return Err(err(
                    item("lookalikes"),
                    format!("must hold 1 to {MAX_LOOKALIKES} categories"),
                ));
            }
            for (k, l) in entry.lookalikes.iter().enumerate() {
                if *l == category {
                    return Err(err(
                        format!("{}[{k}]", item("lookalikes")),
                        "is the category itself".into(),
                    ));
                }
                if entry.lookalikes[..k].contains(l) {
                    return Err(err(
                        format!("{}[{k}]", item("lookalikes")),
                        format!("`{}` is listed twice", l.name()),
                    ));
                }
            }
            entries.insert(category, entry);
        }
        Ok(Lookalikes { entries })
    }

    /// The row of `goal`, if the table has one.
    pub fn entry(&self, goal: Category) -> Option<&LookalikeEntry> {
        self.entries.get(&goal)
    }

    /// What a detector may mistake for `goal` (empty when the table has no row).
    pub fn of(&self, goal: Category) -> &[Category] {
        self.entries.get(&goal).map_or(&[], |e| e.lookalikes.as_slice())
    }

    /// `goal`'s confidence threshold; the middle of the range when the table
    /// has no row.
    pub fn threshold(&self, goal: Category) -> f32 {
        let (lo, hi) = THRESHOLD_RANGE;
        self.entries.get(&goal).map_or((lo + hi) / 2.0, |e| e.threshold)
    }

    /// Every category with a row, in table order.
    pub fn categories(&self) -> impl Iterator<Item = Category> + '_ {
        self.entries.keys().copied()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lookalikes_builtin_covers_every_category_but_other() {
        let t = Lookalikes::builtin();
        for &c in Category::ALL {
            if c == Category::Other {
                assert!(t.entry(c).is_none());
                continue;
            }
            let e = t.entry(c).unwrap_or_else(|| panic!("no row for {}", c.name()));
            assert!((3..=MAX_LOOKALIKES).contains(&e.lookalikes.len()), "{}", c.name());
            assert!(!e.lookalikes.contains(&c));
        }
        assert_eq!(t.of(Category::Bed)[0], Category::Sofa);
        assert_eq!(t.threshold(Category::Bed), 0.65);
        assert_eq!(t.threshold(Category::Apple), 0.25);
    }

    #[test]
    fn lookalikes_errors_name_the_category_and_field() {
        let bad = r#"{"format_version": 1, "categories": {"bed": {"lookalikes": ["sofa"], "threshold": 0.9}}}"#;
        let e = Lookalikes::parse(bad, "t.json").unwrap_err();
        assert_eq!(e.item, "categories.bed.threshold");
        assert!(e.to_string().contains("t.json"), "{e}");
        let bad = r#"{"format_version": 1, "categories": {"bed": {"lookalikes": ["bed"], "threshold": 0.5}}}"#;
        assert_eq!(
            Lookalikes::parse(bad, "t").unwrap_err().item,
            "categories.bed.lookalikes[0]"
        );
        let bad = r#"{"format_version": 1, "categories": {"bedd": {"lookalikes": ["sofa"], "threshold": 0.5}}}"#;
        assert_eq!(Lookalikes::parse(bad, "t").unwrap_err().item, "categories.bedd");
        let bad = r#"{"format_version": 1, "categories": {"bed": {"lookalikes": ["sofaa"], "threshold": 0.5}}}"#;
        let e = Lookalikes::parse(bad, "t").unwrap_err();
        assert!(e.item.starts_with("categories.bed.lookalikes"), "{e}");
        let bad = r#"{"format_version": 1, "categories": {"bed": {"lookalikes": ["sofa"], "threshold": 0.5, "x": 1}}}"#;
        assert!(Lookalikes::parse(bad, "t").unwrap_err().reason.contains("x"));
    }
}
