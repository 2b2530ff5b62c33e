//! JSON strings as the batch scanner reads them: found and checked in the
//! request body without being decoded, and decoded later, where they are
//! used.
//!
//! Nearly every response in a batch has escapes (each newline is one), and
//! decoding them all while parsing puts 3.6 MB of copying per 2,560-item
//! batch on the one thread that parses the body. Checked but undecoded, a
//! response is decoded by the scoring worker that scores it, on all cores,
//! into a small buffer that stays in cache.

/// The contents of a JSON string with escapes, as written between its
/// quotes, escapes checked but not decoded. Made by [`scan_string`] (which
/// refuses lone surrogates) or by [`ModelText`] (serde_json's checks, which
/// let them through), so decoding cannot fail; a lone surrogate decodes as
/// U+FFFD.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Escaped<'a>(&'a str);

/// A scanned JSON string.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JsonStr<'a> {
    /// No escapes: the text itself.
    Plain(&'a str),
    Escaped(Escaped<'a>),
}

impl<'a> JsonStr<'a> {
    /// The decoded text, borrowed when there is nothing to decode.
    pub fn decoded(&self) -> std::borrow::Cow<'a, str> {
        match self {
            JsonStr::Plain(text) => std::borrow::Cow::Borrowed(text),
            JsonStr::Escaped(text) => std::borrow::Cow::Owned(text.decode()),
        }
    }
}

impl<'a> Escaped<'a> {
    /// Append the decoded text to `out`.
    pub fn decode_into(&self, out: &mut String) {
        let b = self.0.as_bytes();
        let mut pos = 0;
        let mut specials = Specials::new(b, 0);
        while let Some(at) = specials.next_from(pos) {
            out.push_str(self.0.get(pos..at).unwrap_or(""));
            let Some((c, len)) = escape_at(&b[at + 1..], Surrogates::Replace) else {
                // Unreachable for a scanned string; stop rather than guess.
                return;
            };
            out.push(c);
            pos = at + 1 + len;
        }
        out.push_str(self.0.get(pos..).unwrap_or(""));
    }

    /// The decoded text.
    pub fn decode(&self) -> String {
        let mut out = String::with_capacity(self.0.len());
        self.decode_into(&mut out);
        out
    }
}

/// A JSON string of model text, read by serde_json from a request body:
/// serde_json checks it (escapes, control bytes) but lets the escape of a
/// lone surrogate through (`"\ud800"`, which Python's `json.dumps` writes
/// for a string decoded with `surrogateescape`), and such an escape decodes
/// as U+FFFD. A response is never an error (docs/server.md); ground truths are
/// read by serde_json's strict string reader instead.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ModelText<'a>(pub JsonStr<'a>);

impl<'de: 'a, 'a> serde::Deserialize<'de> for ModelText<'a> {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let raw = <&'de serde_json::value::RawValue as serde::Deserialize>::deserialize(d)?;
        string_of_raw(raw.get())
            .map(ModelText)
            .ok_or_else(|| serde::de::Error::invalid_type(unexpected(raw.get()), &"a string"))
    }
}

/// The string a JSON value's text (as serde_json checked it) holds, or
/// `None` when the value is not a string.
pub fn string_of_raw(raw: &str) -> Option<JsonStr<'_>> {
    let contents = raw.strip_prefix('"')?.strip_suffix('"')?;
    Some(match memchr::memchr(b'\\', contents.as_bytes()) {
        Some(_) => JsonStr::Escaped(Escaped(contents)),
        None => JsonStr::Plain(contents),
    })
}

/// What a JSON value's text is, for a type error's message.
fn unexpected(raw: &str) -> serde::de::Unexpected<'_> {
    use serde::de::Unexpected;
    match raw.as_bytes().first() {
        Some(b'n') => Unexpected::Unit,
        Some(b't') => Unexpected::Bool(true),
        Some(b'f') => Unexpected::Bool(false),
        Some(b'{') => Unexpected::Map,
        Some(b'[') => Unexpected::Seq,
        _ => {
            if let Ok(n) = raw.parse::<u64>() {
                Unexpected::Unsigned(n)
            } else if let Ok(n) = raw.parse::<i64>() {
                Unexpected::Signed(n)
            } else if let Ok(x) = raw.parse::<f64>() {
                Unexpected::Float(x)
            } else {
                Unexpected::Other("a value")
            }
        }
    }
}

