//! The chat-completions request of one decision: the prompt cut at its
//! `<image>` tags, each image as a base64 data URL (PNG or JPEG, as the
//! config says) in its tag's place, so the model reads "View 1: [image]"
//! exactly where the prompt says; with `logprobs` on, the request also asks
//! for each token's top alternatives (the report's entropy).

use base64::Engine;
use image::RgbImage;
use serde_json::{Value, json};

use super::config::VlmConfig;
use crate::agent::Decision;
use crate::agent::prompts::IMAGE_TAG;

/// The request body for `decision`.
pub fn chat_body(config: &VlmConfig, decision: &Decision) -> anyhow::Result<Value> {
    let parts = decision
        .images
        .iter()
        .map(|img| image_part(img, config))
        .collect::<anyhow::Result<Vec<Value>>>()?;
    Ok(body(config, &decision.prompt, parts))
}

/// The request body for a prompt whose images are already files (a corpus
/// row's stored JPEGs or PNGs, sent as they are, each as a data URL of its
/// own type): `pigeon eval offline`.
pub fn chat_body_encoded(config: &VlmConfig, prompt: &str, images: &[&[u8]]) -> anyhow::Result<Value> {
    let parts = images
        .iter()
        .enumerate()
        .map(|(k, bytes)| {
            let mime = match bytes {
                [0xff, 0xd8, ..] => "image/jpeg",
                [0x89, b'P', b'N', b'G', ..] => "image/png",
                _ => anyhow::bail!("image {}: neither JPEG nor PNG", k + 1),
            };
            Ok(data_url_part(mime, bytes))
        })
        .collect::<anyhow::Result<Vec<Value>>>()?;
    Ok(body(config, prompt, parts))
}

/// The prompt cut at its tags, each image part in its tag's place.
fn body(config: &VlmConfig, prompt: &str, image_parts: Vec<Value>) -> Value {
    let mut content = Vec::new();
    let mut images = image_parts.into_iter();
    let mut pieces = prompt.split(IMAGE_TAG).peekable();
    while let Some(text) = pieces.next() {
        if !text.is_empty() {
            content.push(json!({"type": "text", "text": text}));
        }
        if pieces.peek().is_some()
            && let Some(img) = images.next()
        {
            content.push(img);
        }
    }
    // the agent writes one tag per image; should a custom template not, the
    // model still gets every image, after the text
    content.extend(images);
    let mut body = json!({
        "model": config.model,
        "messages": [{"role": "user", "content": content}],
        "temperature": config.temperature,
        "max_tokens": config.max_tokens,
        "stream": false,
    });
    if config.logprobs {
        body["logprobs"] = json!(true);
        body["top_logprobs"] = json!(config.top_logprobs);
    }
    body
}

fn data_url_part(mime: &str, bytes: &[u8]) -> Value {
    let data = base64::engine::general_purpose::STANDARD.encode(bytes);
    json!({"type": "image_url", "image_url": {"url": format!("data:{mime};base64,{data}")}})
}

fn image_part(img: &RgbImage, config: &VlmConfig) -> anyhow::Result<Value> {
    let bytes = crate::codec::encode(img, &config.image_options())?;
    Ok(data_url_part(config.image_encoding.mime(), &bytes))
}
