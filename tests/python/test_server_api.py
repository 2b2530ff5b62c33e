"""The reward server's HTTP API against the real binary: golden vectors,
JSON Schemas of every request and answer, the OpenAPI document, errors,
limits, metrics and the configuration file."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import jsonschema
import pytest
from openapi_spec_validator import validate as validate_openapi

from conftest import ROOT, Server

SCHEMAS = ROOT / "schemas"
GOLDEN = [json.loads(l) for l in (ROOT / "reward-tests" / "golden.jsonl").read_text("utf-8").splitlines() if l.strip()]
SCORED = [c for c in GOLDEN if "expected" in c]
GT = '{"v":1,"task":"frontier_select","candidates":[1,2,3],"distances":[2.0,4.0,null]}'
TOL = 1e-9


def schema(name: str) -> jsonschema.protocols.Validator:
    doc = json.loads((SCHEMAS / name).read_text("utf-8"))
    cls = jsonschema.validators.validator_for(doc)
    cls.check_schema(doc)
    return cls(doc)


def close(got: dict, want: dict) -> bool:
    return set(got) == {"overall", "accuracy", "format"} and all(abs(got[k] - want[k]) < TOL for k in got)


def test_golden_batch_in_order_matches_expected(pigeon_server: Server):
    plain = [c for c in SCORED if "config" not in c]
    body = {"items": [{"response": c["response"], "ground_truth": c["ground_truth"]} for c in plain]}
    schema("reward-request.schema.json").validate(body)
    status, got, _ = pigeon_server.post("/v1/rewards", body)
    assert status == 200, got
    schema("reward-response.schema.json").validate(got)
    assert len(got["results"]) == len(plain)
    for case, result in zip(plain, got["results"]):
        assert close(result, case["expected"]), (case["name"], result, case["expected"])


def test_golden_single_with_config_and_errors(pigeon_server: Server):
    request_schema, response_schema = schema("reward-request.schema.json"), schema("reward-response.schema.json")
    for case in GOLDEN:
        body = {"response": case["response"], "ground_truth": case["ground_truth"]}
        if "config" in case:
            body["config"] = case["config"]
        request_schema.validate(body)
        status, got, _ = pigeon_server.post("/v1/reward", body)
        response_schema.validate(got)
        if "expected_error" in case:
            field = case["expected_error"]["field"]
            assert status == 400, (case["name"], got)
            assert got["code"] == "invalid_ground_truth"
            assert got["field"] == ("ground_truth" if field == "$" else f"ground_truth.{field}"), (case["name"], got)
        else:
            assert status == 200 and close(got, case["expected"]), (case["name"], got)


@pytest.mark.parametrize(
    "path,body,status,code,item,field",
    [
        ("/v1/rewards", {"items": [{"response": "r", "ground_truth": GT}, {"response": "r"}]}, 400, "missing_field", 1, "ground_truth"),
        ("/v1/rewards", {"items": [{"response": "r", "ground_truth": '{"v":1,"task":"frontier_select","candidates":[1],"distances":["x"]}'}]}, 400, "invalid_ground_truth", 0, "ground_truth.distances[0]"),
        ("/v1/rewards", {"items": [{"response": "r", "ground_truth": GT}], "config": {"selection_mode": "greedy"}}, 400, "invalid_config", None, "config.selection_mode"),
        ("/get_reward", {"query": ["q"], "labels": []}, 400, "length_mismatch", None, "labels"),
        ("/v1/reward", b"{not json", 400, "invalid_json", None, None),
    ],
)
def test_bad_requests_name_item_and_field(pigeon_server: Server, path, body, status, code, item, field):
    got_status, got, _ = pigeon_server.post(path, body)
    schema("reward-response.schema.json").validate(got)
    assert (got_status, got["code"], got["item"], got["field"]) == (status, code, item, field), got


def test_wrong_content_type_is_415(pigeon_server: Server):
    status, got, _ = pigeon_server.post("/v1/rewards", {"items": []}, content_type="text/plain")
    assert status == 415 and got["code"] == "unsupported_media_type"


def test_unreadable_response_is_never_an_error(pigeon_server: Server):
    items = [{"response": r, "ground_truth": GT} for r in ["", "\x00\ufffd", "<answer>", "🙂" * 5000, "<think>" * 3000]]
    status, got, _ = pigeon_server.post("/v1/rewards", {"items": items})
    assert status == 200
    assert all(r["format"] == 0.0 for r in got["results"])


def test_body_limit_is_413_json(start_server):
    server = start_server("--max-body-bytes", "4096")
    body = {"items": [{"response": "x" * 8000, "ground_truth": GT}]}
    status, got, _ = server.post("/v1/rewards", body)
    assert status == 413, got
    schema("reward-response.schema.json").validate(got)
    assert got["code"] == "payload_too_large"


def test_default_limit_takes_an_easyr1_batch_of_2560_2kb_items(pigeon_server: Server):
    items = [{"response": "<think>" + "a" * 2000 + "</think><answer>1</answer>", "ground_truth": GT}] * 2560
    status, got, _ = pigeon_server.post("/v1/rewards", {"items": items})
    assert status == 200 and len(got["results"]) == 2560
    assert got["results"][0] == {"overall": 1.0, "accuracy": 1.0, "format": 1.0}


def test_openapi_document_is_valid_and_covers_every_route(pigeon_server: Server):
    status, text, headers = pigeon_server.get("/openapi.json")
    assert status == 200 and headers["Content-Type"].startswith("application/json")
    doc = json.loads(text)
    validate_openapi(doc)
    assert doc["openapi"].startswith("3.")
    assert set(doc["paths"]) == {"/v1/rewards", "/v1/reward", "/get_reward", "/healthz", "/metrics", "/openapi.json"}
    # Its schemas are those of schemas/ (same definitions, OpenAPI $ref style).
    for name, file in [("BatchRequest", "reward-request.schema.json"), ("Score", "reward-response.schema.json"),
                       ("Error", "reward-response.schema.json"), ("GetRewardRequest", "openrlhf-request.schema.json"),
                       ("GetRewardResponse", "openrlhf-response.schema.json")]:
        on_disk = json.loads((SCHEMAS / file).read_text("utf-8"))["$defs"][name]
        as_served = json.loads(json.dumps(doc["components"]["schemas"][name]).replace("#/components/schemas/", "#/$defs/"))
        assert as_served == on_disk, name


def test_healthz_and_metrics(pigeon_server: Server):
    status, text, _ = pigeon_server.get("/healthz")
    assert status == 200 and json.loads(text)["status"] == "ok"
    pigeon_server.post("/v1/rewards", {"items": [{"response": "<think>a</think><answer>1</answer>", "ground_truth": GT}]})
    status, text, headers = pigeon_server.get("/metrics")
    assert status == 200 and headers["Content-Type"].startswith("text/plain")
    for needle in [
        'pigeon_http_requests_total{route="/v1/rewards",status="200"}',
        'pigeon_http_request_duration_seconds_bucket{route="/v1/rewards",le="0.05"}',
        'pigeon_items_scored_total{task="frontier_select"}',
        'pigeon_reward_overall_mean{task="frontier_select"}',
        "pigeon_requests_in_flight",
        "pigeon_requests_queued",
    ]:
        assert needle in text, needle


def test_example_config_matches_its_schema_and_serves(start_server):
    example = ROOT / "docs" / "examples" / "serve.toml"
    schema("server-config.schema.json").validate(tomllib.loads(example.read_text("utf-8")))
    server = start_server("--config", str(example))
    status, got, _ = server.post("/v1/reward", {"response": "<think>a</think><answer>1</answer>", "ground_truth": GT})
    assert status == 200 and got["overall"] == 1.0


def test_config_file_reward_table_and_cli_override(start_server, tmp_path: Path):
    config = tmp_path / "serve.toml"
    config.write_text('[server]\nmax_body_bytes = 100\n[reward]\nformat_weight = 0.5\n', "utf-8")
    schema("server-config.schema.json").validate(tomllib.loads(config.read_text("utf-8")))
    server = start_server("--config", str(config), "--max-body-bytes", "100000")
    status, got, _ = server.post("/v1/reward", {"response": "<answer>3</answer>", "ground_truth": GT})
    assert status == 200, got  # the flag lifted the file's 100-byte limit
    assert got == {"overall": 0.0, "accuracy": 0.0, "format": 0.0}
    status, got, _ = server.post("/v1/reward", {"response": "<think>a</think><answer>3</answer>", "ground_truth": GT})
    assert got == {"overall": 0.5, "accuracy": 0.0, "format": 1.0}


def test_bad_config_file_fails_naming_file_and_key(start_server, tmp_path: Path):
    config = tmp_path / "bad.toml"
    config.write_text("[reward]\nformat_weight = 1.5\n", "utf-8")
    server = start_server("--config", str(config), wait=False)
    assert server.proc.wait(timeout=20) != 0
    err = server.proc.stderr.read().decode()
    assert "bad.toml" in err and "format_weight" in err, err


def test_lone_surrogates_in_responses_are_scored_as_replacement_characters(pigeon_server: Server):
    """Python's json.dumps writes a lone surrogate (what surrogateescape
    decoding leaves in a str) as a \\udcXX escape: the response is scored with
    it read as U+FFFD, like the reference scorer reads it; a ground truth
    with one stays an error."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("pigeon_reference", ROOT / "integrations" / "reference" / "pigeon_reference.py")
    ref = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(ref)
    sel = '{"v":1,"task":"frontier_select","candidates":[1,2,3],"distances":[2.0,4.0,null]}'
    responses = [
        b"<think>caf\xe9 \xff</think><answer>1</answer>".decode("utf-8", "surrogateescape"),
        "<think>\ud800 high, then a pair \ud83d\ude00</think>\n<answer>2</answer>",
        "\udc80<answer>3</answer>",
        "<think>x</think><answer>Marker 1\ud83d</answer>",
    ]
    for config in ({}, {"selection_mode": "random"}):
        body = json.dumps({"items": [{"response": r, "ground_truth": sel} for r in responses], "config": config})
        assert "\\udce9" in body and "\\ud800" in body
        status, got, _ = pigeon_server.post("/v1/rewards", body.encode("ascii"))
        assert status == 200, got
        want = [ref.score(r, sel, config) for r in responses]
        for g, w in zip(got["results"], want):
            assert close(g, w), (g, w)
    assert got["results"][0]["format"] == 1.0
    status, got, _ = pigeon_server.post("/v1/reward", json.dumps({"response": responses[1], "ground_truth": sel}).encode())
    assert status == 200 and close(got, ref.score(responses[1], sel)), got
    query = "<|im_start|>user\nq\udc80<|im_end|>\n<|im_start|>assistant\n" + responses[0] + "<|im_end|>"
    status, got, _ = pigeon_server.post("/get_reward", json.dumps({"query": [query], "prompts": ["q\udc80"], "labels": [sel]}).encode())
    assert status == 200 and got["rewards"] == pytest.approx([ref.score(responses[0], sel)["overall"]], abs=TOL), got
    # Ground truths stay strict.
    bad_gt = json.dumps({"v": 1, "task": "floor_switch", "should_switch": True, "goal": "\ud800"})
    status, got, _ = pigeon_server.post("/v1/rewards", json.dumps({"items": [{"response": "r", "ground_truth": bad_gt}]}).encode())
    assert (status, got["code"], got["item"], got["field"]) == (400, "invalid_ground_truth", 0, "ground_truth"), got
    body = json.dumps({"items": [{"response": "r", "ground_truth": json.loads(bad_gt)}]})
    status, got, _ = pigeon_server.post("/v1/rewards", body.encode())
    assert status == 400 and got["code"] == "invalid_json", got
