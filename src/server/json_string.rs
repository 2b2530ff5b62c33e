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
/// quotes, escapes checked but not decoded. Only [`scan_string`] makes one,
/// so decoding cannot fail.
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
    /// The string as written, escapes included.
    pub fn raw(&self) -> &'a str {
        self.0
    }

    /// Append the decoded text to `out`.
    pub fn decode_into(&self, out: &mut String) {
        let b = self.0.as_bytes();
        let mut pos = 0;
        while let Some(off) = find_special(&b[pos..]) {
            out.push_str(self.0.get(pos..pos + off).unwrap_or(""));
            let Some((c, len)) = escape_at(&b[pos + off + 1..]) else {
                // Unreachable for a scanned string; stop rather than guess.
                return;
            };
            out.push(c);
            pos += off + 1 + len;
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

/// Scan the string whose opening quote is at `text[start - 1]`: its
/// contents and the index just past its closing quote, or `None` if it is
/// not a valid JSON string (a bad or lone-surrogate escape, a raw control
/// byte, or no end; `text` is already valid UTF-8).
pub fn scan_string(text: &str, start: usize) -> Option<(JsonStr<'_>, usize)> {
    let b = text.as_bytes();
    let mut pos = start;
    let mut escaped = false;
    loop {
        pos += find_special(b.get(pos..)?)?;
        match b[pos] {
            b'"' => {
                let contents = text.get(start..pos)?;
                let s = if escaped { JsonStr::Escaped(Escaped(contents)) } else { JsonStr::Plain(contents) };
                return Some((s, pos + 1));
            }
            b'\\' => {
                escaped = true;
                let (_, len) = escape_at(&b[pos + 1..])?;
                pos += 1 + len;
            }
            _ => return None,
        }
    }
}

/// The escape whose backslash was just before `b[0]`: the character it
/// stands for and how many bytes after the backslash it takes. Lone
/// surrogates are refused, as serde_json refuses them.
fn escape_at(b: &[u8]) -> Option<(char, usize)> {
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
            return match first {
                0xD800..=0xDBFF => {
                    if b.get(5..7)? != b"\\u" {
                        return None;
                    }
                    let low = hex4(b.get(7..11)?)?;
                    if !(0xDC00..=0xDFFF).contains(&low) {
                        return None;
                    }
                    Some((char::from_u32(0x10000 + ((first - 0xD800) << 10) + (low - 0xDC00))?, 11))
                }
                0xDC00..=0xDFFF => None,
                _ => Some((char::from_u32(first)?, 5)),
            };
        }
        _ => return None,
    };
    Some((c, 1))
}

fn hex4(digits: &[u8]) -> Option<u32> {
    digits.iter().try_fold(0, |code, &d| Some(code * 16 + (d as char).to_digit(16)?))
}

/// The first byte of `b` that ends a run of plain string text: `"`, `\\`
/// or a control byte (below 0x20, which JSON forbids raw in a string).
///
/// Runs between escapes are short (a response has a newline every ~70
/// bytes, a ground truth an escaped quote every few), too short for
/// `memchr2`'s set-up to pay off, so this tests 16 bytes at a time with
/// SSE2 (part of every x86_64 CPU), inline; elsewhere 8 at a time in a `u64`.
fn find_special(b: &[u8]) -> Option<usize> {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{
            __m128i, _mm_cmpeq_epi8, _mm_loadu_si128, _mm_max_epu8, _mm_movemask_epi8, _mm_or_si128, _mm_set1_epi8,
        };
        let mut chunks = b.chunks_exact(16);
        let mut offset = 0;
        for chunk in &mut chunks {
            // SAFETY: SSE2 is in the x86_64 baseline, and the unaligned load
            // reads exactly the 16 bytes of `chunk`.
            let mask = unsafe {
                let v = _mm_loadu_si128(chunk.as_ptr().cast::<__m128i>());
                let quote = _mm_cmpeq_epi8(v, _mm_set1_epi8(b'"' as i8));
                let backslash = _mm_cmpeq_epi8(v, _mm_set1_epi8(b'\\' as i8));
                // x < 0x20 unsigned  <=>  max(x, 0x1f) == 0x1f
                let control = _mm_cmpeq_epi8(_mm_max_epu8(v, _mm_set1_epi8(0x1f)), _mm_set1_epi8(0x1f));
                _mm_movemask_epi8(_mm_or_si128(_mm_or_si128(quote, backslash), control))
            };
            if mask != 0 {
                return Some(offset + mask.trailing_zeros() as usize);
            }
            offset += 16;
        }
        find_in_words(chunks.remainder()).map(|p| offset + p)
    }
    #[cfg(not(target_arch = "x86_64"))]
    find_in_words(b)
}

