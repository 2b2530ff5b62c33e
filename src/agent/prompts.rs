//! Prompt templates of the six decisions (docs/rewards.md), built in or read from a
//! directory that overrides them file by file.
//!
//! A template is plain text with placeholders in braces:
//! - `{goal}`: the goal category in words (`tv_monitor` reads "tv monitor");
//! - `{markers}`: the marker numbers offered, "1, 2, 3" ("none" if none);
//! - `{review_marker}`: the first marker (the PoI under review in
//!   `stagnation_ban`), "none" if none;
//! - `{images}`: one line per image, its label then an `<image>` tag, in
//!   order, so the prompt holds exactly one tag per image;
//! - `{lookalikes}`: what a detector may mistake for the goal, from the
//!   look-alike table ("a stool, a seating or a sofa"), so a confirmation
//!   can name what to rule out; "nothing in particular" without a row.
//!
//! `{{` and `}}` stand for literal braces. A template is checked when it is
//! loaded: an unknown placeholder, an unclosed brace, or a missing `{images}`
//! or `{goal}` (or `{markers}` in a selection) is an error naming the file.

use std::path::{Path, PathBuf};

use super::config::AgentConfig;
use super::decision::Task;
use crate::scene::Category;
use crate::scene::lookalikes::Lookalikes;

/// The tag a VLM's image placeholder uses; one per image, in order.
pub const IMAGE_TAG: &str = "<image>";

/// A template that cannot be used, naming its file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("prompt template {file}: {reason}")]
pub struct PromptError {
    pub file: PathBuf,
    pub reason: String,
}

/// What a placeholder stands for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Slot {
    Goal,
    Markers,
    ReviewMarker,
    Images,
    Lookalikes,
}

impl Slot {
    const ALL: [(&'static str, Slot); 5] = [
        ("goal", Slot::Goal),
        ("markers", Slot::Markers),
        ("review_marker", Slot::ReviewMarker),
        ("images", Slot::Images),
        ("lookalikes", Slot::Lookalikes),
    ];

    fn name(self) -> &'static str {
        Slot::ALL
            .iter()
            .find(|(_, s)| *s == self)
            .expect("every slot is listed")
            .0
    }
}

#[derive(Debug, Clone, PartialEq)]
enum Piece {
    Text(String),
    Slot(Slot),
}

/// One parsed template.
#[derive(Debug, Clone, PartialEq)]
struct Template {
    pieces: Vec<Piece>,
}

/// File name of a task's template: `frontier_select.txt`, ...
pub fn file_name(task: Task) -> String {
    format!("{}.txt", task.as_str())
}

/// The goal as a person would write it: underscores become spaces.
pub fn goal_words(goal: Category) -> String {
    goal.name().replace('_', " ")
}

fn builtin_text(task: Task) -> &'static str {
    match task {
        Task::FrontierSelect => include_str!("../../assets/prompts/frontier_select.txt"),
        Task::StairSelect => include_str!("../../assets/prompts/stair_select.txt"),
        Task::ObjectConfirm => include_str!("../../assets/prompts/object_confirm.txt"),
        Task::FloorSwitch => include_str!("../../assets/prompts/floor_switch.txt"),
        Task::StagnationBan => include_str!("../../assets/prompts/stagnation_ban.txt"),
        Task::StairType => include_str!("../../assets/prompts/stair_type.txt"),
    }
}

/// Placeholders a task's template must use.
fn required(task: Task) -> &'static [Slot] {
    match task {
        Task::FrontierSelect | Task::StairSelect => &[Slot::Goal, Slot::Markers, Slot::Images],
        Task::ObjectConfirm | Task::FloorSwitch | Task::StagnationBan | Task::StairType => &[Slot::Goal, Slot::Images],
    }
}

