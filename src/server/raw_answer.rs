//! A ground truth as a request carries it, not yet parsed into the reward
//! engine's [`Answer`]: the answer JSON as a string (the dataset's `answer`
//! column, EasyR1/verl/TRL) or as a decoded object (OpenRLHF labels, verl
//! structs). Named `RawAnswer` for what it holds, apart from
//! `truth::GroundTruth` (a scene's navigation ground truth).
//!
//! Deserialized by hand so that the common string form is borrowed from the
//! request body when it has no escapes, and never built into a
//! `serde_json::Value` only to be taken apart again.

use std::borrow::Cow;
use std::fmt;

use serde::de::{self, Deserialize, Deserializer, IgnoredAny, MapAccess, SeqAccess, Visitor};

use super::json_string::Escaped;
use crate::reward::{Answer, AnswerError, parse_answer};

/// One ground truth of a request: the answer document, unparsed.
#[derive(Debug, Clone, PartialEq)]
pub enum RawAnswer<'a> {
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
pub enum RawAnswerError {
    /// The engine refused the answer document.
    Answer(AnswerError),
    /// Neither a string nor an object (the JSON type found).
    NotAnswer(&'static str),
}

impl RawAnswer<'_> {
    /// Parse into the engine's answer.
    pub fn parse(&self) -> Result<Answer, RawAnswerError> {
        match self {
            RawAnswer::Text(text) => parse_answer(text).map_err(RawAnswerError::Answer),
            RawAnswer::Escaped(text) => parse_answer(&text.decode()).map_err(RawAnswerError::Answer),
            RawAnswer::Document(doc) => parse_answer(&doc.to_string()).map_err(RawAnswerError::Answer),
            RawAnswer::Other(found) => Err(RawAnswerError::NotAnswer(found)),
        }
    }

    /// The same ground truth from an already-decoded JSON value.
    pub fn from_value(value: &serde_json::Value) -> RawAnswer<'_> {
        match value {
            serde_json::Value::String(s) => RawAnswer::Text(Cow::Borrowed(s)),
            serde_json::Value::Object(_) => RawAnswer::Document(value.clone()),
            serde_json::Value::Null => RawAnswer::Other("null"),
            serde_json::Value::Bool(_) => RawAnswer::Other("a boolean"),
            serde_json::Value::Number(_) => RawAnswer::Other("a number"),
            serde_json::Value::Array(_) => RawAnswer::Other("an array"),
        }
    }
}

impl<'de: 'a, 'a> Deserialize<'de> for RawAnswer<'a> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer.deserialize_any(RawAnswerVisitor(std::marker::PhantomData))
    }
}

struct RawAnswerVisitor<'a>(std::marker::PhantomData<&'a ()>);

impl<'de: 'a, 'a> Visitor<'de> for RawAnswerVisitor<'a> {
    type Value = RawAnswer<'a>;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("the answer JSON as a string or an object")
    }

    fn visit_borrowed_str<E: de::Error>(self, v: &'de str) -> Result<Self::Value, E> {
        Ok(RawAnswer::Text(Cow::Borrowed(v)))
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<Self::Value, E> {
        Ok(RawAnswer::Text(Cow::Owned(v.to_owned())))
    }

    fn visit_string<E: de::Error>(self, v: String) -> Result<Self::Value, E> {
        Ok(RawAnswer::Text(Cow::Owned(v)))
    }

    fn visit_map<M: MapAccess<'de>>(self, map: M) -> Result<Self::Value, M::Error> {
        let value = serde_json::Value::deserialize(de::value::MapAccessDeserializer::new(map))?;
        Ok(RawAnswer::Document(value))
    }

    fn visit_seq<S: SeqAccess<'de>>(self, mut seq: S) -> Result<Self::Value, S::Error> {
        while seq.next_element::<IgnoredAny>()?.is_some() {}
        Ok(RawAnswer::Other("an array"))
    }

    fn visit_unit<E: de::Error>(self) -> Result<Self::Value, E> {
        Ok(RawAnswer::Other("null"))
    }

    fn visit_none<E: de::Error>(self) -> Result<Self::Value, E> {
        Ok(RawAnswer::Other("null"))
    }

    fn visit_bool<E: de::Error>(self, _: bool) -> Result<Self::Value, E> {
        Ok(RawAnswer::Other("a boolean"))
    }

    fn visit_i64<E: de::Error>(self, _: i64) -> Result<Self::Value, E> {
        Ok(RawAnswer::Other("a number"))
    }

    fn visit_u64<E: de::Error>(self, _: u64) -> Result<Self::Value, E> {
        Ok(RawAnswer::Other("a number"))
    }

    fn visit_f64<E: de::Error>(self, _: f64) -> Result<Self::Value, E> {
        Ok(RawAnswer::Other("a number"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn string_without_escapes_is_borrowed() {
        let gt: RawAnswer = serde_json::from_str(r#""abc""#).unwrap();
        assert!(matches!(gt, RawAnswer::Text(Cow::Borrowed("abc"))));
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
            let gt: RawAnswer = serde_json::from_str(text).unwrap();
            assert_eq!(gt, RawAnswer::Other(want), "{text}");
        }
        let gt: RawAnswer = serde_json::from_str(r#"{"v":1,"task":"floor_switch"}"#).unwrap();
        assert!(matches!(gt, RawAnswer::Document(_)));
    }
}
