//! The verifiable target of one decision sample: the JSON document in a
//! dataset's `answer` column (docs/rewards.md).
//!
//! This is the single definition of that document: the dataset writer builds
//! an [`Answer`] and serialises it, the reward engine parses it back with
//! [`parse_answer`]. Parsing is strict (a malformed target is a bug in the
//! data, and training on it silently would be worse than stopping), and every
//! error names the offending field so a trainer's log points at the fix.
//! The rules are written down in `docs/rewards.md` and in
//! `schemas/answer.schema.json`.

use serde::ser::{Serialize, SerializeMap, Serializer};
use serde_json::{Map, Value};

/// The newest answer version this build reads and the one it writes.
pub const ANSWER_VERSION: u64 = 1;

/// Default fraction of the view the goal must cover to count as present (1 %).
pub const DEFAULT_PRESENT_THRESHOLD: f64 = 0.01;

/// Default fraction of the view at or below which the goal counts as absent (0.05 %).
pub const DEFAULT_ABSENT_THRESHOLD: f64 = 0.0005;

/// The largest marker id an answer may carry (ids are `u32`).
pub const MAX_MARKER_ID: u64 = u32::MAX as u64;

/// One decision sample's target: which task it is and what a right answer is.
#[derive(Debug, Clone, PartialEq)]
pub struct Answer {
    /// Goal category name, informational only (never used in scoring); handy
    /// when a trainer's reward log is read by a person.
    pub goal: Option<String>,
    /// The task and its verifiable target.
    pub target: Target,
}

/// The six kinds of decision the agent asks its policy for (docs/rewards.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Task {
    FrontierSelect,
    StairSelect,
    ObjectConfirm,
    FloorSwitch,
    StagnationBan,
    StairType,
}

/// What a detected staircase is, seen from the floor the robot stands on
/// (`stair_type`): a way up, a way down, or no stair of this floor at all.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum StairWay {
    /// A staircase going up from this floor.
    #[serde(rename = "up")]
    Up,
    /// A staircase going down from this floor.
    #[serde(rename = "down")]
    Down,
    /// Not a staircase (a false detection, a look-alike), or none the robot
    /// could take from this floor.
    #[serde(rename = "none")]
    NotStair,
}

impl StairWay {
    /// Every answer, in the order the prompt lists them.
    pub const ALL: [StairWay; 3] = [StairWay::Up, StairWay::Down, StairWay::NotStair];

    /// The word of the answer, as the target's `stair` field and a reply write it.
    pub fn as_str(self) -> &'static str {
        match self {
            StairWay::Up => "up",
            StairWay::Down => "down",
            StairWay::NotStair => "none",
        }
    }

    /// The answer this word names (exactly, lower case), if any.
    pub fn from_word(word: &str) -> Option<StairWay> {
        StairWay::ALL.into_iter().find(|w| w.as_str() == word)
    }

    /// +1 for a way up, -1 for a way down, 0 for no stair (a Stair PoI's
    /// `stair_direction`).
    pub fn direction(self) -> i8 {
        match self {
            StairWay::Up => 1,
            StairWay::Down => -1,
            StairWay::NotStair => 0,
        }
    }
}

