//! The agent's schemas against the code they describe: the config schema
//! lists exactly the keys `AgentConfig` serialises, and the episode and
//! summary schemas name exactly the categories, tasks and policies the code
//! has, so neither side can change without the other.

use std::collections::BTreeSet;

use clap::ValueEnum;
use pigeon::agent::AgentConfig;
use pigeon::policy::PolicyKind;
use pigeon::reward::answer::Task;
use pigeon::rollout::FailureCause;
use pigeon::scene::Category;
use serde_json::Value;

fn schema(name: &str) -> Value {
    let path = format!("{}/schemas/{name}", env!("CARGO_MANIFEST_DIR"));
    serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap()
}

fn keys(v: &Value) -> BTreeSet<String> {
    v.as_object().unwrap().keys().cloned().collect()
}

fn strings(v: &Value) -> BTreeSet<String> {
    v.as_array()
        .unwrap()
        .iter()
        .filter_map(|s| s.as_str().map(str::to_string))
        .collect()
}

fn set<'a>(names: impl IntoIterator<Item = &'a str>) -> BTreeSet<String> {
    names.into_iter().map(str::to_string).collect()
}

#[test]
fn agent_config_schema_lists_exactly_the_config_fields() {
    let s = schema("agent-config.schema.json");
    assert_eq!(s["additionalProperties"], Value::Bool(false));
    let serialised = serde_json::to_value(AgentConfig::default()).unwrap();
    assert_eq!(keys(&s["properties"]), keys(&serialised));
    // each property's type admits the default's JSON type
    for (key, value) in serialised.as_object().unwrap() {
        let types: BTreeSet<String> = match &s["properties"][key]["type"] {
            Value::String(t) => set([t.as_str()]),
            other => strings(other),
        };
        let ok = match value {
            Value::Null => types.contains("null"),
            Value::Number(n) if n.is_u64() || n.is_i64() => types.contains("integer") || types.contains("number"),
            Value::Number(_) => types.contains("number"),
            Value::String(_) => types.contains("string"),
            Value::Bool(_) => types.contains("boolean"),
            _ => false,
        };
        assert!(ok, "{key}: default {value} is not of schema type {types:?}");
    }
}

#[test]
fn agent_episode_schema_names_the_codes_categories_and_tasks() {
    let s = schema("agent-episode.schema.json");
    let p = &s["properties"];
    assert_eq!(keys(p), strings(&s["required"]), "every field is always written");
    let cats = set(Category::ALL.iter().map(|c| c.name()));
    assert_eq!(strings(&p["goal_category"]["enum"]), cats);
    let tasks = set(Task::ALL.iter().map(|t| t.as_str()));
    assert_eq!(strings(&p["decisions"]["propertyNames"]["enum"]), tasks);
    // the causes as the code names them, and null for a success
    let causes = set(FailureCause::ALL.iter().map(|c| c.as_str()));
    let enum_ = p["failure"]["enum"].as_array().unwrap();
    assert!(enum_.contains(&Value::Null));
    assert_eq!(strings(&p["failure"]["enum"]), causes);
    // the metrics object is schemas/episode-metrics.schema.json, inlined
    let m = schema("episode-metrics.schema.json");
    assert_eq!(p["metrics"]["properties"], m["properties"]);
    assert_eq!(p["metrics"]["required"], m["required"]);
}

#[test]
fn agent_summary_schema_names_the_codes_policies_categories_and_tasks() {
    let s = schema("agent-summary.schema.json");
    let p = &s["properties"];
    assert_eq!(keys(p), strings(&s["required"]), "every field is always written");
    let policies = set(PolicyKind::value_variants().iter().map(|k| k.name()));
    assert_eq!(strings(&p["policy"]["enum"]), policies);
    let cats = set(Category::ALL.iter().map(|c| c.name()));
    assert_eq!(strings(&p["per_category"]["propertyNames"]["enum"]), cats);
    let group = &s["$defs"]["group"];
    let causes = set(FailureCause::ALL.iter().map(|c| c.as_str()));
    assert_eq!(
        strings(&group["properties"]["failures"]["propertyNames"]["enum"]),
        causes
    );
    let tasks = set(Task::ALL.iter().map(|t| t.as_str()));
    assert_eq!(
        strings(&group["properties"]["decisions_per_episode"]["propertyNames"]["enum"]),
        tasks
    );
    // the top level is a group (its descriptions may word it for the
    // whole run) plus the run's own fields
    let bare = |v: &Value| {
        let mut v = v.clone();
        v.as_object_mut().unwrap().remove("description");
        v
    };
    for key in keys(&group["properties"]) {
        assert_eq!(bare(&p[&key]), bare(&group["properties"][&key]), "{key}");
    }
}
