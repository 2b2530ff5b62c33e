//! A hand-written scanner for the common shape of a `POST /v1/rewards` body,
//! tried before the serde path in `batch_parse`. It finds string ends and
//! escapes with SIMD bitmasks and checks escapes without decoding them
//! (`json_string`), so that a response's escapes are decoded later, on the
//! scoring worker, and a 2,560-item body's 3.6 MB are not copied on the one
//! thread that reads it; large bodies are scanned in two halves at once.
//! (serde_json's own string scan also skips plain bytes a word at a time;
//! what it cannot do is leave a string undecoded and still checked.)
//! Whatever it is not sure of (an escaped key, a lone surrogate, a control
//! character, a duplicate key, a value nested deeper than
//! [`MAX_VALUE_NESTING`], anything malformed) makes it give up with `None`,
//! and the serde path parses the body again and decides; so a body it
//! accepts is one the serde path accepts, with the same items.

use std::borrow::Cow;

use serde::Deserialize;
use serde::de::IgnoredAny;

use super::batch_parse::{ParsedBatch, ParsedItem};
use super::json_string::{JsonStr, scan_string};
use super::raw_answer::RawAnswer;

/// Bodies at least this large are scanned in two halves at once.
const SPLIT_MIN_BYTES: usize = 1 << 20;

/// The deepest a value the scanner hands to serde_json may nest. That
/// deserializer starts with a fresh depth budget (128 levels), while in the
/// serde path the same value sits one to three levels deep in the body and
/// has less left: without a bound the scanner would accept a body the serde
/// path refuses. Deeper values go to the serde path, which decides with the
/// one budget; real requests nest three or four levels.
const MAX_VALUE_NESTING: usize = 16;

/// How many levels of arrays and objects the JSON value `b` (valid) nests.
fn nesting(b: &[u8]) -> usize {
    let (mut depth, mut deepest, mut in_string, mut escaped) = (0usize, 0, false, false);
    for &c in b {
        if in_string {
            match c {
                _ if escaped => escaped = false,
                b'\\' => escaped = true,
                b'"' => in_string = false,
                _ => {}
            }
            continue;
        }
        match c {
            b'"' => in_string = true,
            b'[' | b'{' => {
                depth += 1;
                deepest = deepest.max(depth);
            }
            b']' | b'}' => depth = depth.saturating_sub(1),
            _ => {}
        }
    }
    deepest
}

/// Fill `out` (empty) from `b`, or `None` to let serde decide.
pub fn scan_batch<'a>(b: &'a [u8], out: &mut ParsedBatch<'a>) -> Option<()> {
    // One pass over the whole body instead of one per string: invalid UTF-8
    // anywhere is an error for serde too.
    let text = std::str::from_utf8(b).ok()?;
    if b.len() >= SPLIT_MIN_BYTES
        && rayon::current_num_threads() > 1
        && let Some(at) = split_point(b)
    {
        if scan_halves(text, at, out).is_some() {
            return Some(());
        }
        out.items.clear();
        out.config = None;
    }
    let mut s = Scanner::at(text, 0);
    let mut keys = s.header(&mut out.config)?;
    match s.items_until(&mut out.items, None)? {
        ItemsEnd::Closed => s.tail(&mut keys, &mut out.config),
        ItemsEnd::Landed => None,
    }
}

/// Scan the halves of `text` before and after `at` (the `{` of an item)
/// on two threads. The first half must end exactly at `at` between two
/// items; then the two scans are the one scan of the whole body cut in
/// two, in the same state at the cut, and their items joined are its items.
/// `None` if the cut was not between items (it falls inside a string when
/// a response ends with `},{`), or anything else fails.
pub(super) fn scan_halves<'a>(text: &'a str, at: usize, out: &mut ParsedBatch<'a>) -> Option<()> {
    let (first, second) = rayon::join(
        || {
            let mut s = Scanner::at(text, 0);
            let mut config = None;
            let keys = s.header(&mut config)?;
            let mut items = Vec::new();
            matches!(s.items_until(&mut items, Some(at))?, ItemsEnd::Landed).then_some((keys, config, items))
        },
        || {
            let mut s = Scanner::at(text, at);
            let mut items = Vec::new();
            matches!(s.items_until(&mut items, None)?, ItemsEnd::Closed).then_some(())?;
            let (mut keys, mut config) = (
                Keys {
                    items: true,
                    config: false,
                },
                None,
            );
            s.tail(&mut keys, &mut config)?;
            Some((keys, config, items))
        },
    );
    let ((head_keys, head_config, head_items), (tail_keys, tail_config, tail_items)) = (first?, second?);
    if head_keys.config && tail_keys.config {
        return None;
    }
    out.config = head_config.or(tail_config);
    out.items = head_items;
    out.items.extend(tail_items);
    Some(())
}

/// Where to cut a body in two: the first `{` after the middle that follows
/// `}` and `,` (whitespace allowed around them), an item's start unless the
/// three bytes end a string, which `scan_halves` finds out.
fn split_point(b: &[u8]) -> Option<usize> {
    let mut from = b.len() / 2;
    loop {
        let at = from + b.get(from..)?.iter().position(|&c| c == b'{')?;
        if could_start_item(b, at) {
            return Some(at);
        }
        from = at + 1;
    }
}