/// Scan the string whose opening quote is at `text[start - 1]`: its
/// contents and the index just past its closing quote, or `None` if it is
/// not a valid JSON string (a bad or lone-surrogate escape, a raw control
/// byte, or no end; `text` is already valid UTF-8).
pub fn scan_string(text: &str, start: usize) -> Option<(JsonStr<'_>, usize)> {
    let b = text.as_bytes();
    let mut pos = start;
    let mut escaped = false;
    let mut specials = Specials::new(b, start);
    loop {
        pos = specials.next_from(pos)?;
        match b[pos] {
            b'"' => {
                let contents = text.get(start..pos)?;
                let s = if escaped {
                    JsonStr::Escaped(Escaped(contents))
                } else {
                    JsonStr::Plain(contents)
                };
                return Some((s, pos + 1));
            }
            b'\\' => {
                escaped = true;
                let (_, len) = escape_at(&b[pos + 1..], Surrogates::Refuse)?;
                pos += 1 + len;
            }
            _ => return None,
        }
    }
}

/// What a `\u` escape of a lone surrogate is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Surrogates {
    /// An error, as serde_json has it for a string (scanning).
    Refuse,
    /// U+FFFD, taking only its own six bytes (decoding model text).
    Replace,
}

/// The escape whose backslash was just before `b[0]`: the character it
/// stands for and how many bytes after the backslash it takes.
fn escape_at(b: &[u8], lone: Surrogates) -> Option<(char, usize)> {
    let c = match *b.first()? {
        b'"' => '"',
        b'\\' => '\\',
        b'/' => '/',
        b'b' => '\u{8}',
        b'f' => '\u{c}',
        b'n' => '\n',
        b'r' => '\r',
        b't' => '\t',
        b'u' => {
            let first = hex4(b.get(1..5)?)?;
            let lone = || (lone == Surrogates::Replace).then_some((char::REPLACEMENT_CHARACTER, 5));
            return match first {
                0xD800..=0xDBFF => {
                    let low = match b.get(5..7) {
                        Some(b"\\u") => hex4(b.get(7..11)?)?,
                        _ => return lone(),
                    };
                    if !(0xDC00..=0xDFFF).contains(&low) {
                        return lone();
                    }
                    Some((char::from_u32(0x10000 + ((first - 0xD800) << 10) + (low - 0xDC00))?, 11))
                }
                0xDC00..=0xDFFF => lone(),
                _ => Some((char::from_u32(first)?, 5)),
            };
        }
        _ => return None,
    };
    Some((c, 1))
}

fn hex4(digits: &[u8]) -> Option<u32> {
    digits
        .iter()
        .try_fold(0, |code, &d| Some(code * 16 + (d as char).to_digit(16)?))
}

/// The special bytes of `b` ([`is_special`]) from a position on, one
/// 64-byte block's bitmask at a time, made 16 bytes at a time with SSE2
/// (part of every x86_64 CPU; byte by byte elsewhere). Runs between escapes
/// are short (a response has a newline every ~70 bytes, a ground truth an
/// escaped quote every few), too short for `memchr2`'s set-up to pay off;
/// with a bitmask, escapes close together cost a bit test each rather than
/// a new search.
struct Specials<'a> {
    b: &'a [u8],
    /// Start of the block `mask` describes.
    base: usize,
    /// Bit i set when `b[base + i]` is special.
    mask: u64,
}

impl<'a> Specials<'a> {
    fn new(b: &'a [u8], pos: usize) -> Self {
        Specials {
            b,
            base: pos,
            mask: block_mask(b, pos),
        }
    }