fn parse(task: Task, file: &Path, text: &str) -> Result<Template, PromptError> {
    let err = |reason: String| PromptError {
        file: file.to_path_buf(),
        reason,
    };
    let mut pieces = Vec::new();
    let mut literal = String::new();
    let mut rest = text;
    while let Some(i) = rest.find(['{', '}']) {
        literal.push_str(&rest[..i]);
        let tail = &rest[i..];
        if tail.starts_with("{{") || tail.starts_with("}}") {
            literal.push_str(&tail[..1]);
            rest = &tail[2..];
            continue;
        }
        if tail.starts_with('}') {
            return Err(err(format!(
                "a lone `}}` at byte {} (write `}}}}` for a literal brace)",
                text.len() - tail.len()
            )));
        }
        let Some(end) = tail.find('}') else {
            return Err(err(format!(
                "an unclosed `{{` at byte {} (write `{{{{` for a literal brace)",
                text.len() - tail.len()
            )));
        };
        let name = &tail[1..end];
        let Some(&(_, slot)) = Slot::ALL.iter().find(|(n, _)| *n == name) else {
            let known: Vec<String> = Slot::ALL.iter().map(|(n, _)| format!("{{{n}}}")).collect();
            return Err(err(format!(
                "unknown placeholder `{{{name}}}` (known: {})",
                known.join(", ")
            )));
        };
        if !literal.is_empty() {
            pieces.push(Piece::Text(std::mem::take(&mut literal)));
        }
        pieces.push(Piece::Slot(slot));
        rest = &tail[end + 1..];
    }
    literal.push_str(rest);
    if !literal.is_empty() {
        pieces.push(Piece::Text(literal));
    }
    for &slot in required(task) {
        if !pieces.contains(&Piece::Slot(slot)) {
            return Err(err(format!(
                "the {} template must use `{{{}}}`",
                task.as_str(),
                slot.name()
            )));
        }
    }
    let images = pieces.iter().filter(|p| **p == Piece::Slot(Slot::Images)).count();
    if images != 1 {
        return Err(err(format!(
            "`{{images}}` must appear exactly once, not {images} times"
        )));
    }
    if pieces
        .iter()
        .any(|p| matches!(p, Piece::Text(t) if t.contains(IMAGE_TAG)))
    {
        return Err(err(format!(
            "the text holds a literal `{IMAGE_TAG}`; images come only from `{{images}}`"
        )));
    }
    Ok(Template { pieces })
}

/// The six templates in use, and the look-alike table `{lookalikes}`
/// reads.
#[derive(Debug, Clone, PartialEq)]
pub struct Prompts {
    /// In the order of [`Task::ALL`].
    templates: Vec<Template>,
    lookalikes: Lookalikes,
}

/// "a stool, a seating or a sofa": the look-alikes in words.
pub fn lookalike_words(table: &Lookalikes, goal: Category) -> String {
    let words: Vec<String> = table.of(goal).iter().map(|&c| format!("a {}", goal_words(c))).collect();
    match words.as_slice() {
        [] => "nothing in particular".to_string(),
        [one] => one.clone(),
        [rest @ .., last] => format!("{} or {last}", rest.join(", ")),
    }
}

impl Prompts {
    /// The templates shipped in `assets/prompts/`.
    pub fn builtin() -> Prompts {
        let templates = Task::ALL
            .iter()
            .map(|&t| {
                let file = PathBuf::from("assets/prompts").join(file_name(t));
                parse(t, &file, builtin_text(t)).expect("the built-in prompt templates are valid")
            })
            .collect();
        Prompts {
            templates,
            lookalikes: Lookalikes::builtin().clone(),
        }
    }

    /// The same templates naming look-alikes from `table`.
    pub fn with_lookalikes(self, table: Lookalikes) -> Prompts {
        Prompts {
            lookalikes: table,
            ..self
        }
    }

    /// The built-in templates, each replaced by `<dir>/<task>.txt` when that
    /// file exists. A `.txt` file in `dir` that names no task is an error
    /// (a misspelt override would otherwise be silently ignored); other
    /// files are left alone.
    pub fn from_dir(dir: &Path) -> Result<Prompts, PromptError> {
        let entries = std::fs::read_dir(dir).map_err(|e| PromptError {
            file: dir.to_path_buf(),
            reason: format!("cannot list the directory: {e}"),
        })?;
        for entry in entries {
            let path = entry
                .map_err(|e| PromptError {
                    file: dir.to_path_buf(),
                    reason: format!("cannot list the directory: {e}"),
                })?
                .path();
            if path.extension().is_some_and(|x| x == "txt") {
                let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or_default();
                if Task::from_name(stem).is_none() {
                    let names: Vec<String> = Task::ALL.iter().map(|&t| file_name(t)).collect();
                    return Err(PromptError {
                        file: path.clone(),
                        reason: format!("names no task (expected one of {})", names.join(", ")),
                    });
                }
            }
        }
        let mut prompts = Prompts::builtin();
        for (i, &task) in Task::ALL.iter().enumerate() {
            let file = dir.join(file_name(task));
            if !file.exists() {
                continue;
            }
            let text = std::fs::read_to_string(&file).map_err(|e| PromptError {
                file: file.clone(),
                reason: format!("cannot read: {e}"),
            })?;
            prompts.templates[i] = parse(task, &file, &text)?;
        }
        Ok(prompts)
    }

    /// The templates an agent config asks for: its `prompts_dir` if set,
    /// else the built-in ones, with its `lookalikes_file` if set.
    pub fn for_config(config: &AgentConfig) -> Result<Prompts, PromptError> {
        let prompts = match &config.prompts_dir {
            Some(dir) => Prompts::from_dir(dir)?,
            None => Prompts::builtin(),
        };
        match &config.lookalikes_file {
            Some(file) => {
                let table = Lookalikes::from_file(file).map_err(|e| PromptError {
                    file: file.clone(),
                    reason: e.to_string(),
                })?;
                Ok(prompts.with_lookalikes(table))
            }
            None => Ok(prompts),
        }
    }

