//! Lenient reading of the answer text itself: "3", "Marker 3.", "**3**",
//! "Answer: True", "yes", "Stair: down". The text is split into words at separators (ASCII
//! punctuation, whitespace and a short fixed list of non-ASCII punctuation
//! and spaces); it is readable when it holds exactly one value word, preceded
//! only by filler words such as "marker" or "answer". Anything else (two
//! numbers, prose, a word we do not know) is unreadable and scores 0, so a
//! model cannot hedge by naming several answers.

use super::answer::StairWay;

/// The one value an answer text holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Value {
    /// An integer; `negative` for `-3`. `magnitude` saturates at `u64::MAX`
    /// (which no marker id reaches).
    Number { negative: bool, magnitude: u64 },
    /// True / yes.
    Yes,
    /// False / no.
    No,
    /// Unconfirmed / uncertain / unsure.
    Unconfirmed,
    /// Outdoor / outdoors / outside.
    Outdoor,
    /// Up / down / none (stair_type).
    Stair(StairWay),
}

/// Words that may precede the value ("Final answer: Marker 3").
const FILLER: [&str; 12] = [
    "final",
    "answer",
    "the",
    "is",
    "marker",
    "poi",
    "frontier",
    "candidate",
    "option",
    "choice",
    "stair",
    "id",
];

/// Non-ASCII characters that separate words like ASCII punctuation does:
/// no-break and typographic spaces, dashes, curly quotes, ellipsis, CJK and
/// full-width punctuation, the byte-order mark.
const NON_ASCII_SEPARATORS: [char; 27] = [
    '\u{00A0}', '\u{2000}', '\u{2001}', '\u{2002}', '\u{2003}', '\u{2004}', '\u{2005}', '\u{2006}', '\u{2007}',
    '\u{2008}', '\u{2009}', '\u{200A}', '\u{200B}', '\u{2013}', '\u{2014}', '\u{2018}', '\u{2019}', '\u{201C}',
    '\u{201D}', '\u{2026}', '\u{3000}', '\u{3001}', '\u{3002}', '\u{FF0C}', '\u{FF1A}', '\u{FF0E}', '\u{FEFF}',
];

fn is_separator(c: char) -> bool {
    if c.is_ascii() {
        !c.is_ascii_alphanumeric()
    } else {
        NON_ASCII_SEPARATORS.contains(&c)
    }
}

/// The single value of `text`, or `None` when it cannot be read.
pub(crate) fn read_value(text: &str) -> Option<Value> {
    let mut value = None;
    let mut word_start: Option<usize> = None;
    // Iterate with one extra separator at the end so the last word closes.
    for (i, c) in text.char_indices().chain(std::iter::once((text.len(), ' '))) {
        if !is_separator(c) {
            word_start.get_or_insert(i);
            continue;
        }
        let Some(start) = word_start.take() else {
            continue;
        };
        match classify(text, start, i) {
            Word::Filler if value.is_none() => {}
            Word::Value(v) if value.is_none() => value = Some(v),
            _ => return None,
        }
    }
    value
}

enum Word {
    Filler,
    Value(Value),
    Other,
}

fn classify(text: &str, start: usize, end: usize) -> Word {
    let word = &text[start..end];
    if word.bytes().all(|b| b.is_ascii_digit()) {
        let magnitude = word.bytes().fold(0u64, |acc, b| {
            acc.saturating_mul(10).saturating_add(u64::from(b - b'0'))
        });
        return Word::Value(Value::Number {
            negative: has_minus_sign(text, start),
            magnitude,
        });
    }
    if !word.is_ascii() || word.len() > 11 {
        return Word::Other;
    }
    let mut lower = [0u8; 11];
    let lower = &mut lower[..word.len()];
    lower.copy_from_slice(word.as_bytes());
    lower.make_ascii_lowercase();
    let value = match &*lower {
        b"true" | b"yes" => Value::Yes,
        b"false" | b"no" => Value::No,
        b"unconfirmed" | b"uncertain" | b"unsure" => Value::Unconfirmed,
        b"outdoor" | b"outdoors" | b"outside" => Value::Outdoor,
        b"up" => Value::Stair(StairWay::Up),
        b"down" => Value::Stair(StairWay::Down),
        b"none" => Value::Stair(StairWay::NotStair),
        other if FILLER.iter().any(|f| f.as_bytes() == other) => return Word::Filler,
        _ => return Word::Other,
    };
    Word::Value(value)
}

/// A number is negative when a `-` directly precedes it and that `-` starts
/// the text or follows a separator ("-3", "Marker -3"; not "Marker-3").
fn has_minus_sign(text: &str, start: usize) -> bool {
    if start == 0 || text.as_bytes()[start - 1] != b'-' {
        return false;
    }
    text[..start - 1].chars().next_back().is_none_or(is_separator)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn num(n: u64) -> Option<Value> {
        Some(Value::Number {
            negative: false,
            magnitude: n,
        })
    }

    #[test]
    fn decorated_numbers() {
        for text in [
            "3",
            " 3 ",
            "Marker 3.",
            "**3**",
            "`3`",
            "Final answer: Marker #3",
            "(3)",
            "3\u{3002}",
        ] {
            assert_eq!(read_value(text), num(3), "{text:?}");
        }
        assert_eq!(read_value("007"), num(7));
        assert_eq!(read_value("99999999999999999999999"), num(u64::MAX));
    }

    #[test]
    fn signs() {
        let neg = Some(Value::Number {
            negative: true,
            magnitude: 2,
        });
        assert_eq!(read_value("-2"), neg);
        assert_eq!(read_value("Marker -2"), neg);
        assert_eq!(read_value("Marker-2"), num(2));
    }

    #[test]
    fn words() {
        assert_eq!(read_value("True."), Some(Value::Yes));
        assert_eq!(read_value("no"), Some(Value::No));
        assert_eq!(read_value("The answer is Unconfirmed"), Some(Value::Unconfirmed));
        assert_eq!(read_value("OUTDOOR"), Some(Value::Outdoor));
        assert_eq!(read_value("Up."), Some(Value::Stair(StairWay::Up)));
        assert_eq!(read_value("Stair: DOWN"), Some(Value::Stair(StairWay::Down)));
        assert_eq!(read_value("**none**"), Some(Value::Stair(StairWay::NotStair)));
    }

    #[test]
    fn unreadable() {
        for text in [
            "",
            "   ",
            "3 or 4",
            "3.5",
            "I choose 3",
            "3 marker",
            "３",
            "truee",
            "yes no",
            "marker",
            "up down",
            "upstairs",
            "none of them",
        ] {
            assert_eq!(read_value(text), None, "{text:?}");
        }
    }
}
