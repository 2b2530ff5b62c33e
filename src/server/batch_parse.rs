//! Parsing `POST /v1/rewards` and `POST /v1/reward` bodies: one grammar.
//! The scanner of `batch_scan` reads the common shape of a batch first,
//! leaving escaped strings undecoded (see `json_string`); when it gives up,
//! serde_json parses the body here with hand-written seeds, each response
//! borrowed from the body as serde_json checked it ([`ModelText`]) and
//! decoded only when it is scored, like the scanner's. A body they refuse is
//! read again by the same seeds under `serde_path_to_error` for the error
//! naming the item and field, so the serde path and the error parser cannot
//! disagree; the single route reads its body with the batch's item seed.
//! Objects only: serde's struct-as-array form is refused everywhere.
//!
//! A response whose escapes hold a lone surrogate is scored (the surrogate
//! read as U+FFFD): the scanner refuses it, and the serde path reads
//! responses with serde_json's checks but not its strict string decoder.
//! Ground truths stay strict on both paths.

use std::fmt;

use serde::de::{self, DeserializeSeed, Deserializer, IgnoredAny, MapAccess, SeqAccess, Visitor};

use super::batch_scan::scan_batch;
use super::body::parse_seed;
use super::error::ApiError;
use super::json_string::{JsonStr, ModelText};
use super::raw_answer::RawAnswer;

/// One parsed item.
#[derive(Debug)]
pub struct ParsedItem<'a> {
    /// The response, borrowed from the body with its escapes (if any) not yet decoded.
    pub response: JsonStr<'a>,
    pub ground_truth: RawAnswer<'a>,
}

/// A parsed batch body; every text is borrowed from the body.
#[derive(Debug, Default)]
pub struct ParsedBatch<'a> {
    pub items: Vec<ParsedItem<'a>>,
    pub config: Option<serde_json::Value>,
}

/// Parse a batch body: the scanner first, then the serde path, which
/// decides, and names the item and field of its error.
pub fn parse_batch(bytes: &[u8]) -> Result<ParsedBatch<'_>, ApiError> {
    let mut batch = ParsedBatch::default();
    if scan_batch(bytes, &mut batch).is_some() {
        return Ok(batch);
    }
    // The scanner was not sure: serde decides, from scratch.
    parse_with_serde(bytes)
}

/// A `POST /v1/reward` body: one item, read by the same item grammar as a
/// batch's, plus an optional `config`; returned as a batch of one.
pub fn parse_single(bytes: &[u8]) -> Result<ParsedBatch<'_>, ApiError> {
    parse_seed(bytes, || SingleSeed, &[])
}

/// The serde path alone. It is also the error parser: the same seeds run
/// again under `serde_path_to_error`, so what it accepts and what has no
/// error are one grammar with one depth budget.
fn parse_with_serde(bytes: &[u8]) -> Result<ParsedBatch<'_>, ApiError> {
    parse_seed(bytes, || BatchSeed, &["items"])
}

/// A whole batch.
#[derive(Clone, Copy)]
struct BatchSeed;

impl<'de> DeserializeSeed<'de> for BatchSeed {
    type Value = ParsedBatch<'de>;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<ParsedBatch<'de>, D::Error> {
        d.deserialize_map(self)
    }
}

impl<'de> Visitor<'de> for BatchSeed {
    type Value = ParsedBatch<'de>;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a batch object {items, config?}")
    }
    fn visit_map<M: MapAccess<'de>>(self, mut map: M) -> Result<ParsedBatch<'de>, M::Error> {
        let mut out = ParsedBatch::default();
        let (mut items, mut config) = (false, false);
        while let Some(key) = map.next_key::<std::borrow::Cow<'de, str>>()? {
            match key.as_ref() {
                "items" if !items => {
                    items = true;
                    map.next_value_seed(ItemsSeed { out: &mut out })?;
                }
                "config" if !config => {
                    config = true;
                    out.config = map.next_value()?;
                }
                "items" => return Err(de::Error::duplicate_field("items")),
                "config" => return Err(de::Error::duplicate_field("config")),
                _ => {
                    map.next_value::<IgnoredAny>()?;
                }
            }
        }
        if !items {
            return Err(de::Error::missing_field("items"));
        }
        Ok(out)
    }
}