    /// The prompt of one decision: `markers` are the numbers drawn (in the
    /// order to list them), `image_labels` name the images in order ("Map",
    /// "View 1", ...), one `<image>` tag each. A label cannot add a tag or
    /// break a line: tags in it are defused and newlines become spaces.
    pub fn render(&self, task: Task, goal: Category, markers: &[u32], image_labels: &[&str]) -> String {
        let index = Task::ALL
            .iter()
            .position(|&t| t == task)
            .expect("every task is in Task::ALL");
        let mut out = String::new();
        for piece in &self.templates[index].pieces {
            match piece {
                Piece::Text(t) => out.push_str(t),
                Piece::Slot(Slot::Goal) => out.push_str(&goal_words(goal)),
                Piece::Slot(Slot::Lookalikes) => out.push_str(&lookalike_words(&self.lookalikes, goal)),
                Piece::Slot(Slot::Markers) => {
                    if markers.is_empty() {
                        out.push_str("none");
                    } else {
                        let list: Vec<String> = markers.iter().map(u32::to_string).collect();
                        out.push_str(&list.join(", "));
                    }
                }
                Piece::Slot(Slot::ReviewMarker) => match markers.first() {
                    Some(m) => out.push_str(&m.to_string()),
                    None => out.push_str("none"),
                },
                Piece::Slot(Slot::Images) => {
                    for label in image_labels {
                        let clean = label.replace(IMAGE_TAG, "image").replace(['\n', '\r'], " ");
                        out.push_str(clean.trim());
                        out.push_str(": ");
                        out.push_str(IMAGE_TAG);
                        out.push('\n');
                    }
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labels(n: usize, map_first: bool) -> Vec<String> {
        (0..n)
            .map(|i| {
                if map_first && i == 0 {
                    "Map".to_string()
                } else {
                    format!("View {}", i + usize::from(!map_first))
                }
            })
            .collect()
    }

    #[test]
    fn agent_prompts_confirmation_names_the_goals_lookalikes() {
        let table = Lookalikes::builtin();
        let p = Prompts::builtin();
        for goal in [Category::Bed, Category::Chair, Category::Plant] {
            let text = p.render(Task::ObjectConfirm, goal, &[], &["View 1"]);
            let words = lookalike_words(table, goal);
            assert!(text.contains(&words), "{goal:?}: {text}");
            for &l in table.of(goal) {
                assert!(words.contains(&goal_words(l)), "{words}");
            }
        }
        assert_eq!(
            lookalike_words(table, Category::Bed),
            "a sofa, a seating, a cushion or a bathtub"
        );
        // a user's table replaces the built-in one
        let mine = Lookalikes::parse(
            r#"{"format_version": 1, "categories": {"bed": {"lookalikes": ["sofa"], "threshold": 0.5}}}"#,
            "t",
        )
        .unwrap();
        let text = p
            .with_lookalikes(mine)
            .render(Task::ObjectConfirm, Category::Bed, &[], &["View 1"]);
        assert!(text.contains("taken for a bed are a sofa."), "{text}");
        let text = Prompts::builtin()
            .with_lookalikes(Lookalikes::parse(r#"{"format_version": 1, "categories": {}}"#, "t").unwrap())
            .render(Task::ObjectConfirm, Category::Bed, &[], &["View 1"]);
        assert!(text.contains("nothing in particular"), "{text}");
    }

    #[test]
    fn agent_prompts_render_every_task_with_one_tag_per_image() {
        let p = Prompts::builtin();
        for &task in &Task::ALL {
            for n in [1usize, 3, 6] {
                let owned = labels(n, task == Task::StagnationBan);
                let refs: Vec<&str> = owned.iter().map(String::as_str).collect();
                let markers: &[u32] = match task {
                    Task::FrontierSelect | Task::StairSelect => &[1, 2, 3],
                    Task::StagnationBan => &[1, 2],
                    Task::StairType => &[1],
                    Task::ObjectConfirm | Task::FloorSwitch => &[],
                };
                let text = p.render(task, Category::TvMonitor, markers, &refs);
                assert_eq!(text.matches(IMAGE_TAG).count(), n, "{task:?}\n{text}");
                assert!(text.contains("tv monitor") && !text.contains("tv_monitor"), "{task:?}");
                assert!(text.contains("<think>") && text.contains("</think>"), "{task:?}");
                assert!(text.contains("<answer>") && text.contains("</answer>"), "{task:?}");
                assert!(
                    !text.contains('{') && !text.contains('}'),
                    "{task:?}: a placeholder left\n{text}"
                );
                match task {
                    Task::FrontierSelect | Task::StairSelect => {
                        assert!(text.contains("1, 2, 3") && text.contains("or 0"), "{task:?}")
                    }
                    Task::StagnationBan => {
                        assert!(text.contains("marker 1.") && text.contains("Markers drawn: 1, 2."));
                        assert!(text.contains("1 or 0") && text.contains("path") && text.contains("Red circles"));
                        // tests/python/mock_vlm.py tells the task by this phrase
                        assert!(text.contains("walking toward one place for a long time"));
                    }
                    Task::ObjectConfirm => {
                        for word in ["True", "False", "Unconfirmed", "Outdoor"] {
                            assert!(text.contains(word), "{word}");
                        }
                    }
                    Task::FloorSwitch => assert!(text.contains("1 or 0")),
                    Task::StairType => {
                        assert!(text.contains("<answer>up, down or none</answer>"), "{text}");
                        for word in ["- up:", "- down:", "- none:", "red box"] {
                            assert!(text.contains(word), "{word}");
                        }
                        // tests/python/mock_vlm.py tells the task by this phrase
                        assert!(text.contains("just reported a staircase"));
                    }
                }
                assert!(text.contains(&format!("{}: {IMAGE_TAG}\n", refs[n - 1])));
            }
        }
    }

    #[test]
    fn agent_prompts_labels_cannot_add_tags() {
        let p = Prompts::builtin();
        let text = p.render(Task::FloorSwitch, Category::Bed, &[], &["View <image>\n1", "View 2"]);
        assert_eq!(text.matches(IMAGE_TAG).count(), 2, "{text}");
        assert!(text.contains("View image 1: <image>\n"));
        let none = p.render(Task::FrontierSelect, Category::Bed, &[], &[]);
        assert_eq!(none.matches(IMAGE_TAG).count(), 0);
        assert!(none.contains("none"));
    }

    #[test]
    fn agent_prompts_dir_overrides_and_errors_name_the_file() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(
            dir.path().join("floor_switch.txt"),
            "Find a {goal} {{braces}}.\n{images}Answer <think>..</think><answer>1 or 0</answer>",
        )
        .unwrap();
        std::fs::write(dir.path().join("notes.md"), "not a template").unwrap();
        let p = Prompts::from_dir(dir.path()).unwrap();
        let text = p.render(Task::FloorSwitch, Category::DiningTable, &[], &["View 1"]);
        assert_eq!(
            text,
            "Find a dining table {braces}.\nView 1: <image>\nAnswer <think>..</think><answer>1 or 0</answer>"
        );
        // The others stay built in.
        assert_eq!(
            p.render(Task::ObjectConfirm, Category::Bed, &[], &["View 1"]),
            Prompts::builtin().render(Task::ObjectConfirm, Category::Bed, &[], &["View 1"])
        );

        let bad = |name: &str, body: &str| {
            let d = tempfile::tempdir().unwrap();
            std::fs::write(d.path().join(name), body).unwrap();
            let e = Prompts::from_dir(d.path()).unwrap_err();
            assert!(e.file.ends_with(name), "{e}");
            e.to_string()
        };
        let e = bad("object_confirm.txt", "Is it a {goal}? {imgs}");
        assert!(
            e.contains("object_confirm.txt") && e.contains("unknown placeholder `{imgs}`"),
            "{e}"
        );
        let e = bad("object_confirm.txt", "Is it a {goal}?");
        assert!(e.contains("must use `{images}`"), "{e}");
        let e = bad("frontier_select.txt", "Find a {goal}. {images}");
        assert!(e.contains("must use `{markers}`"), "{e}");
        let e = bad("stair_select.txt", "Find a {goal} {markers} {images} {images}");
        assert!(e.contains("exactly once"), "{e}");
        let e = bad("floor_switch.txt", "Find a {goal {images}");
        assert!(e.contains("unknown placeholder"), "{e}");
        let e = bad("floor_switch.txt", "Find a {goal} {images} {");
        assert!(e.contains("unclosed"), "{e}");
        let e = bad("floor_switch.txt", "Find a {goal} {images} <image>");
        assert!(e.contains("literal `<image>`"), "{e}");
        let e = bad("fronteir_select.txt", "{goal} {markers} {images}");
        assert!(e.contains("names no task"), "{e}");
        assert!(Prompts::from_dir(&dir.path().join("missing")).is_err());
    }

    #[test]
    fn agent_prompts_for_config_uses_the_dir() {
        assert_eq!(
            Prompts::for_config(&AgentConfig::default()).unwrap(),
            Prompts::builtin()
        );
        let cfg = AgentConfig {
            prompts_dir: Some(PathBuf::from("/nonexistent/prompts")),
            ..AgentConfig::default()
        };
        assert!(Prompts::for_config(&cfg).is_err());
    }
}