impl std::fmt::Display for StairWay {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A task together with the data that decides its reward.
#[derive(Debug, Clone, PartialEq)]
pub enum Target {
    /// Pick the frontier PoI marker that leads to the goal soonest.
    FrontierSelect(Selection),
    /// Pick the stair marker; distances run through the stairs.
    StairSelect(Selection),
    /// Say whether the suspect object is the goal.
    ObjectConfirm(Confirmation),
    /// `should_switch`: no goal is reachable on this floor.
    FloorSwitch { should_switch: bool },
    /// `should_ban`: the PoI is unreachable, or worse than the best other PoI by more than 1 m.
    StagnationBan { should_ban: bool },
    /// `stair`: what the outlined stair detection really is, seen from the agent's floor.
    StairType { stair: StairWay },
}

/// Candidates of a marker selection and their geodesic distances to the goal.
#[derive(Debug, Clone, PartialEq)]
pub struct Selection {
    /// Marker ids as drawn in the views (unique, at least 1).
    pub candidates: Vec<u32>,
    /// Geodesic metres from each candidate to the nearest goal; `None` when
    /// the goal cannot be reached from it. Same length as `candidates`.
    pub distances: Vec<Option<f64>>,
}

/// Ground truth of an object confirmation: how much of the view the goal covers.
#[derive(Debug, Clone, PartialEq)]
pub struct Confirmation {
    /// Pixels of the goal category in the views (the maximum over views).
    pub pixel_count: u64,
    /// Pixels of one view (width x height).
    pub image_pixels: u64,
    /// Present if `pixel_count >= present_threshold * image_pixels`.
    pub present_threshold: f64,
    /// Absent if `pixel_count <= absent_threshold * image_pixels`.
    pub absent_threshold: f64,
}

/// Why a target document was rejected, with the path of the field at fault.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AnswerError {
    /// The text is not one JSON value (or holds a number no float can carry).
    #[error("answer is not valid JSON: {0}")]
    Json(String),
    /// The document was written by a newer pigeon than this one.
    #[error("answer version {found} is newer than this scorer ({supported})")]
    NewerVersion { found: u64, supported: u64 },
    /// One field is missing, of the wrong type, or out of range.
    #[error("answer field `{field}`: {message}")]
    Field { field: String, message: String },
}

impl AnswerError {
    /// Path of the field at fault inside the answer document, e.g. `task`,
    /// `v` or `distances[2]`; `$` when the document as a whole is at fault
    /// (not JSON, not an object). Servers put this in their 4xx body.
    pub fn field(&self) -> &str {
        match self {
            AnswerError::Json(_) => "$",
            AnswerError::NewerVersion { .. } => "v",
            AnswerError::Field { field, .. } => field,
        }
    }

    fn at(field: impl Into<String>, message: impl Into<String>) -> Self {
        AnswerError::Field {
            field: field.into(),
            message: message.into(),
        }
    }
}

impl Task {
    /// Every task, in the order of docs/rewards.md.
    pub const ALL: [Task; 6] = [
        Task::FrontierSelect,
        Task::StairSelect,
        Task::ObjectConfirm,
        Task::FloorSwitch,
        Task::StagnationBan,
        Task::StairType,
    ];

    /// The name used in the `task` field (and as a metrics label).
    pub fn as_str(self) -> &'static str {
        match self {
            Task::FrontierSelect => "frontier_select",
            Task::StairSelect => "stair_select",
            Task::ObjectConfirm => "object_confirm",
            Task::FloorSwitch => "floor_switch",
            Task::StagnationBan => "stagnation_ban",
            Task::StairType => "stair_type",
        }
    }

    /// The task with this `task` name, if there is one.
    pub fn from_name(name: &str) -> Option<Task> {
        Task::ALL.into_iter().find(|t| t.as_str() == name)
    }

    /// Field names this task allows besides `v`, `task` and `goal`.
    fn fields(self) -> &'static [&'static str] {
        match self {
            Task::FrontierSelect | Task::StairSelect => &["candidates", "distances"],
            Task::ObjectConfirm => &["pixel_count", "image_pixels", "present_threshold", "absent_threshold"],
            Task::FloorSwitch => &["should_switch"],
            Task::StagnationBan => &["should_ban"],
            Task::StairType => &["stair"],
        }
    }
}

impl std::fmt::Display for Task {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl Answer {
    /// A target without a goal name.
    pub fn new(target: Target) -> Self {
        Answer { goal: None, target }
    }

    /// Which task this target belongs to.
    pub fn task(&self) -> Task {
        match self.target {
            Target::FrontierSelect(_) => Task::FrontierSelect,
            Target::StairSelect(_) => Task::StairSelect,
            Target::ObjectConfirm(_) => Task::ObjectConfirm,
            Target::FloorSwitch { .. } => Task::FloorSwitch,
            Target::StagnationBan { .. } => Task::StagnationBan,
            Target::StairType { .. } => Task::StairType,
        }
    }

