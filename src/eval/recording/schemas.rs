//! Each channel of a recording with its schema (the JSON Schemas in
//! `schemas/mcap/`, embedded in every file so a reader needs nothing else).

/// A channel (or, ending in `*`, a family of channels) and its schema.
#[derive(Debug, Clone, Copy)]
pub struct ChannelSpec {
    pub topic: &'static str,
    pub schema_name: &'static str,
    pub schema: &'static str,
}

const COMPRESSED_IMAGE: &str = include_str!("../../../schemas/mcap/foxglove.CompressedImage.schema.json");
const FRAME_TRANSFORM: &str = include_str!("../../../schemas/mcap/foxglove.FrameTransform.schema.json");
const SCENE_UPDATE: &str = include_str!("../../../schemas/mcap/foxglove.SceneUpdate.schema.json");
const EPISODE: &str = include_str!("../../../schemas/episode.schema.json");
const STEP: &str = include_str!("../../../schemas/mcap/pigeon.Step.schema.json");
const DECISION: &str = include_str!("../../../schemas/mcap/pigeon.Decision.schema.json");
const RESULT: &str = include_str!("../../../schemas/eval-episode.schema.json");
const OBSERVATION: &str = include_str!("../../../schemas/mcap/pigeon.Observation.schema.json");
const SESSION: &str = include_str!("../../../schemas/mcap/pigeon.Session.schema.json");

/// Every channel a recording may hold.
pub const CHANNELS: &[ChannelSpec] = &[
    ChannelSpec {
        topic: "/pigeon/episode",
        schema_name: "pigeon.Episode",
        schema: EPISODE,
    },
    ChannelSpec {
        topic: "/pigeon/step",
        schema_name: "pigeon.Step",
        schema: STEP,
    },
    ChannelSpec {
        topic: "/pigeon/decision",
        schema_name: "pigeon.Decision",
        schema: DECISION,
    },
    ChannelSpec {
        topic: "/pigeon/result",
        schema_name: "pigeon.EpisodeResult",
        schema: RESULT,
    },
    ChannelSpec {
        topic: "/pigeon/observation",
        schema_name: "pigeon.Observation",
        schema: OBSERVATION,
    },
    ChannelSpec {
        topic: "/pigeon/session",
        schema_name: "pigeon.Session",
        schema: SESSION,
    },
    ChannelSpec {
        topic: "/camera/rgb",
        schema_name: "foxglove.CompressedImage",
        schema: COMPRESSED_IMAGE,
    },
    ChannelSpec {
        topic: "/camera/depth",
        schema_name: "foxglove.CompressedImage",
        schema: COMPRESSED_IMAGE,
    },
    ChannelSpec {
        topic: "/decision/image_*",
        schema_name: "foxglove.CompressedImage",
        schema: COMPRESSED_IMAGE,
    },
    ChannelSpec {
        topic: "/agent/map",
        schema_name: "foxglove.CompressedImage",
        schema: COMPRESSED_IMAGE,
    },
    ChannelSpec {
        topic: "/tf",
        schema_name: "foxglove.FrameTransform",
        schema: FRAME_TRANSFORM,
    },
    ChannelSpec {
        topic: "/scene",
        schema_name: "foxglove.SceneUpdate",
        schema: SCENE_UPDATE,
    },
];

/// The spec of `topic`, `None` for a topic recordings do not have.
pub fn spec_of(topic: &str) -> Option<&'static ChannelSpec> {
    CHANNELS.iter().find(|c| match c.topic.strip_suffix('*') {
        Some(prefix) => topic.starts_with(prefix),
        None => c.topic == topic,
    })
}
