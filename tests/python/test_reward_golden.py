"""Golden reward vectors: the pure-Python reference scorer and `pigeon score`
give the expected numbers (within 1e-9) on every case of
reward-tests/golden.jsonl, and `pigeon score`'s input and output lines match
their JSON Schemas."""

import json
import os
import subprocess
import sys
from pathlib import Path

import jsonschema
import pytest
from referencing import Registry, Resource

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "integrations" / "reference"))

import pigeon_reference  # noqa: E402

TOL = 1e-9
KEYS = ("overall", "accuracy", "format")
CASES = [json.loads(line) for line in (ROOT / "reward-tests" / "golden.jsonl").read_text("utf-8").split("\n") if line]


def pigeon_bin() -> str:
    path = os.environ.get("PIGEON_BIN", str(ROOT / "target" / "release" / "pigeon"))
    if not Path(path).is_file():
        pytest.fail(f"pigeon binary not found at {path} (build with `cargo build --release` or set PIGEON_BIN)")
    return path


def schema(name: str) -> dict:
    return json.loads((ROOT / "schemas" / name).read_text("utf-8"))


def validator(name: str) -> jsonschema.protocols.Validator:
    registry = Registry().with_resources(
        (s["$id"], Resource.from_contents(s))
        for s in map(schema, ("answer.schema.json", "score-input.schema.json", "score-result.schema.json"))
    )
    cls = jsonschema.validators.validator_for(schema(name))
    cls.check_schema(schema(name))
    return cls(schema(name), registry=registry)


def assert_close(got: dict, want: dict, name: str) -> None:
    assert set(got) == set(KEYS), f"{name}: keys {sorted(got)}"
    for k in KEYS:
        assert abs(got[k] - want[k]) <= TOL, f"{name}: {k} = {got[k]!r}, want {want[k]!r}"


def test_golden_file_is_big_enough():
    assert len(CASES) >= 60
    assert sum("expected_error" in c for c in CASES) >= 20


@pytest.mark.parametrize("case", CASES, ids=[c["name"] for c in CASES])
def test_reference_scorer(case):
    if "expected_error" in case:
        with pytest.raises(ValueError) as err:
            pigeon_reference.score(case["response"], case["ground_truth"], case.get("config"))
        assert err.value.field == case["expected_error"]["field"]
    else:
        got = pigeon_reference.score(case["response"], case["ground_truth"], case.get("config"))
        assert_close(got, case["expected"], case["name"])


def toml_config(config: dict) -> str:
    lines = ["[reward]"]
    for key, value in config.items():
        lines.append(f"{key} = {json.dumps(value)}")
    return "\n".join(lines) + "\n"


def run_score(tmp_path: Path, lines: list[str], config: dict | None = None, *extra: str):
    inp = tmp_path / "in.jsonl"
    inp.write_text("".join(line + "\n" for line in lines), "utf-8")
    args = [pigeon_bin(), "score", "--input", str(inp), *extra]
    if config:
        cfg = tmp_path / "pigeon.toml"
        cfg.write_text(toml_config(config), "utf-8")
        args += ["--config", str(cfg)]
    return subprocess.run(args, capture_output=True, text=True, timeout=120)


def config_groups():
    groups: dict[str, list[dict]] = {}
    for case in CASES:
        groups.setdefault(json.dumps(case.get("config") or {}, sort_keys=True), []).append(case)
    return groups


@pytest.mark.parametrize("config_key", sorted(config_groups()))
def test_pigeon_score_matches_golden_and_reference(tmp_path, config_key):
    cases = config_groups()[config_key]
    config = json.loads(config_key)
    lines = [json.dumps({"response": c["response"], "ground_truth": c["ground_truth"]}) for c in cases]
    proc = run_score(tmp_path, lines, config)
    out = proc.stdout.splitlines()
    assert len(out) == len(cases), proc.stderr[-2000:]
    any_error = False
    for line_no, (case, line) in enumerate(zip(cases, out), start=1):
        got = json.loads(line)
        if "expected_error" in case:
            any_error = True
            inner = case["expected_error"]["field"]
            want_field = "ground_truth" if inner == "$" else f"ground_truth.{inner}"
            assert got["error"]["field"] == want_field, case["name"]
            assert got["error"]["line"] == line_no
            assert f"in.jsonl:{line_no}:" in proc.stderr
        else:
            assert_close(got, case["expected"], case["name"])
            ref = pigeon_reference.score(case["response"], case["ground_truth"], config or None)
            assert_close(got, ref, case["name"] + " (reference)")
    assert proc.returncode == (1 if any_error else 0), proc.stderr[-2000:]


def test_score_lines_match_their_schemas(tmp_path):
    inputs = validator("score-input.schema.json")
    results = validator("score-result.schema.json")
    lines = [json.dumps({"response": c["response"], "ground_truth": c["ground_truth"]}) for c in CASES]
    # ground_truth as an object, extra keys, and lines that are not records at all.
    lines.append(json.dumps({"id": 7, "response": "2", "ground_truth": json.loads(CASES[0]["ground_truth"])}))
    for line in lines:
        inputs.validate(json.loads(line))
    lines += ["not json", json.dumps({"response": 3, "ground_truth": "{}"}), json.dumps({"response": "1"})]
    proc = run_score(tmp_path, lines)
    out = [json.loads(line) for line in proc.stdout.splitlines()]
    assert len(out) == len(lines)
    for record in out:
        results.validate(record)
    assert [r["error"]["field"] for r in out[-3:]] == ["$", "response", "ground_truth"]
    assert proc.returncode == 1


