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
        while let Some(off) = find_quote_or_backslash(&b[pos..]) {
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
/// not a valid JSON string (bad or lone-surrogate escape, unterminated, or a
/// raw control byte when `check_controls`; `text` is already valid UTF-8).
pub fn scan_string(text: &str, start: usize, check_controls: bool) -> Option<(JsonStr<'_>, usize)> {
    let b = text.as_bytes();
    let mut pos = start;
    let mut escaped = false;
    loop {
        let off = find_quote_or_backslash(b.get(pos..)?)?;
        if check_controls && has_control(&b[pos..pos + off]) {
            return None;
        }
        pos += off;
        if b[pos] == b'"' {
            let contents = text.get(start..pos)?;
            let s = if escaped { JsonStr::Escaped(Escaped(contents)) } else { JsonStr::Plain(contents) };
            return Some((s, pos + 1));
        }
        escaped = true;
        let (_, len) = escape_at(&b[pos + 1..])?;
        pos += 1 + len;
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

/// The first `"` or `\\` in `b`.
///
/// Runs between escapes are short (a response has a newline every ~70
/// bytes, a ground truth an escaped quote every few), too short for
/// `memchr2`'s set-up to pay off, so this tests 16 bytes at a time with
/// SSE2 (part of every x86_64 CPU), inline; elsewhere 8 at a time in a `u64`.
fn find_quote_or_backslash(b: &[u8]) -> Option<usize> {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{__m128i, _mm_cmpeq_epi8, _mm_loadu_si128, _mm_movemask_epi8, _mm_or_si128, _mm_set1_epi8};
        let mut chunks = b.chunks_exact(16);
        let mut offset = 0;
        for chunk in &mut chunks {
            // SAFETY: SSE2 is in the x86_64 baseline, and the unaligned load
            // reads exactly the 16 bytes of `chunk`.
            let mask = unsafe {
                let v = _mm_loadu_si128(chunk.as_ptr().cast::<__m128i>());
                let quote = _mm_cmpeq_epi8(v, _mm_set1_epi8(b'"' as i8));
                let backslash = _mm_cmpeq_epi8(v, _mm_set1_epi8(b'\\' as i8));
                _mm_movemask_epi8(_mm_or_si128(quote, backslash))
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

/// [`find_quote_or_backslash`] 8 bytes at a time in a `u64` (SWAR): a byte
/// of `x ^ splat(c)` is zero where `x` has `c`, and [`zero_bytes`] marks
/// the lowest zero byte exactly (borrows only create false positives above
/// it), so the lowest set bit of the two tests ORed is the answer.
fn find_in_words(b: &[u8]) -> Option<usize> {
    let mut chunks = b.chunks_exact(8);
    let mut offset = 0;
    for chunk in &mut chunks {
        let x = u64::from_le_bytes(chunk.try_into().unwrap_or([0; 8]));
        let found = zero_bytes(x ^ QUOTES) | zero_bytes(x ^ BACKSLASHES);
        if found != 0 {
            return Some(offset + (found.trailing_zeros() / 8) as usize);
        }
        offset += 8;
    }
    chunks.remainder().iter().position(|&c| c == b'"' || c == b'\\').map(|p| offset + p)
}

const ONES: u64 = 0x0101_0101_0101_0101;
const HIGHS: u64 = 0x8080_8080_8080_8080;
const QUOTES: u64 = ONES * b'"' as u64;
const BACKSLASHES: u64 = ONES * b'\\' as u64;

/// The top bit of each zero byte of `v`, exact for the lowest one.
fn zero_bytes(v: u64) -> u64 {
    v.wrapping_sub(ONES) & !v & HIGHS
}

/// Whether `b` holds a control byte (which JSON forbids raw in a string).
pub fn has_control(b: &[u8]) -> bool {
    // A fold per chunk rather than `any` so that the compiler vectorizes it.
    b.chunks(4096).any(|chunk| chunk.iter().fold(false, |found, &x| found | (x < 0x20)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scan(body: &str) -> Option<(JsonStr<'_>, usize)> {
        scan_string(body, 1, true)
    }

    #[test]
    fn finds_every_position_of_quote_and_backslash() {
        for len in 0..40 {
            for at in 0..len {
                for c in [b'"', b'\\'] {
                    let mut b = vec![b'a'; len];
                    b[at] = c;
                    assert_eq!(find_quote_or_backslash(&b), Some(at), "len {len} at {at}");
                    // Bytes that differ from the targets by one bit or a borrow.
                    b[at] = c ^ 1;
                    assert_eq!(find_quote_or_backslash(&b), None);
                }
            }
        }
        let mut b = vec![0x21u8, 0x23, 0x5b, 0x5d, 0x00, 0xff, 0x80, 0x22];
        assert_eq!(find_quote_or_backslash(&b), Some(7));
        b[7] = 0x01;
        assert_eq!(find_quote_or_backslash(&b), None);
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