    /// Check the rules a parsed document must meet (the dataset writer calls
    /// this before writing, so what it writes always parses back).
    pub fn validate(&self) -> Result<(), AnswerError> {
        match &self.target {
            Target::FrontierSelect(s) | Target::StairSelect(s) => s.validate(),
            Target::ObjectConfirm(c) => c.validate(),
            Target::FloorSwitch { .. } | Target::StagnationBan { .. } | Target::StairType { .. } => Ok(()),
        }
    }

    /// The document as compact JSON, with `"v": 1` and the thresholds spelled out.
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("an Answer always serialises")
    }
}

impl Selection {
    /// Candidates must be unique ids >= 1, one finite non-negative distance
    /// (or `None`) per candidate, at least one candidate.
    pub fn validate(&self) -> Result<(), AnswerError> {
        if self.candidates.is_empty() {
            return Err(AnswerError::at("candidates", "must not be empty"));
        }
        for (i, &id) in self.candidates.iter().enumerate() {
            if id == 0 {
                return Err(AnswerError::at(format!("candidates[{i}]"), MARKER_ID_RULE));
            }
            if self.candidates[..i].contains(&id) {
                return Err(AnswerError::at(
                    format!("candidates[{i}]"),
                    format!("repeats marker id {id}"),
                ));
            }
        }
        if self.distances.len() != self.candidates.len() {
            return Err(AnswerError::at(
                "distances",
                format!(
                    "has {} entries but candidates has {}",
                    self.distances.len(),
                    self.candidates.len()
                ),
            ));
        }
        for (i, d) in self.distances.iter().enumerate() {
            if let Some(d) = *d
                && !(d.is_finite() && d >= 0.0)
            {
                return Err(AnswerError::at(format!("distances[{i}]"), DISTANCE_RULE));
            }
        }
        Ok(())
    }
}

impl Confirmation {
    /// A target with the default thresholds (1 % present, 0.05 % absent).
    pub fn new(pixel_count: u64, image_pixels: u64) -> Self {
        Confirmation {
            pixel_count,
            image_pixels,
            present_threshold: DEFAULT_PRESENT_THRESHOLD,
            absent_threshold: DEFAULT_ABSENT_THRESHOLD,
        }
    }

    /// `image_pixels >= 1`, `pixel_count <= image_pixels`,
    /// `0 <= absent_threshold < present_threshold <= 1`.
    pub fn validate(&self) -> Result<(), AnswerError> {
        if self.image_pixels == 0 {
            return Err(AnswerError::at("image_pixels", "must be at least 1"));
        }
        let p = self.present_threshold;
        if !(p.is_finite() && p > 0.0 && p <= 1.0) {
            return Err(AnswerError::at(
                "present_threshold",
                "must be a fraction of the view in (0, 1]",
            ));
        }
        let a = self.absent_threshold;
        if !(a.is_finite() && (0.0..1.0).contains(&a)) {
            return Err(AnswerError::at(
                "absent_threshold",
                "must be a fraction of the view in [0, 1)",
            ));
        }
        if self.pixel_count > self.image_pixels {
            return Err(AnswerError::at(
                "pixel_count",
                format!(
                    "is {} but a view has only {} pixels",
                    self.pixel_count, self.image_pixels
                ),
            ));
        }
        if a >= p {
            return Err(AnswerError::at(
                "absent_threshold",
                format!("must be below present_threshold ({p})"),
            ));
        }
        Ok(())
    }
}

const MARKER_ID_RULE: &str = "must be a marker id (an integer from 1 to 4294967295)";
const DISTANCE_RULE: &str = "must be a non-negative number of metres, or null if unreachable";

/// Parse and check a target document (the `answer` column's string).
///
/// Checks run in a fixed order so the first error reported is predictable
/// (the Python reference scorer follows the same order): the JSON itself,
/// `v`, `task`, unknown fields (the smallest name first), `goal`, the task's
/// fields one by one (types), then the rules of [`Answer::validate`].
pub fn parse_answer(json: &str) -> Result<Answer, AnswerError> {
    let value: Value = serde_json::from_str(json).map_err(|e| AnswerError::Json(e.to_string()))?;
    parse_answer_value(&value)
}

