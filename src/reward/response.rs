//! Lenient reading of a model response's structure: where the reasoning and
//! answer blocks are, whether the format is exact, and which text holds the
//! answer. One pass over the bytes, no allocation; any text is accepted.
//!
//! A tag is `<` name `>` or `<` `/` name `>` with optional whitespace after
//! `<`, around `/` and before `>` (Qwen2.5-VL writes `< answer >`; EasyR1's
//! math reward normalises the same spacing), the name compared ASCII
//! case-insensitively with the configured tag names. Other `<...>` text is
//! plain text.

use super::config::is_tag_name_byte;

/// What scoring needs from the response's structure.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Structure<'a> {
    /// Exactly one reasoning block then one answer block, with only
    /// whitespace before, between and after them.
    pub format_ok: bool,
    /// The text the answer is read from (see [`read_structure`]).
    pub answer_text: &'a str,
}

/// The four tags in the order an exactly formatted response has them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Tag {
    ThinkOpen = 0,
    ThinkClose = 1,
    AnswerOpen = 2,
    AnswerClose = 3,
}

/// Whitespace allowed in tags and between blocks (ASCII only, so the Python
/// reference scorer agrees byte for byte).
pub(crate) fn is_space(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\n' | b'\r' | 0x0b | 0x0c)
}

fn all_space(bytes: &[u8]) -> bool {
    bytes.iter().all(|&b| is_space(b))
}

/// Find the blocks of `response` with tags named `think` and `answer`.
///
/// The answer text is, in order of preference:
/// 1. after the last opening answer tag, up to the next closing answer tag
///    (or the end of the response, when it was cut off);
/// 2. with no opening answer tag: after the last closing reasoning tag (or
///    from the start) up to the next closing answer tag (or the end).
pub(crate) fn read_structure<'a>(response: &'a str, think: &str, answer: &str) -> Structure<'a> {
    let bytes = response.as_bytes();
    let mut format_ok = true;
    let mut events = 0usize;
    let mut prev_end = 0usize;
    let mut answer_open: Option<usize> = None;
    let mut answer_close: Option<usize> = None;
    let mut after_think = 0usize;
    let mut fallback_close: Option<usize> = None;

    let mut pos = 0usize;
    // memchr's SIMD search: a response is ~1.4 KB with a handful of `<`.
    while let Some(off) = memchr::memchr(b'<', &bytes[pos..]) {
        let start = pos + off;
        let Some((tag, end)) = tag_at(bytes, start, think.as_bytes(), answer.as_bytes()) else {
            pos = start + 1;
            continue;
        };
        if format_ok {
            let gap_must_be_space = matches!(tag, Tag::ThinkOpen | Tag::AnswerOpen);
            if events != tag as usize || (gap_must_be_space && !all_space(&bytes[prev_end..start])) {
                format_ok = false;
            }
        }
        events += 1;
        prev_end = end;
        match tag {
            Tag::AnswerOpen => {
                answer_open = Some(end);
                answer_close = None;
            }
            Tag::AnswerClose => {
                if answer_open.is_some() && answer_close.is_none() {
                    answer_close = Some(start);
                }
                if fallback_close.is_none() {
                    fallback_close = Some(start);
                }
            }
            Tag::ThinkClose => {
                after_think = end;
                fallback_close = None;
            }
            Tag::ThinkOpen => {}
        }
        pos = end;
    }
    format_ok = format_ok && events == 4 && all_space(&bytes[prev_end..]);
    let answer_text = match answer_open {
        Some(open) => &response[open..answer_close.unwrap_or(response.len())],
        None => &response[after_think..fallback_close.unwrap_or(response.len())],
    };
    Structure { format_ok, answer_text }
}

/// The tag starting at `bytes[start] == b'<'`, and the index just past its `>`.
fn tag_at(bytes: &[u8], start: usize, think: &[u8], answer: &[u8]) -> Option<(Tag, usize)> {
    let skip_space = |mut i: usize| {
        while i < bytes.len() && is_space(bytes[i]) {
            i += 1;
        }
        i
    };
    let mut i = skip_space(start + 1);
    let closing = bytes.get(i) == Some(&b'/');
    if closing {
        i = skip_space(i + 1);
    }
    let name_start = i;
    while i < bytes.len() && is_tag_name_byte(bytes[i]) {
        i += 1;
    }
    let name = &bytes[name_start..i];
    i = skip_space(i);
    if name.is_empty() || bytes.get(i) != Some(&b'>') {
        return None;
    }
    let tag = if name.eq_ignore_ascii_case(think) {
        if closing { Tag::ThinkClose } else { Tag::ThinkOpen }
    } else if name.eq_ignore_ascii_case(answer) {
        if closing { Tag::AnswerClose } else { Tag::AnswerOpen }
    } else {
        return None;
    };
    Some((tag, i + 1))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(s: &str) -> Structure<'_> {
        read_structure(s, "think", "answer")
    }

    #[test]
    fn exact_format() {
        let s = read(" <think>x < y</think>\n<answer> 3 </answer>\n");
        assert!(s.format_ok);
        assert_eq!(s.answer_text, " 3 ");
    }

    #[test]
    fn qwen_spacing_and_case() {
        let s = read("< think >a< / think >< Answer >2</ANSWER >");
        assert!(s.format_ok);
        assert_eq!(s.answer_text, "2");
    }

    #[test]
    fn text_outside_blocks_breaks_format() {
        assert!(!read("hi<think>a</think><answer>2</answer>").format_ok);
        assert!(!read("<think>a</think>so<answer>2</answer>").format_ok);
        assert!(!read("<think>a</think><answer>2</answer>.").format_ok);
    }

    #[test]
    fn several_answers_use_the_last() {
        let s = read("<think>a</think><answer>2</answer><answer>5</answer>");
        assert!(!s.format_ok);
        assert_eq!(s.answer_text, "5");
    }

    #[test]
    fn fallbacks() {
        assert_eq!(read("<think>a</think> Marker 3.").answer_text, " Marker 3.");
        assert_eq!(read("<think>a</think><answer>4").answer_text, "4");
        assert_eq!(read("<think>a</think>4</answer>").answer_text, "4");
        assert_eq!(read("7").answer_text, "7");
        assert_eq!(read("").answer_text, "");
        assert_eq!(read("<").answer_text, "<");
        assert_eq!(read("< /").answer_text, "< /");
    }
}
