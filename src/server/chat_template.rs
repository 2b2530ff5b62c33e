//! Cutting the model's response out of an OpenRLHF `query`.
//!
//! OpenRLHF sends the whole decoded sequence (prompt + response, special tokens
//! kept, image placeholders expanded), so the prompt is not a verbatim prefix of
//! the query for a VLM. The response starts after the *last* assistant header of
//! the chat template, and ends before the end-of-turn / end-of-text tokens.

use serde::Deserialize;

/// Assistant headers of the chat templates pigeon recognises out of the box:
/// ChatML (Qwen2/2.5/3, Qwen2.5-VL), Llama 3, Gemma, DeepSeek, Mistral/Llama 2.
pub const DEFAULT_ASSISTANT_HEADERS: &[&str] = &[
    "<|im_start|>assistant\n",
    "<|start_header_id|>assistant<|end_header_id|>\n\n",
    "<start_of_turn>model\n",
    "<｜Assistant｜>",
    "[/INST]",
];

/// End-of-turn and end-of-text tokens stripped from the end of a response
/// (repeatedly, with whitespace between them).
pub const DEFAULT_STOP_TOKENS: &[&str] = &[
    "<|im_end|>",
    "<|endoftext|>",
    "<|eot_id|>",
    "<|end_of_text|>",
    "<end_of_turn>",
    "<｜end▁of▁sentence｜>",
    "</s>",
];

/// How to find the response inside an OpenRLHF query: the `[openrlhf]` table
/// of the server configuration.
#[derive(Debug, Clone, Deserialize, PartialEq, Eq)]
#[serde(default, deny_unknown_fields)]
pub struct ChatTemplate {
    /// Literal strings that open the assistant's turn; the response starts
    /// after the last occurrence of any of them.
    pub assistant_headers: Vec<String>,
    /// Literal tokens removed from the end of the response.
    pub stop_tokens: Vec<String>,
}

impl Default for ChatTemplate {
    fn default() -> Self {
        Self {
            assistant_headers: DEFAULT_ASSISTANT_HEADERS.iter().map(|s| s.to_string()).collect(),
            stop_tokens: DEFAULT_STOP_TOKENS.iter().map(|s| s.to_string()).collect(),
        }
    }
}

impl ChatTemplate {
    /// The model's response inside `query`.
    ///
    /// Order of preference: after the last assistant header; else after
    /// `prompt` when the query starts with it (text-only models without a
    /// known template); else the whole query. Trailing stop tokens and
    /// surrounding whitespace are removed. Never fails: a query without any header is
    /// scored as it is.
    pub fn extract_response<'q>(&self, query: &'q str, prompt: Option<&str>) -> &'q str {
        let start = self
            .assistant_headers
            .iter()
            .filter(|h| !h.is_empty())
            .filter_map(|h| query.rfind(h.as_str()).map(|at| at + h.len()))
            .max();
        let body = match (start, prompt) {
            (Some(at), _) => &query[at..],
            (None, Some(p)) if !p.is_empty() && query.starts_with(p) => &query[p.len()..],
            _ => query,
        };
        self.strip_stop_tokens(body).trim_start()
    }

    fn strip_stop_tokens<'r>(&self, mut text: &'r str) -> &'r str {
        loop {
            let trimmed = text.trim_end();
            let stripped = self
                .stop_tokens
                .iter()
                .filter(|t| !t.is_empty())
                .find_map(|t| trimmed.strip_suffix(t.as_str()));
            match stripped {
                Some(rest) => text = rest,
                None => return trimmed,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn qwen_vl_query_with_image_pads_cuts_after_last_header() {
        let query = "<|im_start|>system\nYou are a helpful assistant.<|im_end|>\n<|im_start|>user\n<|vision_start|><|image_pad|><|image_pad|><|vision_end|>Pick a marker.<|im_end|>\n<|im_start|>assistant\n<think>a</think><answer>2</answer><|im_end|>\n<|endoftext|>";
        let t = ChatTemplate::default();
        assert_eq!(
            t.extract_response(query, Some("unrelated")),
            "<think>a</think><answer>2</answer>"
        );
    }

    #[test]
    fn multi_turn_uses_the_last_assistant_turn() {
        let query =
            "<|im_start|>assistant\nold<|im_end|>\n<|im_start|>user\nq<|im_end|>\n<|im_start|>assistant\nnew<|im_end|>";
        assert_eq!(ChatTemplate::default().extract_response(query, None), "new");
    }

    #[test]
    fn llama3_header_is_recognised() {
        let query = "<|start_header_id|>user<|end_header_id|>\n\nhi<|eot_id|><|start_header_id|>assistant<|end_header_id|>\n\n<answer>1</answer><|eot_id|>";
        assert_eq!(
            ChatTemplate::default().extract_response(query, None),
            "<answer>1</answer>"
        );
    }

    #[test]
    fn falls_back_to_prompt_prefix_then_whole_query() {
        let t = ChatTemplate::default();
        assert_eq!(
            t.extract_response("Question? <answer>3</answer></s>", Some("Question?")),
            "<answer>3</answer>"
        );
        assert_eq!(t.extract_response("just text", Some("other")), "just text");
        assert_eq!(t.extract_response("", None), "");
    }

    #[test]
    fn configured_headers_replace_defaults() {
        let t = ChatTemplate {
            assistant_headers: vec!["### Assistant:".into()],
            stop_tokens: vec!["<END>".into()],
        };
        assert_eq!(
            t.extract_response("### User: x ### Assistant: y <END> <END>", None),
            "y"
        );
    }
}
