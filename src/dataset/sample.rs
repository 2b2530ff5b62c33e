//! One decision sample as the writer takes it (docs/rewards.md): the views the policy
//! saw, the prompt it was asked, and the verifiable target.
//!
//! The collector builds a [`Sample`] per decision; [`Sample::encode`] checks
//! it and compresses its images (the costly part, so collector threads can do
//! it in parallel), and the shard writer takes the resulting
//! [`EncodedSample`] in order.

use image::RgbImage;
use serde::{Deserialize, Serialize};

use super::error::DatasetError;
use super::images::{EncodedImage, ImageOptions, RecentImages, image_path};
use crate::reward::answer::{Answer, Task, parse_answer};

/// The placeholder EasyR1 and verl replace by one image each, in order.
pub const IMAGE_TAG: &str = "<image>";

/// Which split a sample belongs to. Splits are by scene (docs/dataset.md): every
/// sample of a scene lands in the same split.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Split {
    Train,
    Val,
}

impl Split {
    /// Both splits, train first.
    pub const ALL: [Split; 2] = [Split::Train, Split::Val];

    /// The split's name, which is also its folder under the corpus root.
    pub fn as_str(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Val => "val",
        }
    }

    /// The split with this folder name.
    pub fn from_name(name: &str) -> Option<Split> {
        Split::ALL.into_iter().find(|s| s.as_str() == name)
    }
}

impl std::fmt::Display for Split {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One decision the agent asked of its policy, with its target.
#[derive(Debug, Clone)]
pub struct Sample {
    /// Unique within the corpus and stable across runs; see [`sample_id`].
    pub sample_id: String,
    /// The kind of decision; must equal the answer's `task`.
    pub task: Task,
    pub scene_id: String,
    pub episode_id: String,
    /// The agent's step at which the decision was asked.
    pub step: u32,
    /// Goal category name (e.g. `tv_monitor`).
    pub goal: String,
    /// The question, with one [`IMAGE_TAG`] per entry of `images`, in order.
    pub prompt: String,
    /// The target document, `Answer::to_json()` (docs/rewards.md).
    pub answer: String,
    /// The views, in the order their tags appear in `prompt`.
    pub images: Vec<RgbImage>,
    /// What a checker needs beyond the answer (candidate points, d_goal,
    /// greedy probability, ...); must be a JSON object.
    pub meta: serde_json::Value,
    pub split: Split,
}

/// The id the collector gives a sample: `{episode_id}_s{step:03}_{task}`
/// for the first decision of `task` at `step`, and `..._{task}_{n}` for the
/// n-th (`repeat` = n - 1 >= 1): an agent can ask the same task twice in one
/// step (two suspect objects, or a frontier picked and found reached at once).
pub fn sample_id(episode_id: &str, step: u32, task: Task, repeat: u32) -> String {
    if repeat == 0 {
        format!("{episode_id}_s{step:03}_{task}")
    } else {
        format!("{episode_id}_s{step:03}_{task}_{}", repeat + 1)
    }
}

/// A checked sample whose images are compressed, ready for a shard.
#[derive(Debug, Clone)]
pub struct EncodedSample {
    pub sample_id: String,
    pub task: Task,
    pub scene_id: String,
    pub episode_id: String,
    pub step: u32,
    pub goal: String,
    pub prompt: String,
    pub answer: String,
    /// Compressed images with their informative names.
    pub images: Vec<EncodedImage>,
    /// `meta` as compact JSON text.
    pub meta: String,
    pub split: Split,
    /// The parsed answer, kept for the corpus statistics.
    pub(crate) target: Answer,
}

impl EncodedSample {
    /// The parsed target (what the manifest's statistics are computed from).
    pub fn target(&self) -> &Answer {
        &self.target
    }
}

impl Sample {
    /// Check the rules every written sample meets, returning the parsed
    /// answer: an id usable in file names, a parsing and valid answer whose
    /// task (and goal, if it names one) agree with the sample, exactly one
    /// [`IMAGE_TAG`] per image, at least one image, and `meta` an object.
    pub fn check(&self) -> Result<Answer, DatasetError> {
        let id = &self.sample_id;
        let err = |field: &str, message: String| DatasetError::sample(id, field, message);
        if id.is_empty() || id.chars().any(|c| c == '/' || c == '\\' || c.is_control()) {
            return Err(err(
                "sample_id",
                "must be non-empty, without slashes or control characters".into(),
            ));
        }
        for (field, value) in [
            ("scene_id", &self.scene_id),
            ("episode_id", &self.episode_id),
            ("goal", &self.goal),
        ] {
            if value.is_empty() {
                return Err(err(field, "must not be empty".into()));
            }
        }
        let answer = parse_answer(&self.answer).map_err(|e| err("answer", e.to_string()))?;
        if answer.task() != self.task {
            return Err(err(
                "task",
                format!("is {} but the answer is a {} target", self.task, answer.task()),
            ));
        }
        if let Some(goal) = &answer.goal
            && goal != &self.goal
        {
            return Err(err("goal", format!("is `{}` but the answer names `{goal}`", self.goal)));
        }
        if self.images.is_empty() {
            return Err(err("images", "a decision sample shows at least one view".into()));
        }
        let tags = count_image_tags(&self.prompt);
        if tags != self.images.len() {
            return Err(err(
                "prompt",
                format!(
                    "has {tags} {IMAGE_TAG} tags but the sample has {} images",
                    self.images.len()
                ),
            ));
        }
        if !self.meta.is_object() {
            return Err(err("meta", "must be a JSON object".into()));
        }
        Ok(answer)
    }

