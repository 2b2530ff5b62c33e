//! A hand-written scanner for the common shape of a `POST /v1/rewards` body,
//! tried before the serde path in `batch_parse`. It finds string ends and
//! escapes 8 bytes at a time and checks escapes without decoding them
//! (`json_string`), where serde_json steps through every string byte by byte
//! and copies it. Whatever it is not sure of (an escaped key, a lone
//! surrogate, a control character, a duplicate key, anything malformed)
//! makes it give up with `None`, and the serde path parses the body again
//! and decides; so a body it accepts is one the serde path accepts, with
//! the same items.

use std::borrow::Cow;

use serde::Deserialize;
use serde::de::IgnoredAny;

use super::batch_parse::{ArenaBatch, ArenaItem, Text};
use super::ground_truth::GroundTruth;
use super::json_string::{JsonStr, scan_string};

/// Fill `out` (empty) from `b`, or `None` to let serde decide.
pub fn scan_batch<'a>(b: &'a [u8], out: &mut ArenaBatch<'a>) -> Option<()> {
    // One pass over the whole body instead of one per string: invalid UTF-8
    // anywhere is an error for serde too.
    let text = std::str::from_utf8(b).ok()?;
    let mut s = Scanner { b, text, pos: 0, last_ground_truth: None };
    s.expect(b'{')?;
    let (mut items, mut config) = (false, false);
    if !s.eat(b'}') {
        loop {
            match s.key()? {
                "items" if !items => {
                    items = true;
                    s.items(out)?;
                }
                "config" if !config => {
                    config = true;
                    out.config = s.value::<Option<serde_json::Value>>()?;
                }
                "items" | "config" => return None,
                _ => {
                    s.value::<IgnoredAny>()?;
                }
            }
            if !s.eat(b',') {
                s.expect(b'}')?;
                break;
            }
        }
    }
    s.skip_ws();
    (items && s.pos == b.len()).then_some(())
}

struct Scanner<'a> {
    b: &'a [u8],
    /// The same bytes, checked UTF-8.
    text: &'a str,
    pos: usize,
    /// The last string ground truth: its contents as written, and its value.
    last_ground_truth: Option<(&'a str, GroundTruth<'a>)>,
}

impl<'a> Scanner<'a> {
    fn skip_ws(&mut self) {
        while let Some(b' ' | b'\n' | b'\t' | b'\r') = self.b.get(self.pos) {
            self.pos += 1;
        }
    }

    /// Skip whitespace and take `c` if it is next.
    fn eat(&mut self, c: u8) -> bool {
        self.skip_ws();
        if self.b.get(self.pos) == Some(&c) {
            self.pos += 1;
            true
        } else {
            false
        }
    }

    fn expect(&mut self, c: u8) -> Option<()> {
        self.eat(c).then_some(())
    }

    /// The rest of a string whose opening quote was taken.
    fn string(&mut self) -> Option<JsonStr<'a>> {
        let (s, end) = scan_string(self.text, self.pos)?;
        self.pos = end;
        Some(s)
    }

    /// The rest of a string ground truth whose opening quote was taken.
    ///
    /// GRPO sends the n rollouts of a prompt one after another with the
    /// same ground truth, so one equal to the last, byte for byte up to a
    /// closing quote, is taken without scanning its escapes again. The
    /// contents were a whole valid string, which cannot end inside an
    /// escape, so that quote closes this string too.
    fn string_ground_truth(&mut self) -> Option<GroundTruth<'a>> {
        if let Some((raw, value)) = &self.last_ground_truth {
            let end = self.pos + raw.len();
            if self.b.get(end) == Some(&b'"') && self.b.get(self.pos..end) == Some(raw.as_bytes()) {
                self.pos = end + 1;
                return Some(value.clone());
            }
        }
        let start = self.pos;
        let value = match self.string()? {
            JsonStr::Plain(text) => GroundTruth::Text(Cow::Borrowed(text)),
            JsonStr::Escaped(text) => GroundTruth::Escaped(text),
        };
        self.last_ground_truth = Some((self.text.get(start..self.pos - 1)?, value.clone()));
        Some(value)
    }

    /// An object key without escapes and its colon.
    fn key(&mut self) -> Option<&'a str> {
        self.expect(b'"')?;
        let JsonStr::Plain(key) = self.string()? else {
            return None;
        };
        self.expect(b':')?;
        Some(key)
    }

    /// Any other value, by serde_json from here to the value's end.
    fn value<T: Deserialize<'a>>(&mut self) -> Option<T> {
        let mut stream = serde_json::Deserializer::from_slice(&self.b[self.pos..]).into_iter::<T>();
        let value = stream.next()?.ok()?;
        self.pos += stream.byte_offset();
        Some(value)
    }

    fn items(&mut self, out: &mut ArenaBatch<'a>) -> Option<()> {
        self.expect(b'[')?;
        if self.eat(b']') {
            return Some(());
        }
        loop {
            let item = self.item()?;
            out.items.push(item);
            if !self.eat(b',') {
                return self.expect(b']');
            }
        }
    }

    fn item(&mut self) -> Option<ArenaItem<'a>> {
        self.expect(b'{')?;
        let mut response = None;
        let mut ground_truth = None;
        if !self.eat(b'}') {
            loop {
                match self.key()? {
                    "response" if response.is_none() => {
                        self.expect(b'"')?;
                        response = Some(match self.string()? {
                            JsonStr::Plain(text) => Text::Body(text),
                            JsonStr::Escaped(text) => Text::Escaped(text),
                        });
                    }
                    "ground_truth" if ground_truth.is_none() => {
                        ground_truth = Some(if self.eat(b'"') {
                            self.string_ground_truth()?
                        } else {
                            self.value::<GroundTruth<'a>>()?
                        });
                    }
                    "response" | "ground_truth" => return None,
                    _ => {
                        self.value::<IgnoredAny>()?;
                    }
                }
                if !self.eat(b',') {
                    self.expect(b'}')?;
                    break;
                }
            }
        }
        Some(ArenaItem { response: response?, ground_truth: ground_truth? })
    }
}