    /// The first special byte at or after `pos`.
    fn next_from(&mut self, mut pos: usize) -> Option<usize> {
        loop {
            if pos < self.base || pos >= self.base + 64 {
                self.base = pos;
                self.mask = block_mask(self.b, pos);
            }
            let left = self.mask & (u64::MAX << (pos - self.base));
            if left != 0 {
                return Some(self.base + left.trailing_zeros() as usize);
            }
            pos = self.base + 64;
            if pos >= self.b.len() {
                return None;
            }
        }
    }
}

/// Bit i set when `b[at + i]` is special, for the 64 bytes from `at` (bytes
/// past the end are not).
fn block_mask(b: &[u8], at: usize) -> u64 {
    match b.get(at..at + 64) {
        #[cfg(target_arch = "x86_64")]
        Some(block) => {
            use std::arch::x86_64::{
                __m128i, _mm_cmpeq_epi8, _mm_loadu_si128, _mm_max_epu8, _mm_movemask_epi8, _mm_or_si128, _mm_set1_epi8,
            };
            let mut mask = 0u64;
            for (i, chunk) in block.chunks_exact(16).enumerate() {
                // SAFETY: SSE2 is in the x86_64 baseline, and the unaligned
                // load reads exactly the 16 bytes of `chunk`.
                let bits = unsafe {
                    let v = _mm_loadu_si128(chunk.as_ptr().cast::<__m128i>());
                    let quote = _mm_cmpeq_epi8(v, _mm_set1_epi8(b'"' as i8));
                    let backslash = _mm_cmpeq_epi8(v, _mm_set1_epi8(b'\\' as i8));
                    // x < 0x20 (unsigned) exactly when max(x, 0x1f) == 0x1f.
                    let control = _mm_cmpeq_epi8(_mm_max_epu8(v, _mm_set1_epi8(0x1f)), _mm_set1_epi8(0x1f));
                    _mm_movemask_epi8(_mm_or_si128(_mm_or_si128(quote, backslash), control))
                };
                mask |= u64::from(bits as u16) << (16 * i);
            }
            mask
        }
        _ => b
            .get(at..)
            .unwrap_or(&[])
            .iter()
            .take(64)
            .enumerate()
            .fold(0, |m, (i, &c)| m | (u64::from(is_special(c)) << i)),
    }
}