/// [`parse_answer`] for a target that arrived already decoded (a request
/// that carries the answer as a JSON object rather than as a string).
pub fn parse_answer_value(value: &Value) -> Result<Answer, AnswerError> {
    let Value::Object(map) = value else {
        return Err(AnswerError::at("$", "must be a JSON object"));
    };
    read_version(map)?;
    let task = read_task(map)?;
    if let Some(unknown) = map
        .keys()
        .filter(|k| !matches!(k.as_str(), "v" | "task" | "goal") && !task.fields().contains(&k.as_str()))
        .min()
    {
        // An empty key would give an empty path; name it as the JSON `""`.
        let field = if unknown.is_empty() { "\"\"" } else { unknown.as_str() };
        return Err(AnswerError::at(field, format!("is not a field of a {task} answer")));
    }
    let goal = match map.get("goal") {
        None | Some(Value::Null) => None,
        Some(Value::String(s)) => Some(s.clone()),
        Some(_) => {
            return Err(AnswerError::at("goal", "must be a string (a category name)"));
        }
    };
    let target = match task {
        Task::FrontierSelect => Target::FrontierSelect(read_selection(map)?),
        Task::StairSelect => Target::StairSelect(read_selection(map)?),
        Task::ObjectConfirm => Target::ObjectConfirm(read_confirmation(map)?),
        Task::FloorSwitch => Target::FloorSwitch {
            should_switch: read_bool(map, "should_switch")?,
        },
        Task::StagnationBan => Target::StagnationBan {
            should_ban: read_bool(map, "should_ban")?,
        },
        Task::StairType => Target::StairType {
            stair: read_stair_way(map, "stair")?,
        },
    };
    let answer = Answer { goal, target };
    answer.validate()?;
    Ok(answer)
}

fn read_version(map: &Map<String, Value>) -> Result<(), AnswerError> {
    let v = map
        .get("v")
        .ok_or_else(|| AnswerError::at("v", "is required (the answer format version, 1)"))?;
    match v.as_u64() {
        Some(n) if n > ANSWER_VERSION => Err(AnswerError::NewerVersion {
            found: n,
            supported: ANSWER_VERSION,
        }),
        Some(n) if n >= 1 => Ok(()),
        _ => Err(AnswerError::at("v", "must be the integer 1")),
    }
}

fn read_task(map: &Map<String, Value>) -> Result<Task, AnswerError> {
    let names = Task::ALL.map(Task::as_str).join(", ");
    match map.get("task") {
        None => Err(AnswerError::at("task", format!("is required (one of {names})"))),
        Some(Value::String(s)) => Task::from_name(s)
            .ok_or_else(|| AnswerError::at("task", format!("unknown task `{s}` (expected one of {names})"))),
        Some(_) => Err(AnswerError::at("task", format!("must be a string (one of {names})"))),
    }
}

fn required<'a>(map: &'a Map<String, Value>, field: &str) -> Result<&'a Value, AnswerError> {
    map.get(field).ok_or_else(|| AnswerError::at(field, "is required"))
}

fn read_selection(map: &Map<String, Value>) -> Result<Selection, AnswerError> {
    let Value::Array(ids) = required(map, "candidates")? else {
        return Err(AnswerError::at("candidates", "must be an array of marker ids"));
    };
    let candidates = ids
        .iter()
        .enumerate()
        .map(|(i, v)| match v.as_u64() {
            Some(n) if n <= MAX_MARKER_ID => Ok(n as u32),
            _ => Err(AnswerError::at(format!("candidates[{i}]"), MARKER_ID_RULE)),
        })
        .collect::<Result<Vec<u32>, _>>()?;
    let Value::Array(ds) = required(map, "distances")? else {
        return Err(AnswerError::at(
            "distances",
            "must be an array of metres (or null), one per candidate",
        ));
    };
    let distances = ds
        .iter()
        .enumerate()
        .map(|(i, v)| match v {
            Value::Null => Ok(None),
            Value::Number(n) => Ok(n.as_f64()),
            _ => Err(AnswerError::at(format!("distances[{i}]"), DISTANCE_RULE)),
        })
        .collect::<Result<Vec<Option<f64>>, _>>()?;
    Ok(Selection { candidates, distances })
}