def test_answer_schema_accepts_every_valid_target_and_refuses_bad_ones():
    answers = validator("answer.schema.json")
    for example in schema("answer.schema.json")["examples"]:
        answers.validate(example)
        pigeon_reference.parse_answer(json.dumps(example))
    for case in CASES:
        if "expected" in case:
            answers.validate(json.loads(case["ground_truth"]))
    refused_by_schema_too = {
        "gt_not_an_object", "gt_missing_version", "gt_newer_version", "gt_version_zero", "gt_version_string",
        "gt_missing_task", "gt_unknown_task", "gt_unknown_field_typo", "gt_field_of_another_task",
        "gt_goal_not_a_string", "gt_missing_candidates", "gt_empty_candidates", "gt_candidate_zero",
        "gt_candidate_not_integer", "gt_duplicate_candidate", "gt_negative_distance", "gt_distance_string",
        "gt_distance_bool", "gt_missing_distances", "gt_pixel_count_missing", "gt_pixel_count_negative",
        "gt_image_pixels_zero", "gt_present_threshold_above_1", "gt_should_switch_string", "gt_missing_should_ban",
    }
    by_name = {c["name"]: c for c in CASES}
    for name in sorted(refused_by_schema_too):
        doc = json.loads(by_name[name]["ground_truth"])
        assert not answers.is_valid(doc), f"{name}: the schema accepts {doc}"


def test_stdin_input_and_fail_fast(tmp_path):
    good = json.dumps({"response": "<think>a</think><answer>1</answer>", "ground_truth": CASES[0]["ground_truth"]})
    proc = subprocess.run(
        [pigeon_bin(), "score", "--input", "-"], input=good + "\n\n" + good + "\n", capture_output=True, text=True
    )
    assert proc.returncode == 0, proc.stderr
    assert [json.loads(line) for line in proc.stdout.splitlines()] == [
        {"overall": 1.0, "accuracy": 1.0, "format": 1.0}
    ] * 2
    proc = run_score(tmp_path, [good, "{", good], None, "--fail-fast")
    assert proc.returncode == 1
    assert len(proc.stdout.splitlines()) == 1
    assert "in.jsonl:2:" in proc.stderr


def test_bad_config_is_named(tmp_path):
    proc = run_score(tmp_path, [], {"format_weight": 2.0})
    assert proc.returncode != 0
    assert "format_weight" in proc.stderr


PIECES = [
    "<think>", "</think>", "<answer>", "</answer>", "< answer >", "< / think >", "<THINK>", "</ANSWER >",
    "<answer id=1>", "<reasoning>", "</action>", "<action>", "<<", ">>", "<", ">", "/", "</", "Marker",
    "marker 3", "Final answer:", "The answer is", "**", "`", "#", "-", "--", ".", ",", "0", "1", "2", "3", "7",
    "007", "-1", "-0", "4294967296", "9" * 30, "True", "false", "Unconfirmed", "Outdoor", "yes", "No.", "maybe",
    "3.5", "\uff19", "\u3002", "\u00a0", "\u2028", "\u0085", "\u1680", "\u200b", "\ufffd", "\x00", "\x1c",
    "\U0001f6aa", "客厅", "K\u212aelvin", "\u0130", " ", "\n", "\t", "\r\n", "\x0b", "\x0c",
]


def generated_responses(rng, n):
    for _ in range(n):
        kind = rng.randrange(6)
        if kind == 0:
            cps = [rng.randrange(0x110000) for _ in range(rng.randrange(60))]
            yield "".join(chr(c) for c in cps if not 0xD800 <= c < 0xE000)
        else:
            s = "".join(rng.choice(PIECES) for _ in range(rng.randrange(25)))
            if kind == 1:
                s = f"<think>x</think><answer>{s}</answer>"
            yield s


@pytest.mark.parametrize(
    "config",
    [None, {"selection_mode": "binary"}, {"selection_mode": "random"},
     {"think_tag": "reasoning", "answer_tag": "action", "format_weight": 0.3}],
    ids=["soft", "binary", "random", "custom_tags"],
)
def test_reference_and_engine_agree_on_generated_responses(tmp_path, config):
    import random

    rng = random.Random(2026)
    targets = sorted({c["ground_truth"] for c in CASES if "expected" in c})
    items = [(r, targets[i % len(targets)]) for i, r in enumerate(generated_responses(rng, 6000))]
    proc = run_score(tmp_path, [json.dumps({"response": r, "ground_truth": gt}) for r, gt in items], config)
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = proc.stdout.splitlines()
    assert len(out) == len(items)
    for (response, gt), line in zip(items, out):
        assert_close(json.loads(line), pigeon_reference.score(response, gt, config), repr(response)[:200])


def test_reference_and_engine_agree_on_adversarial_megabytes(tmp_path):
    n = 1 << 20
    texts = [
        "<" + " " * n, "< / " + " " * n, "< " * (n // 2), "<" + "a" * n, "<" * n, "<think>" * (n // 7),
        "<answer>" + "marker " * (n // 7), "-" * n + "1", "<think>" + "x" * n + "</think><answer>1</answer>",
    ]
    gt = CASES[0]["ground_truth"]
    proc = run_score(tmp_path, [json.dumps({"response": t, "ground_truth": gt}) for t in texts])
    assert proc.returncode == 0, proc.stderr[-2000:]
    for text, line in zip(texts, proc.stdout.splitlines(), strict=True):
        assert_close(json.loads(line), pigeon_reference.score(text, gt), text[:20])