/// Whether `b[at]`, a `{`, follows `}` and `,` (whitespace allowed).
pub(super) fn could_start_item(b: &[u8], at: usize) -> bool {
    let mut before = b[..at]
        .iter()
        .rev()
        .filter(|c| !matches!(c, b' ' | b'\n' | b'\t' | b'\r'));
    before.next() == Some(&b',') && before.next() == Some(&b'}')
}

/// Top-level keys met so far.
#[derive(Debug, Clone, Copy)]
struct Keys {
    items: bool,
    config: bool,
}

/// How a run of items stopped.
#[derive(Debug, PartialEq, Eq)]
enum ItemsEnd {
    /// At the closing `]`, taken.
    Closed,
    /// At the requested position, between items.
    Landed,
}

struct Scanner<'a> {
    b: &'a [u8],
    /// The same bytes, checked UTF-8.
    text: &'a str,
    pos: usize,
    /// The last string ground truth: its contents as written, and its value.
    last_ground_truth: Option<(&'a str, RawAnswer<'a>)>,
}

impl<'a> Scanner<'a> {
    fn at(text: &'a str, pos: usize) -> Self {
        Scanner {
            b: text.as_bytes(),
            text,
            pos,
            last_ground_truth: None,
        }
    }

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
    fn string_ground_truth(&mut self) -> Option<RawAnswer<'a>> {
        if let Some((raw, value)) = &self.last_ground_truth {
            let end = self.pos + raw.len();
            if self.b.get(end) == Some(&b'"') && self.b.get(self.pos..end) == Some(raw.as_bytes()) {
                self.pos = end + 1;
                return Some(value.clone());
            }
        }
        let start = self.pos;
        let value = match self.string()? {
            JsonStr::Plain(text) => RawAnswer::Text(Cow::Borrowed(text)),
            JsonStr::Escaped(text) => RawAnswer::Escaped(text),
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

    /// Any other value, by serde_json from here to the value's end; `None`
    /// (serde decides) if it nests more than [`MAX_VALUE_NESTING`] levels.
    fn value<T: Deserialize<'a>>(&mut self) -> Option<T> {
        let mut stream = serde_json::Deserializer::from_slice(&self.b[self.pos..]).into_iter::<T>();
        let value = stream.next()?.ok()?;
        let end = self.pos + stream.byte_offset();
        if nesting(&self.b[self.pos..end]) > MAX_VALUE_NESTING {
            return None;
        }
        self.pos = end;
        Some(value)
    }

    /// The top-level object up to and including `"items": [`, reading
    /// the keys before it.
    fn header(&mut self, config: &mut Option<serde_json::Value>) -> Option<Keys> {
        self.expect(b'{')?;
        let mut keys = Keys {
            items: false,
            config: false,
        };
        loop {
            if self.key_value(&mut keys, config)? {
                return Some(keys);
            }
            self.expect(b',')?;
        }
    }

    /// One top-level key and its value; true (with the value not read) for
    /// `items`, whose list follows.
    fn key_value(&mut self, keys: &mut Keys, config: &mut Option<serde_json::Value>) -> Option<bool> {
        match self.key()? {
            "items" if !keys.items => {
                keys.items = true;
                self.expect(b'[')?;
                return Some(true);
            }
            "config" if !keys.config => {
                keys.config = true;
                *config = self.value::<Option<serde_json::Value>>()?;
            }
            "items" | "config" => return None,
            _ => {
                self.value::<IgnoredAny>()?;
            }
        }
        Some(false)
    }

    /// Items after the `[` (or a `,`) until the closing `]`, or until the
    /// next item would start at `stop`.
    fn items_until(&mut self, out: &mut Vec<ParsedItem<'a>>, stop: Option<usize>) -> Option<ItemsEnd> {
        if self.pos != stop.unwrap_or(usize::MAX) && self.eat(b']') {
            return Some(ItemsEnd::Closed);
        }
        loop {
            out.push(self.item()?);
            if !self.eat(b',') {
                self.expect(b']')?;
                return Some(ItemsEnd::Closed);
            }
            if let Some(stop) = stop {
                self.skip_ws();
                if self.pos >= stop {
                    return (self.pos == stop).then_some(ItemsEnd::Landed);
                }
            }
        }
    }

    /// The top-level object after its item list: the other keys, the
    /// closing brace, and nothing after it but whitespace.
    fn tail(&mut self, keys: &mut Keys, config: &mut Option<serde_json::Value>) -> Option<()> {
        while self.eat(b',') {
            if self.key_value(keys, config)? {
                return None;
            }
        }
        self.expect(b'}')?;
        self.skip_ws();
        (self.pos == self.b.len()).then_some(())
    }

    fn item(&mut self) -> Option<ParsedItem<'a>> {
        self.expect(b'{')?;
        let mut response = None;
        let mut ground_truth = None;
        if !self.eat(b'}') {
            loop {
                match self.key()? {
                    "response" if response.is_none() => {
                        self.expect(b'"')?;
                        response = Some(self.string()?);
                    }
                    "ground_truth" if ground_truth.is_none() => {
                        ground_truth = Some(if self.eat(b'"') {
                            self.string_ground_truth()?
                        } else {
                            self.value::<RawAnswer<'a>>()?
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
        Some(ParsedItem {
            response: response?,
            ground_truth: ground_truth?,
        })
    }
}