fn read_confirmation(map: &Map<String, Value>) -> Result<Confirmation, AnswerError> {
    let pixel_count = read_count(map, "pixel_count")?;
    let image_pixels = read_count(map, "image_pixels")?;
    let present_threshold = read_fraction(map, "present_threshold", DEFAULT_PRESENT_THRESHOLD)?;
    let absent_threshold = read_fraction(map, "absent_threshold", DEFAULT_ABSENT_THRESHOLD)?;
    Ok(Confirmation {
        pixel_count,
        image_pixels,
        present_threshold,
        absent_threshold,
    })
}

fn read_count(map: &Map<String, Value>, field: &str) -> Result<u64, AnswerError> {
    required(map, field)?
        .as_u64()
        .ok_or_else(|| AnswerError::at(field, "must be a non-negative integer (pixels)"))
}

fn read_fraction(map: &Map<String, Value>, field: &str, default: f64) -> Result<f64, AnswerError> {
    match map.get(field) {
        None => Ok(default),
        Some(Value::Number(n)) => n.as_f64().ok_or_else(|| AnswerError::at(field, "must be a number")),
        Some(_) => Err(AnswerError::at(field, "must be a number (a fraction of the view)")),
    }
}

fn read_bool(map: &Map<String, Value>, field: &str) -> Result<bool, AnswerError> {
    required(map, field)?
        .as_bool()
        .ok_or_else(|| AnswerError::at(field, "must be true or false"))
}

fn read_stair_way(map: &Map<String, Value>, field: &str) -> Result<StairWay, AnswerError> {
    required(map, field)?
        .as_str()
        .and_then(StairWay::from_word)
        .ok_or_else(|| AnswerError::at(field, "must be \"up\", \"down\" or \"none\""))
}

impl Serialize for Answer {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut m = serializer.serialize_map(None)?;
        m.serialize_entry("v", &ANSWER_VERSION)?;
        m.serialize_entry("task", self.task().as_str())?;
        if let Some(goal) = &self.goal {
            m.serialize_entry("goal", goal)?;
        }
        match &self.target {
            Target::FrontierSelect(s) | Target::StairSelect(s) => {
                m.serialize_entry("candidates", &s.candidates)?;
                m.serialize_entry("distances", &s.distances)?;
            }
            Target::ObjectConfirm(c) => {
                m.serialize_entry("pixel_count", &c.pixel_count)?;
                m.serialize_entry("image_pixels", &c.image_pixels)?;
                m.serialize_entry("present_threshold", &c.present_threshold)?;
                m.serialize_entry("absent_threshold", &c.absent_threshold)?;
            }
            Target::FloorSwitch { should_switch } => m.serialize_entry("should_switch", should_switch)?,
            Target::StagnationBan { should_ban } => m.serialize_entry("should_ban", should_ban)?,
            Target::StairType { stair } => m.serialize_entry("stair", stair.as_str())?,
        }
        m.end()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_every_task() {
        let answers = [
            Answer {
                goal: Some("chair".into()),
                target: Target::FrontierSelect(Selection {
                    candidates: vec![1, 2, 3],
                    distances: vec![Some(2.5), None, Some(7.0)],
                }),
            },
            Answer::new(Target::StairSelect(Selection {
                candidates: vec![4],
                distances: vec![Some(0.0)],
            })),
            Answer::new(Target::ObjectConfirm(Confirmation::new(1200, 640 * 480))),
            Answer::new(Target::FloorSwitch { should_switch: true }),
            Answer::new(Target::StagnationBan { should_ban: false }),
            Answer::new(Target::StairType { stair: StairWay::Up }),
            Answer::new(Target::StairType { stair: StairWay::Down }),
            Answer::new(Target::StairType {
                stair: StairWay::NotStair,
            }),
        ];
        for a in answers {
            assert_eq!(parse_answer(&a.to_json()).unwrap(), a);
        }
    }