    /// Check the sample and compress its images; pure, so it can run on any
    /// thread, and deterministic (same sample, same bytes).
    pub fn encode(self, options: &ImageOptions) -> Result<EncodedSample, DatasetError> {
        self.encode_with(options, &mut RecentImages::new())
    }

    /// [`Sample::encode`], reusing the bytes of images `recent` encoded
    /// already (the same bytes a fresh encoding gives).
    pub fn encode_with(self, options: &ImageOptions, recent: &mut RecentImages) -> Result<EncodedSample, DatasetError> {
        let target = self.check()?;
        let images = self
            .images
            .iter()
            .enumerate()
            .map(|(k, img)| {
                let bytes = recent
                    .encode(img, options)
                    .map_err(|e| DatasetError::sample(&self.sample_id, format!("images[{k}]"), e))?;
                Ok(EncodedImage {
                    bytes,
                    path: image_path(&self.sample_id, k, options.encoding),
                })
            })
            .collect::<Result<Vec<_>, DatasetError>>()?;
        Ok(EncodedSample {
            meta: self.meta.to_string(),
            sample_id: self.sample_id,
            task: self.task,
            scene_id: self.scene_id,
            episode_id: self.episode_id,
            step: self.step,
            goal: self.goal,
            prompt: self.prompt,
            answer: self.answer,
            images,
            split: self.split,
            target,
        })
    }
}

/// How many [`IMAGE_TAG`]s a prompt holds (the count EasyR1 splits on).
pub fn count_image_tags(text: &str) -> usize {
    text.matches(IMAGE_TAG).count()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::images::ImageEncoding;
    use crate::reward::answer::{Selection, Target};

    fn sample() -> Sample {
        let answer = Answer {
            goal: Some("bed".into()),
            target: Target::FrontierSelect(Selection {
                candidates: vec![1, 2],
                distances: vec![Some(1.0), None],
            }),
        };
        Sample {
            sample_id: sample_id("procedural-3_0", 7, Task::FrontierSelect, 0),
            task: Task::FrontierSelect,
            scene_id: "procedural-3".into(),
            episode_id: "procedural-3_0".into(),
            step: 7,
            goal: "bed".into(),
            prompt: "Views: <image> and <image>. Which marker?".into(),
            answer: answer.to_json(),
            images: vec![RgbImage::new(8, 6), RgbImage::new(8, 6)],
            meta: serde_json::json!({"d_goal": 4.0}),
            split: Split::Train,
        }
    }

    #[test]
    fn dataset_sample_id_is_padded_and_names_the_task() {
        assert_eq!(sample_id("ep_4", 7, Task::StairSelect, 0), "ep_4_s007_stair_select");
        assert_eq!(sample_id("ep_4", 7, Task::StairSelect, 1), "ep_4_s007_stair_select_2");
    }

    #[test]
    fn dataset_sample_checks_pass_and_encode_names_images() {
        let encoded = sample()
            .encode(&ImageOptions {
                encoding: ImageEncoding::Png,
                jpeg_quality: 90,
            })
            .unwrap();
        assert_eq!(encoded.images.len(), 2);
        assert_eq!(encoded.images[1].path, "procedural-3_0_s007_frontier_select_1.png");
        assert_eq!(encoded.meta, r#"{"d_goal":4.0}"#);
        assert_eq!(encoded.target().task(), Task::FrontierSelect);
    }

    #[test]
    fn dataset_sample_checks_name_the_field() {
        type Change = Box<dyn Fn(&mut Sample)>;
        let cases: Vec<(Change, &str)> = vec![
            (Box::new(|s| s.prompt = "only <image>".into()), "prompt"),
            (Box::new(|s| s.task = Task::StairSelect), "task"),
            (Box::new(|s| s.goal = "sofa".into()), "goal"),
            (Box::new(|s| s.answer = r#"{"v":1}"#.into()), "answer"),
            (Box::new(|s| s.meta = serde_json::json!([1])), "meta"),
            (Box::new(|s| s.sample_id = "a/b".into()), "sample_id"),
            (
                Box::new(|s| {
                    s.images.clear();
                    s.prompt = "none".into();
                }),
                "images",
            ),
        ];
        for (change, field) in cases {
            let mut s = sample();
            change(&mut s);
            match s.check() {
                Err(DatasetError::Sample { field: f, .. }) => assert_eq!(f, field),
                other => panic!("expected an error on {field}, got {other:?}"),
            }
        }
    }
}