/// Whether `c` ends a run of plain string text: `"`, `\\` or a control
/// byte (below 0x20, which JSON forbids raw in a string).
fn is_special(c: u8) -> bool {
    c == b'"' || c == b'\\' || c < 0x20
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scan(body: &str) -> Option<(JsonStr<'_>, usize)> {
        scan_string(body, 1)
    }

    /// Every special byte from `pos` on, by `Specials`, asked from each answer on.
    fn all_from(b: &[u8], pos: usize) -> Vec<usize> {
        let mut specials = Specials::new(b, pos);
        let mut found = vec![];
        let mut at = pos;
        while let Some(next) = specials.next_from(at) {
            found.push(next);
            at = next + 1;
        }
        found
    }

    #[test]
    fn specials_agree_with_a_byte_by_byte_search() {
        // Every byte value at every position of runs up to two blocks and a
        // bit, over fillers next to the boundaries (0x1f/0x20, 0x21/0x23,
        // 0x5b/0x5d, 0x7f/0x80, 0xff), from several starting points.
        for filler in [b'a', 0x20, 0x21, 0x23, 0x5b, 0x5d, 0x7f, 0x80, 0xff] {
            for len in (0..20).chain([63, 64, 65, 127, 128, 129, 140]) {
                for at in 0..len {
                    for c in 0..=255u8 {
                        let mut b = vec![filler; len];
                        b[at] = c;
                        for from in [0, 1, at.saturating_sub(1), at, (at + 1).min(len)] {
                            // (`all_from` asks in increasing order; going back is asked below.)
                            let want: Vec<usize> = (from..len).filter(|&i| is_special(b[i])).collect();
                            assert_eq!(
                                all_from(&b, from),
                                want,
                                "filler {filler:#x} len {len} at {at} byte {c:#x} from {from}"
                            );
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn specials_find_runs_of_many() {
        let mut b = vec![b'x'; 300];
        for i in (0..300).step_by(7) {
            b[i] = [b'"', b'\\', 0x01][i % 3];
        }
        let want: Vec<usize> = (0..300).filter(|&i| is_special(b[i])).collect();
        assert_eq!(all_from(&b, 0), want);
        assert_eq!(
            all_from(&b, 150),
            want.iter().copied().filter(|&i| i >= 150).collect::<Vec<_>>()
        );
        // Asked for an earlier position than the block it is on.
        let mut specials = Specials::new(&b, 200);
        assert_eq!(specials.next_from(200), Some(203));
        assert_eq!(specials.next_from(1), Some(7));
    }

    #[test]
    fn decodes_like_serde_json() {
        for body in [
            r#""plain""#,
            r#""a\nb""#,
            r#""\"quoted\" \\ \/ \b\f\r\t""#,
            r#""\u00e9\u20ac \ud83d\ude00 end""#,
            r#""""#,
            r#""\n""#,
        ] {
            let want: String = serde_json::from_str(body).unwrap();
            let (s, end) = scan(body).unwrap();
            assert_eq!(end, body.len(), "{body}");
            assert_eq!(s.decoded(), want, "{body}");
            assert_eq!(matches!(s, JsonStr::Plain(_)), !body.contains('\\'), "{body}");
        }
    }

    #[test]
    fn lone_surrogates_decode_as_the_replacement_character() {
        for (body, want) in [
            (r#""lone \ud800 high""#, "lone \u{FFFD} high"),
            (r#""\udc80""#, "\u{FFFD}"),
            (r#""\ud800\u0041""#, "\u{FFFD}A"),
            (r#""\ud800\ud800\udc00""#, "\u{FFFD}\u{10000}"),
            (r#""\udc00\ud800""#, "\u{FFFD}\u{FFFD}"),
            (r#""end \ud83d""#, "end \u{FFFD}"),
            (r#""\ud83d\ude00 \ud83d\n""#, "\u{1F600} \u{FFFD}\n"),
        ] {
            // The scanner refuses them (a ground truth must stay strict) ...
            assert!(scan(body).is_none(), "{body}");
            // ... serde_json's checks let them through, and they decode as U+FFFD.
            let text: ModelText = serde_json::from_str(body).unwrap();
            assert_eq!(text.0.decoded(), want, "{body}");
        }
    }

    #[test]
    fn model_text_is_otherwise_as_strict_as_serde_json() {
        for body in [
            "\"raw\ttab\"",
            r#""bad \x""#,
            r#""short \u12""#,
            r#""open"#,
            "3",
            "null",
            "[\"a\"]",
            "{}",
        ] {
            assert!(serde_json::from_str::<ModelText>(body).is_err(), "{body}");
        }
        let err = serde_json::from_str::<ModelText>("3").unwrap_err().to_string();
        assert!(err.contains("invalid type: integer `3`, expected a string"), "{err}");
        let err = serde_json::from_str::<ModelText>("null").unwrap_err().to_string();
        assert!(err.contains("invalid type: null, expected a string"), "{err}");
        for body in [r#""plain""#, r#""a\nb \u00e9""#] {
            let want: String = serde_json::from_str(body).unwrap();
            assert_eq!(serde_json::from_str::<ModelText>(body).unwrap().0.decoded(), want);
        }
    }

    #[test]
    fn refuses_what_serde_json_refuses() {
        for body in [
            r#""lone \ud800""#,
            r#""low \udc00""#,
            r#""bad \x""#,
            r#""short \u12""#,
            "\"raw\ttab\"",
            r#""open"#,
            r#""end\"#,
        ] {
            assert!(serde_json::from_str::<String>(body).is_err(), "{body}");
            assert!(scan(body).is_none(), "{body}");
        }
    }
}