/// A single request: one item and its config.
#[derive(Clone, Copy)]
struct SingleSeed;

impl<'de> DeserializeSeed<'de> for SingleSeed {
    type Value = ParsedBatch<'de>;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<ParsedBatch<'de>, D::Error> {
        let mut out = ParsedBatch::default();
        let item = ItemSeed {
            config: Some(&mut out.config),
        }
        .deserialize(d)?;
        out.items.push(item);
        Ok(out)
    }
}

struct ItemsSeed<'o, 'a> {
    out: &'o mut ParsedBatch<'a>,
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
        while let Some(item) = seq.next_element_seed(ItemSeed { config: None })? {
            self.out.items.push(item);
        }
        Ok(())
    }
}

/// One item object. With `config` (a single request), its `config` key is
/// read there; in a batch it is one more ignored key.
struct ItemSeed<'o> {
    config: Option<&'o mut Option<serde_json::Value>>,
}

impl<'de> DeserializeSeed<'de> for ItemSeed<'_> {
    type Value = ParsedItem<'de>;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<ParsedItem<'de>, D::Error> {
        d.deserialize_map(self)
    }
}

impl<'de> Visitor<'de> for ItemSeed<'_> {
    type Value = ParsedItem<'de>;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        match self.config {
            Some(_) => f.write_str("a request object {response, ground_truth, config?}"),
            None => f.write_str("an item object {response, ground_truth}"),
        }
    }
    fn visit_map<M: MapAccess<'de>>(mut self, mut map: M) -> Result<ParsedItem<'de>, M::Error> {
        let mut response = None;
        let mut ground_truth = None;
        let mut config_seen = false;
        while let Some(key) = map.next_key::<std::borrow::Cow<'de, str>>()? {
            match (key.as_ref(), &mut self.config) {
                ("response", _) if response.is_none() => {
                    response = Some(map.next_value::<ModelText<'de>>()?.0);
                }
                ("ground_truth", _) if ground_truth.is_none() => {
                    ground_truth = Some(map.next_value::<RawAnswer<'de>>()?);
                }
                ("config", Some(config)) if !config_seen => {
                    config_seen = true;
                    **config = map.next_value()?;
                }
                ("response", _) => return Err(de::Error::duplicate_field("response")),
                ("ground_truth", _) => return Err(de::Error::duplicate_field("ground_truth")),
                ("config", Some(_)) => return Err(de::Error::duplicate_field("config")),
                _ => {
                    map.next_value::<IgnoredAny>()?;
                }
            }
        }
        match (response, ground_truth) {
            (Some(response), Some(ground_truth)) => Ok(ParsedItem { response, ground_truth }),
            (None, _) => Err(de::Error::missing_field("response")),
            (_, None) => Err(de::Error::missing_field("ground_truth")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::server::batch_scan::{could_start_item, scan_halves};

    #[test]
    fn texts_are_borrowed_from_the_body() {
        let body = br#"{"x": [1], "items": [{"response": "plain", "ground_truth": "g", "response_length": 3},
                         {"ground_truth": {"v": 1}, "response": "a\nb\u00e9"}], "config": {"format_weight": 0.2}}"#;
        let batch = parse_batch(body).unwrap();
        assert_eq!(batch.items.len(), 2);
        assert!(matches!(batch.items[0].response, JsonStr::Plain("plain")));
        assert_eq!(batch.items[1].response.decoded(), "a\nbé");
        assert!(matches!(batch.items[1].ground_truth, RawAnswer::Document(_)));
        assert_eq!(batch.config.as_ref().unwrap()["format_weight"], 0.2);
    }

    #[test]
    fn a_lone_surrogate_in_a_response_is_read_as_the_replacement_character() {
        let body = br#"{"items": [{"response": "a \ud800 b", "ground_truth": "g"}, {"response": "\udc80<answer>1</answer>", "ground_truth": "g"}]}"#;
        let batch = parse_batch(body).unwrap();
        assert_eq!(batch.items[0].response.decoded(), "a \u{FFFD} b");
        assert_eq!(batch.items[1].response.decoded(), "\u{FFFD}<answer>1</answer>");
        let single = parse_single(br#"{"response": "\ud83d<answer>2</answer>", "ground_truth": "g"}"#).unwrap();
        assert_eq!(single.items[0].response.decoded(), "\u{FFFD}<answer>2</answer>");
        // Ground truths stay strict, in a string and in an object.
        for body in [
            &br#"{"items": [{"response": "r", "ground_truth": "{\"v\": 1, \"goal\": \"\ud800\"}"}]}"#[..],
            br#"{"items": [{"response": "r", "ground_truth": {"v": 1, "goal": "\ud800"}}]}"#,
            br#"{"items": [{"response": "\ud800", "ground_truth": "\udc00"}]}"#,
        ] {
            let err = parse_batch(body).unwrap_err();
            assert_eq!(err.code, crate::server::ErrorCode::InvalidJson, "{err:?}");
        }
        // The rest of the string grammar is serde_json's, as before.
        for body in [
            &b"{\"items\": [{\"response\": \"raw\ttab\", \"ground_truth\": \"g\"}]}"[..],
            br#"{"items": [{"response": "bad \x", "ground_truth": "g"}]}"#,
            b"{\"items\": [{\"response\": \"bad \xff\", \"ground_truth\": \"g\"}]}",
        ] {
            let err = parse_batch(body).unwrap_err();
            assert_eq!(err.code, crate::server::ErrorCode::InvalidJson, "{err:?}");
        }
        let err = parse_batch(br#"{"items": [{"response": 3, "ground_truth": "g"}]}"#).unwrap_err();
        assert_eq!(
            (err.code, err.item, err.field.as_deref()),
            (crate::server::ErrorCode::InvalidField, Some(0), Some("response"))
        );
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
            assert!(parse_batch(body).is_err(), "{}", String::from_utf8_lossy(body));
        }
    }

    /// The items of a batch as plain values, to compare the two paths.
    fn flat(batch: &ParsedBatch<'_>) -> Vec<(String, RawAnswer<'static>)> {
        let owned = |g: &RawAnswer<'_>| match g {
            RawAnswer::Text(t) => RawAnswer::Text(std::borrow::Cow::Owned(t.to_string())),
            RawAnswer::Escaped(t) => RawAnswer::Text(std::borrow::Cow::Owned(t.decode())),
            RawAnswer::Document(d) => RawAnswer::Document(d.clone()),
            RawAnswer::Other(o) => RawAnswer::Other(o),
        };
        batch
            .items
            .iter()
            .map(|i| (i.response.decoded().into_owned(), owned(&i.ground_truth)))
            .collect()
    }

    #[test]
    fn scanner_agrees_with_serde() {
        let targets = crate::server::workload::load_targets(std::path::Path::new("reward-tests/golden.jsonl")).unwrap();
        let items = crate::server::workload::items(&targets, 40, 30, 3);
        let generated = serde_json::to_vec(&serde_json::json!({"items": items, "config": null})).unwrap();
        let pretty = serde_json::to_vec_pretty(&serde_json::json!({"items": items})).unwrap();
        let bodies: Vec<&[u8]> = vec![
            &generated,
            &pretty,
            br#" { "items" : [ ] } "#,
            br#"{"items": [{"response": "a\u00e9\ud83d\ude00\/\b\f\r\t\"", "ground_truth": "{\"v\": 1}", "n": [1, {"x": "y"}]}], "extra": 2.5e3}"#,
            br#"{"items": [{"ground_truth": 3, "response": "x"}, {"ground_truth": null, "response": ""}, {"ground_truth": {"v": 1}, "response": "\n"}]}"#,
            br#"{"items": [{"response": "lone \ud800", "ground_truth": "g"}]}"#,
            br#"{"items": [{"response": "bad \x", "ground_truth": "g"}]}"#,
            b"{\"items\": [{\"response\": \"raw\ttab\", \"ground_truth\": \"g\"}]}",
            b"{\"items\": [{\"response\": \"bad \xff\", \"ground_truth\": \"g\"}]}",
            br#"{"items": [{"response": "a", "ground_truth": "g"},]}"#,
            br#"{"items": [{"response": "a", "ground_truth": "g"}], "config": {"format_weight": 0.5}, "config": {}}"#,
            br#"{"ite\u006ds": [{"response": "a", "ground_truth": "g"}]}"#,
            br#"{"items": [{"response": "unterminated, "ground_truth": "g"}]"#,
            // A ground truth that starts like the last one and is followed by junk
            // that would read as the rest of the item after the last one's length.
            br#"{"items": [{"response": "r", "ground_truth": "ab"}, {"ground_truth": "abX,"response": "r"}]}"#,
            br#"{"items": [{"response": "r", "ground_truth": "a\b"}, {"ground_truth": "a\b", "response": "r"}]}"#,
        ];
        // The realistic bodies must take the fast path.
        for body in [&generated, &pretty] {
            assert!(paths_agree(body));
        }
        for body in bodies {
            paths_agree(body);
        }
    }

    /// Whether a body the scanner accepts gives what serde gives, and
    /// `parse_batch` (scanner, then serde) always does; true if the scanner
    /// accepted it.
    fn paths_agree(body: &[u8]) -> bool {
        let text = String::from_utf8_lossy(body);
        let scanned = {
            let mut b = ParsedBatch::default();
            scan_batch(body, &mut b).map(|()| (flat(&b), b.config.clone()))
        };
        let serde = parse_with_serde(body).ok().map(|b| (flat(&b), b.config.clone()));
        let accepted = scanned.is_some();
        if let Some(scanned) = scanned {
            assert_eq!(Some(scanned), serde, "{text}");
        }
        let both = parse_batch(body).ok().map(|b| (flat(&b), b.config.clone()));
        assert_eq!(both, serde, "{text}");
        // Cut in two at every place that looks like an item's start (large
        // bodies are): whatever the halves accept is what serde accepts.
        if let Ok(utf8) = std::str::from_utf8(body) {
            for at in (0..body.len()).filter(|&at| body[at] == b'{' && could_start_item(body, at)) {
                let mut b = ParsedBatch::default();
                if scan_halves(utf8, at, &mut b).is_some() {
                    assert_eq!(Some((flat(&b), b.config.clone())), serde, "cut at {at}: {text}");
                }
            }
        }
        accepted
    }

    /// What the error parser (the seeds under `serde_path_to_error`, run
    /// on their own) says of a body: `None` when it finds no error.
    fn error_parser(body: &[u8]) -> Option<ApiError> {
        let seed = BatchSeed;
        crate::server::body::tracked(body, seed, &["items"]).err()
    }

    /// `k` nested arrays, and `k` nested objects.
    fn arrays(k: usize) -> String {
        format!("{}{}", "[".repeat(k), "]".repeat(k))
    }
    fn objects(k: usize) -> String {
        format!("{}{{}}{}", "{\"a\":".repeat(k - 1), "}".repeat(k - 1))
    }

    #[test]
    fn every_path_gives_the_same_answer_near_the_depth_limit() {
        const ITEM: &str = r#"{"response": "r\n", "ground_truth": "g"}"#;
        // (where, whether the value there counts against the limit, the body
        // with its deepest point at depth `d`, the top-level object being depth 1).
        type Body = fn(usize) -> String;
        let places: [(&str, bool, Body); 8] = [
            ("config", true, |d| {
                format!(r#"{{"items": [{ITEM}], "config": {}}}"#, arrays(d - 1))
            }),
            ("config first", true, |d| {
                format!(r#"{{"config": {}, "items": [{ITEM}]}}"#, arrays(d - 1))
            }),
            ("config key", true, |d| {
                format!(
                    r#"{{"items": [{ITEM}], "config": {{"format_weight": {}}}}}"#,
                    arrays(d - 2)
                )
            }),
            ("object ground truth", true, |d| {
                format!(
                    r#"{{"items": [{ITEM}, {{"response": "r", "ground_truth": {}}}]}}"#,
                    objects(d - 3)
                )
            }),
            ("object ground truth first", true, |d| {
                format!(
                    r#"{{"items": [{{"ground_truth": {}, "response": "r"}}]}}"#,
                    objects(d - 3)
                )
            }),
            // Skipped values are skipped without recursion, at any depth, by every path.
            ("array ground truth", false, |d| {
                format!(
                    r#"{{"items": [{{"response": "r", "ground_truth": {}}}]}}"#,
                    arrays(d - 3)
                )
            }),
            ("other item key", false, |d| {
                format!(
                    r#"{{"items": [{{"response": "r", "x": {}, "ground_truth": "g"}}]}}"#,
                    arrays(d - 3)
                )
            }),
            ("other top-level key", false, |d| {
                format!(r#"{{"x": {}, "items": [{ITEM}]}}"#, objects(d - 1))
            }),
        ];
        for (place, counts, body) in places {
            for d in 120..=130 {
                let body = body(d).into_bytes();
                let what = format!("{place} at depth {d}");
                let serde = parse_with_serde(&body).ok().map(|b| flat(&b));
                let mut scanned = ParsedBatch::default();
                if scan_batch(&body, &mut scanned).is_some() {
                    assert_eq!(Some(flat(&scanned)), serde, "scanner, {what}");
                }
                assert_eq!(parse_batch(&body).ok().map(|b| flat(&b)), serde, "parse_batch, {what}");
                let error = error_parser(&body);
                assert_eq!(error.is_none(), serde.is_some(), "error parser, {what}: {error:?}");
                // The limit is serde_json's: 127 levels in all.
                assert_eq!(serde.is_some(), !counts || d <= 127, "serde path, {what}");
                if let Some(error) = error {
                    assert_eq!(error.code, crate::server::ErrorCode::InvalidJson, "{what}: {error:?}");
                }
            }
        }
    }

    /// Random JSON string contents, heavy in what the scanner must get
    /// right: quotes, backslashes, escapes of every kind (lone surrogates
    /// and bad escapes included), raw control bytes and multi-byte text.
    fn random_string(rng: &mut impl rand::Rng) -> String {
        const PIECES: &[&str] = &[
            "a",
            "Marker 3.",
            " ",
            "<answer>",
            "</think>",
            "\\n",
            "\\\"",
            "\\\\",
            "\\/",
            "\\t",
            "\\r",
            "\\b",
            "\\f",
            "\\u00e9",
            "\\u20AC",
            "\\ud83d\\ude00",
            "\\ud800",
            "\\udc00x",
            "\\x",
            "\\u12",
            "é",
            "😀",
            "\t",
            "\u{1}",
            "\"",
            "\\",
            "{\\\"v\\\": 1}",
            "},{",
            "}, {",
        ];
        let n = rng.random_range(0..12);
        (0..n).map(|_| PIECES[rng.random_range(0..PIECES.len())]).collect()
    }

    /// A random batch-like body: mostly well-formed, with random keys,
    /// orders, duplicates, value types and whitespace.
    fn random_body(rng: &mut impl rand::Rng) -> Vec<u8> {
        let ws = |rng: &mut dyn rand::RngCore| [" ", "", "\n  ", "\t"][rand::Rng::random_range(rng, 0..4usize)];
        let mut out = String::from(ws(rng));
        out.push('{');
        let mut fields = vec![];
        let n_items = rng.random_range(0..5);
        let mut items = vec![];
        let mut last_gt = String::new();
        for _ in 0..n_items {
            let mut keys = vec![];
            if rng.random_bool(0.95) {
                keys.push(format!("\"response\":{}\"{}\"", ws(rng), random_string(rng)));
            }
            if rng.random_bool(0.95) {
                let gt = match rng.random_range(0..6) {
                    0 => "{\"v\": 1, \"task\": \"floor_switch\", \"answer\": \"up\"}".to_string(),
                    1 => ["null", "3", "[1, {\"a\": 2}]", "true"][rng.random_range(0..4)].to_string(),
                    // The same string as the last item's (n rollouts), or one
                    // that starts the same and goes on or stops short.
                    2 | 3 => match rng.random_range(0..3) {
                        0 => last_gt.clone(),
                        1 => format!("{}{}\"", last_gt.trim_end_matches('"'), random_string(rng)),
                        _ => {
                            let chars: Vec<char> = last_gt.chars().collect();
                            let keep = chars.len().saturating_sub(2).max(1);
                            format!("{}\"", chars[..keep.min(chars.len())].iter().collect::<String>())
                        }
                    },
                    _ => format!("\"{}\"", random_string(rng)),
                };
                if gt.starts_with('"') {
                    last_gt = gt.clone();
                }
                keys.push(format!("\"ground_truth\":{}{gt}", ws(rng)));
            }
            for _ in 0..rng.random_range(0..2) {
                let key =
                    ["response_length", "response", "ground_truth", "r\\u0065sponse", "x"][rng.random_range(0..5)];
                keys.push(format!("\"{key}\": [\"{}\", 1.5e3]", random_string(rng)));
            }
            if rng.random_bool(0.5) {
                keys.reverse();
            }
            items.push(format!("{{{}}}", keys.join(&format!(",{}", ws(rng)))));
        }
        fields.push(format!("\"items\":{}[{}]", ws(rng), items.join(",")));
        for _ in 0..rng.random_range(0..3) {
            let field = [
                "\"config\": {\"format_weight\": 0.3}",
                "\"config\": null",
                "\"extra\": \"x\"",
                "\"items\": []",
            ];
            fields.push(field[rng.random_range(0..4)].to_string());
        }
        // The item list first, last or in between.
        let turn = rng.random_range(0..fields.len());
        fields.rotate_left(turn);
        out.push_str(&fields.join(","));
        out.push('}');
        out.push_str(ws(rng));
        let mut bytes = out.into_bytes();
        // Sometimes damage it: a byte changed, dropped or inserted, or the end cut.
        if rng.random_bool(0.3) && !bytes.is_empty() {
            let at = rng.random_range(0..bytes.len());
            match rng.random_range(0..4) {
                0 => bytes[at] = [b'"', b'\\', b'{', b']', b',', 0x01, 0xff, b'u'][rng.random_range(0..8)],
                1 => {
                    bytes.remove(at);
                }
                2 => bytes.insert(at, [b'"', b'\\', b' ', b':'][rng.random_range(0..4)]),
                _ => bytes.truncate(at),
            }
        }
        bytes
    }

    #[test]
    fn a_large_realistic_body_is_cut_in_two_and_agrees() {
        let targets = crate::server::workload::load_targets(std::path::Path::new("reward-tests/golden.jsonl")).unwrap();
        let items = crate::server::workload::items(&targets, 2560, 230, 5);
        for body in [
            serde_json::to_vec(&serde_json::json!({"items": items})).unwrap(),
            serde_json::to_vec_pretty(&serde_json::json!({"config": {"format_weight": 0.2}, "items": items, "n": 1}))
                .unwrap(),
        ] {
            let text = std::str::from_utf8(&body).unwrap();
            let at = (body.len() / 2..body.len())
                .find(|&at| body[at] == b'{' && could_start_item(&body, at))
                .unwrap();
            let mut halves = ParsedBatch::default();
            assert!(scan_halves(text, at, &mut halves).is_some());
            let serde = parse_with_serde(&body).unwrap();
            assert_eq!(flat(&halves), flat(&serde));
            assert_eq!(halves.config, serde.config);
            assert_eq!(flat(&parse_batch(&body).unwrap()), flat(&serde));
        }
    }

    #[test]
    fn scanner_agrees_with_serde_on_generated_bodies() {
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let (mut accepted, mut total) = (0, 0);
        for _ in 0..100_000 {
            let body = random_body(&mut rng);
            accepted += usize::from(paths_agree(&body));
            total += 1;
        }
        // The generator must exercise both outcomes, or the test shows little.
        assert!(
            accepted > total / 20 && accepted < total * 19 / 20,
            "scanner accepted {accepted} of {total}"
        );
    }
}
