//! A ground truth as a request carries it: the answer JSON as a string (the
//! dataset's `answer` column, EasyR1/verl/TRL) or as a decoded object
//! (OpenRLHF labels, verl structs).
//!
//! Deserialized by hand so that the common string form is borrowed from the
//! request body when it has no escapes, and never built into a
//! `serde_json::Value` only to be taken apart again.

use std::borrow::Cow;
use std::fmt;

use serde::de::{self, Deserialize, Deserializer, IgnoredAny, MapAccess, SeqAccess, Visitor};

use super::json_string::Escaped;
use crate::reward::{Answer, AnswerError, parse_answer};

/// One ground truth of a request.
#[derive(Debug, Clone, PartialEq)]
pub enum GroundTruth<'a> {
    /// The answer JSON as text.
    Text(Cow<'a, str>),
    /// The answer JSON as a JSON string with its escapes not yet decoded
    /// (the batch scanner's form; decoded once per distinct ground truth,
    /// and compared undecoded to find the n rollouts of one prompt).
    Escaped(Escaped<'a>),
    /// The answer document already decoded.
    Document(serde_json::Value),
    /// Any other JSON type (kept so the error can name the item; the type found).
    Other(&'static str),
}

/// Why a ground truth was refused.
#[derive(Debug)]
pub enum GroundTruthError {
    /// The engine refused the answer document.
    Answer(AnswerError),
    /// Neither a string nor an object (the JSON type found).
    NotAnswer(&'static str),
}

impl GroundTruth<'_> {
    /// Parse into the engine's answer.
    pub fn parse(&self) -> Result<Answer, GroundTruthError> {
        match self {
            GroundTruth::Text(text) => parse_answer(text).map_err(GroundTruthError::Answer),
            GroundTruth::Escaped(text) => parse_answer(&text.decode()).map_err(GroundTruthError::Answer),
            GroundTruth::Document(doc) => parse_answer(&doc.to_string()).map_err(GroundTruthError::Answer),
            GroundTruth::Other(found) => Err(GroundTruthError::NotAnswer(found)),
        }
    }

    /// The same ground truth from an already-decoded JSON value.
    pub fn from_value(value: &serde_json::Value) -> GroundTruth<'_> {
        match value {
            serde_json::Value::String(s) => GroundTruth::Text(Cow::Borrowed(s)),
            serde_json::Value::Object(_) => GroundTruth::Document(value.clone()),
            serde_json::Value::Null => GroundTruth::Other("null"),
            serde_json::Value::Bool(_) => GroundTruth::Other("a boolean"),
            serde_json::Value::Number(_) => GroundTruth::Other("a number"),
            serde_json::Value::Array(_) => GroundTruth::Other("an array"),
        }
    }
}

impl<'de: 'a, 'a> Deserialize<'de> for GroundTruth<'a> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer.deserialize_any(GroundTruthVisitor(std::marker::PhantomData))
    }
}

struct GroundTruthVisitor<'a>(std::marker::PhantomData<&'a ()>);

impl<'de: 'a, 'a> Visitor<'de> for GroundTruthVisitor<'a> {
    type Value = GroundTruth<'a>;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("the answer JSON as a string or an object")
    }

    fn visit_borrowed_str<E: de::Error>(self, v: &'de str) -> Result<Self::Value, E> {
        Ok(GroundTruth::Text(Cow::Borrowed(v)))
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<Self::Value, E> {
        Ok(GroundTruth::Text(Cow::Owned(v.to_owned())))
    }

    fn visit_string<E: de::Error>(self, v: String) -> Result<Self::Value, E> {
        Ok(GroundTruth::Text(Cow::Owned(v)))
    }

    fn visit_map<M: MapAccess<'de>>(self, map: M) -> Result<Self::Value, M::Error> {
        let value = serde_json::Value::deserialize(de::value::MapAccessDeserializer::new(map))?;
        Ok(GroundTruth::Document(value))
    }

    fn visit_seq<S: SeqAccess<'de>>(self, mut seq: S) -> Result<Self::Value, S::Error> {
        while seq.next_element::<IgnoredAny>()?.is_some() {}
        Ok(GroundTruth::Other("an array"))
    }

    fn visit_unit<E: de::Error>(self) -> Result<Self::Value, E> {
        Ok(GroundTruth::Other("null"))
    }

    fn visit_none<E: de::Error>(self) -> Result<Self::Value, E> {
        Ok(GroundTruth::Other("null"))
    }

    fn visit_bool<E: de::Error>(self, _: bool) -> Result<Self::Value, E> {
        Ok(GroundTruth::Other("a boolean"))
    }

    fn visit_i64<E: de::Error>(self, _: i64) -> Result<Self::Value, E> {
        Ok(GroundTruth::Other("a number"))
    }

    fn visit_u64<E: de::Error>(self, _: u64) -> Result<Self::Value, E> {
        Ok(GroundTruth::Other("a number"))
    }

    fn visit_f64<E: de::Error>(self, _: f64) -> Result<Self::Value, E> {
        Ok(GroundTruth::Other("a number"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn string_without_escapes_is_borrowed() {
        let gt: GroundTruth = serde_json::from_str(r#""abc""#).unwrap();
        assert!(matches!(gt, GroundTruth::Text(Cow::Borrowed("abc"))));
    }

    #[test]
    fn every_json_type_deserializes() {
        for (text, want) in [
            ("null", "null"),
            ("true", "a boolean"),
            ("3", "a number"),
            ("-1.5", "a number"),
            ("[1,[2]]", "an array"),
        ] {
            let gt: GroundTruth = serde_json::from_str(text).unwrap();
            assert_eq!(gt, GroundTruth::Other(want), "{text}");
        }
        let gt: GroundTruth = serde_json::from_str(r#"{"v":1,"task":"floor_switch"}"#).unwrap();
        assert!(matches!(gt, GroundTruth::Document(_)));
    }
}