    /// Both entry points against targets written out by hand (not against
    /// each other: `parse_answer` goes through `parse_answer_value`, so
    /// comparing the two would pass whatever the shared code does).
    #[test]
    fn decoded_and_text_targets_parse_alike() {
        let cases = [
            (
                r#"{"v":1,"task":"stair_select","candidates":[2,5],"distances":[null,3]}"#,
                Ok(Answer::new(Target::StairSelect(Selection {
                    candidates: vec![2, 5],
                    distances: vec![None, Some(3.0)],
                }))),
            ),
            (
                r#"{"v":1,"task":"object_confirm","pixel_count":7,"image_pixels":100,"absent_threshold":0.005,"goal":"tv"}"#,
                Ok(Answer {
                    goal: Some("tv".into()),
                    target: Target::ObjectConfirm(Confirmation {
                        pixel_count: 7,
                        image_pixels: 100,
                        present_threshold: DEFAULT_PRESENT_THRESHOLD,
                        absent_threshold: 0.005,
                    }),
                }),
            ),
            (
                r#"{"v":1,"task":"floor_switch","should_switch":1}"#,
                Err(("should_switch", "answer field `should_switch`: must be true or false")),
            ),
            (
                r#"{"v":1,"task":"frontier_select","candidates":[1,1],"distances":[0,0]}"#,
                Err(("candidates[1]", "answer field `candidates[1]`: repeats marker id 1")),
            ),
            (r#"[1]"#, Err(("$", "answer field `$`: must be a JSON object"))),
            (
                r#"{"v":1,"task":"stair_type","stair":"none","goal":"bed"}"#,
                Ok(Answer {
                    goal: Some("bed".into()),
                    target: Target::StairType {
                        stair: StairWay::NotStair,
                    },
                }),
            ),
            (
                r#"{"v":1,"task":"stair_type","stair":"Up"}"#,
                Err(("stair", r#"answer field `stair`: must be "up", "down" or "none""#)),
            ),
            (
                r#"{"v":1,"task":"stair_type","stair":1}"#,
                Err(("stair", r#"answer field `stair`: must be "up", "down" or "none""#)),
            ),
            (
                r#"{"v":1,"task":"stair_type"}"#,
                Err(("stair", "answer field `stair`: is required")),
            ),
            (
                r#"{"v":1,"task":"stair_type","stair":"up","should_ban":true}"#,
                Err((
                    "should_ban",
                    "answer field `should_ban`: is not a field of a stair_type answer",
                )),
            ),
        ];
        for (text, want) in cases {
            let value: Value = serde_json::from_str(text).unwrap();
            for (path, got) in [("text", parse_answer(text)), ("decoded", parse_answer_value(&value))] {
                match (&got, &want) {
                    (Ok(got), Ok(want)) => assert_eq!(got, want, "{path}: {text}"),
                    (Err(e), Err((field, message))) => {
                        assert_eq!(
                            (e.field(), e.to_string().as_str()),
                            (*field, *message),
                            "{path}: {text}"
                        )
                    }
                    _ => panic!("{path}: {text}: got {got:?}, want {want:?}"),
                }
            }
        }
    }

    #[test]
    fn newer_version_is_named() {
        let e = parse_answer(r#"{"v":2,"task":"future_task","x":1}"#).unwrap_err();
        assert_eq!(e.to_string(), "answer version 2 is newer than this scorer (1)");
        assert_eq!(e.field(), "v");
    }

    #[test]
    fn bad_distance_names_its_index() {
        let e =
            parse_answer(r#"{"v":1,"task":"frontier_select","candidates":[1,2,3],"distances":[1,2,-1]}"#).unwrap_err();
        assert_eq!(e.field(), "distances[2]");
    }
}
