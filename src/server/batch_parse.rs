//! The fast path for `POST /v1/rewards` bodies: responses that contain
//! escapes (nearly all: every newline is one) are unescaped into one shared
//! arena instead of one heap string each, which saves a malloc and a free per
//! item on 2,560-item batches. Responses without escapes are borrowed from the
//! body. Any body this parser refuses is parsed again by the derived
//! `BatchRequest` to produce the error naming the item and field.

use std::fmt;
use std::ops::Range;

use serde::de::{self, DeserializeSeed, Deserializer, IgnoredAny, MapAccess, SeqAccess, Visitor};

use super::ground_truth::GroundTruth;

/// A response's text: borrowed from the body, or a range of the arena.
#[derive(Debug, Clone)]
pub enum Text<'a> {
    Body(&'a str),
    Arena(Range<usize>),
}

/// One parsed item.
#[derive(Debug)]
pub struct ArenaItem<'a> {
    pub response: Text<'a>,
    pub ground_truth: GroundTruth<'a>,
}

/// A parsed batch body; responses resolve against `arena`.
#[derive(Debug, Default)]
pub struct ArenaBatch<'a> {
    pub items: Vec<ArenaItem<'a>>,
    pub config: Option<serde_json::Value>,
    pub arena: String,
}

/// Arenas up to this capacity are kept for the thread's next batch.
const KEEP_ARENA_BYTES: usize = 16 << 20;

thread_local! {
    /// The last batch's arena, reused: a fresh 3.6 MB buffer per request
    /// costs a page fault per 4 KiB page (its pages are zeroed by the kernel
    /// on first touch) and an munmap when freed.
    static SPARE_ARENA: std::cell::RefCell<String> = const { std::cell::RefCell::new(String::new()) };
}

/// An empty arena with room for `len` bytes, the thread's spare if it has one.
fn take_arena(len: usize) -> String {
    let mut arena = SPARE_ARENA.with_borrow_mut(std::mem::take);
    arena.clear();
    arena.reserve(len);
    arena
}

impl Drop for ArenaBatch<'_> {
    fn drop(&mut self) {
        let arena = std::mem::take(&mut self.arena);
        if arena.capacity() > 0 && arena.capacity() <= KEEP_ARENA_BYTES {
            SPARE_ARENA.with_borrow_mut(|spare| {
                if arena.capacity() > spare.capacity() {
                    *spare = arena;
                }
            });
        }
    }
}

impl<'a> ArenaBatch<'a> {
    /// The text of a response.
    pub fn text(&'a self, text: &'a Text<'a>) -> &'a str {
        match text {
            Text::Body(s) => s,
            Text::Arena(range) => self.arena.get(range.clone()).unwrap_or(""),
        }
    }
}

/// Parse a batch body, or `None` when it is not a well-formed batch (the
/// caller then reports the error with the derived parser).
pub fn parse_batch(bytes: &[u8]) -> Option<ArenaBatch<'_>> {
    let mut de = serde_json::Deserializer::from_slice(bytes);
    let mut batch = ArenaBatch { items: Vec::new(), config: None, arena: take_arena(bytes.len()) };
    BatchSeed { out: &mut batch }.deserialize(&mut de).ok()?;
    de.end().ok()?;
    Some(batch)
}

struct BatchSeed<'o, 'a> {
    out: &'o mut ArenaBatch<'a>,
}

impl<'de: 'a, 'a> DeserializeSeed<'de> for BatchSeed<'_, 'a> {
    type Value = ();
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        d.deserialize_map(self)
    }
}

impl<'de: 'a, 'a> Visitor<'de> for BatchSeed<'_, 'a> {
    type Value = ();
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a batch object")
    }
    fn visit_map<M: MapAccess<'de>>(self, mut map: M) -> Result<(), M::Error> {
        let (mut items, mut config) = (false, false);
        while let Some(key) = map.next_key::<std::borrow::Cow<'de, str>>()? {
            match key.as_ref() {
                "items" if !items => {
                    items = true;
                    map.next_value_seed(ItemsSeed { out: &mut *self.out })?;
                }
                "config" if !config => {
                    config = true;
                    self.out.config = map.next_value()?;
                }
                "items" | "config" => return Err(de::Error::custom("duplicate field")),
                _ => {
                    map.next_value::<IgnoredAny>()?;
                }
            }
        }
        if !items {
            return Err(de::Error::missing_field("items"));
        }
        Ok(())
    }
}