/// [`find_special`] 8 bytes at a time in a `u64` (SWAR): `(v - splat(n)) &
/// !v & 0x80..` marks the lowest byte of `v` below `n` exactly (n <= 0x80;
/// borrows only create false positives above it), and a byte of `x ^
/// splat(c)` is zero where `x` has `c`; the lowest mark of the three tests
/// ORed is the answer.
fn find_in_words(b: &[u8]) -> Option<usize> {
    let mut chunks = b.chunks_exact(8);
    let mut offset = 0;
    for chunk in &mut chunks {
        let x = u64::from_le_bytes(chunk.try_into().unwrap_or([0; 8]));
        let found = below(x ^ QUOTES, 1) | below(x ^ BACKSLASHES, 1) | below(x, 0x20);
        if found != 0 {
            return Some(offset + (found.trailing_zeros() / 8) as usize);
        }
        offset += 8;
    }
    chunks.remainder().iter().position(|&c| is_special(c)).map(|p| offset + p)
}

fn is_special(c: u8) -> bool {
    c == b'"' || c == b'\\' || c < 0x20
}

const ONES: u64 = 0x0101_0101_0101_0101;
const HIGHS: u64 = 0x8080_8080_8080_8080;
const QUOTES: u64 = ONES * b'"' as u64;
const BACKSLASHES: u64 = ONES * b'\\' as u64;

/// The top bit of each byte of `v` below `n`, exact for the lowest one.
fn below(v: u64, n: u8) -> u64 {
    v.wrapping_sub(ONES * n as u64) & !v & HIGHS
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scan(body: &str) -> Option<(JsonStr<'_>, usize)> {
        scan_string(body, 1)
    }

    #[test]
    fn finders_agree_with_a_byte_by_byte_search() {
        // Every byte value at every position of short runs, over fillers
        // next to the boundaries (0x1f/0x20, 0x21/0x23, 0x5b/0x5d, 0x7f/0x80, 0xff).
        for filler in [b'a', 0x20, 0x21, 0x23, 0x5b, 0x5d, 0x7f, 0x80, 0xff] {
            for len in 0..40 {
                for at in 0..len {
                    for c in 0..=255u8 {
                        let mut b = vec![filler; len];
                        b[at] = c;
                        let want = b.iter().position(|&x| is_special(x));
                        assert_eq!(find_special(&b), want, "filler {filler:#x} len {len} at {at} byte {c:#x}");
                        assert_eq!(find_in_words(&b), want, "filler {filler:#x} len {len} at {at} byte {c:#x}");
                    }
                }
            }
        }
    }

    #[test]
    fn finders_take_the_first_of_several() {
        let b = b"abcdefghij\\klmnop\"\x01";
        assert_eq!(find_special(b), Some(10));
        assert_eq!(find_in_words(b), Some(10));
        let b = b"0123456789abcdef0123\x1f\"";
        assert_eq!(find_special(b), Some(20));
        assert_eq!(find_in_words(b), Some(20));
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
    fn refuses_what_serde_json_refuses() {
        for body in [r#""lone \ud800""#, r#""low \udc00""#, r#""bad \x""#, r#""short \u12""#, "\"raw\ttab\"", r#""open"#, r#""end\"#] {
            assert!(serde_json::from_str::<String>(body).is_err(), "{body}");
            assert!(scan(body).is_none(), "{body}");
        }
    }
}