struct ItemsSeed<'o, 'a> {
    out: &'o mut ArenaBatch<'a>,
}

impl<'de: 'a, 'a> DeserializeSeed<'de> for ItemsSeed<'_, 'a> {
    type Value = ();
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        d.deserialize_seq(self)
    }
}

impl<'de: 'a, 'a> Visitor<'de> for ItemsSeed<'_, 'a> {
    type Value = ();
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a list of items")
    }
    fn visit_seq<S: SeqAccess<'de>>(self, mut seq: S) -> Result<(), S::Error> {
        if let Some(n) = seq.size_hint() {
            self.out.items.reserve(n);
        }
        while let Some(item) = seq.next_element_seed(ItemSeed { arena: &mut self.out.arena })? {
            self.out.items.push(item);
        }
        Ok(())
    }
}

struct ItemSeed<'o> {
    arena: &'o mut String,
}

impl<'de> DeserializeSeed<'de> for ItemSeed<'_> {
    type Value = ArenaItem<'de>;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<ArenaItem<'de>, D::Error> {
        d.deserialize_map(self)
    }
}

impl<'de> Visitor<'de> for ItemSeed<'_> {
    type Value = ArenaItem<'de>;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("an item object")
    }
    fn visit_map<M: MapAccess<'de>>(self, mut map: M) -> Result<ArenaItem<'de>, M::Error> {
        let mut response = None;
        let mut ground_truth = None;
        while let Some(key) = map.next_key::<std::borrow::Cow<'de, str>>()? {
            match key.as_ref() {
                "response" if response.is_none() => {
                    response = Some(map.next_value_seed(TextSeed { arena: &mut *self.arena })?);
                }
                "ground_truth" if ground_truth.is_none() => ground_truth = Some(map.next_value::<GroundTruth<'de>>()?),
                "response" | "ground_truth" => return Err(de::Error::custom("duplicate field")),
                _ => {
                    map.next_value::<IgnoredAny>()?;
                }
            }
        }
        match (response, ground_truth) {
            (Some(response), Some(ground_truth)) => Ok(ArenaItem { response, ground_truth }),
            (None, _) => Err(de::Error::missing_field("response")),
            (_, None) => Err(de::Error::missing_field("ground_truth")),
        }
    }
}

struct TextSeed<'o> {
    arena: &'o mut String,
}

impl<'de> DeserializeSeed<'de> for TextSeed<'_> {
    type Value = Text<'de>;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Text<'de>, D::Error> {
        d.deserialize_str(self)
    }
}

impl<'de> Visitor<'de> for TextSeed<'_> {
    type Value = Text<'de>;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a string")
    }
    fn visit_borrowed_str<E: de::Error>(self, v: &'de str) -> Result<Text<'de>, E> {
        Ok(Text::Body(v))
    }
    fn visit_str<E: de::Error>(self, v: &str) -> Result<Text<'de>, E> {
        let start = self.arena.len();
        self.arena.push_str(v);
        Ok(Text::Arena(start..self.arena.len()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn borrowed_and_arena_texts_resolve() {
        let body = br#"{"x": [1], "items": [{"response": "plain", "ground_truth": "g", "response_length": 3},
                         {"ground_truth": {"v": 1}, "response": "a\nb\u00e9"}], "config": {"format_weight": 0.2}}"#;
        let batch = parse_batch(body).unwrap();
        assert_eq!(batch.items.len(), 2);
        assert!(matches!(batch.items[0].response, Text::Body("plain")));
        assert_eq!(batch.text(&batch.items[1].response), "a\nbé");
        assert!(matches!(batch.items[1].ground_truth, GroundTruth::Document(_)));
        assert_eq!(batch.config.as_ref().unwrap()["format_weight"], 0.2);
    }

    #[test]
    fn refuses_what_the_derived_parser_refuses() {
        for body in [
            &br#"{}"#[..],
            br#"{"items": [{"response": "r"}]}"#,
            br#"{"items": [{"response": 3, "ground_truth": "g"}]}"#,
            br#"{"items": [], "items": []}"#,
            br#"{"items": [{"response": "a", "response": "b", "ground_truth": "g"}]}"#,
            br#"{"items": []} x"#,
            br#"[]"#,
        ] {
            assert!(parse_batch(body).is_none(), "{}", String::from_utf8_lossy(body));
        }
    }
}
