"""`pigeon agent run --policy vlm` against a mock of a served VLM that speaks
the OpenAI chat-completions wire protocol (tests/python/mock_vlm.py; a 7B
model cannot run here). Checks what crosses the wire (every request matches
schemas/vlm-chat-request.schema.json, one image per decision image, PNG
by default and JPEG when configured,
the model name and the API key), that answers drive the agent (marker 1
every time gives the same episodes twice, and the same episodes as a server
that fails each request once and is retried), and that a server that is
down or answers prose costs counted unreadable replies, never a crash."""

import json
import os
import pathlib
import subprocess

import pytest

from mock_vlm import MockVlm
from pigeon_cli import pigeon_bin, schema_validator as schema

BIN = pigeon_bin()


def jsonl(path):
    return [json.loads(line) for line in pathlib.Path(path).read_text().splitlines() if line.strip()]


def run(episodes, out, url, *extra, env=None, check=True):
    r = subprocess.run(
        [BIN, "agent", "run", "--episodes", str(episodes), "--policy", "vlm", "--endpoint", url,
         "--model", "qwen2.5-vl-7b-pigeon", "--out", str(out), "--log", "warn", *map(str, extra)],
        capture_output=True, text=True, timeout=600, env=env,
    )
    if check:
        assert r.returncode == 0, r.stderr
    return r


@pytest.fixture(scope="module")
def episodes(tmp_path_factory):
    out = tmp_path_factory.mktemp("vlm-ep") / "episodes.jsonl"
    subprocess.run([BIN, "episodes", "sample", "procedural:0..2", "--count", "3", "--seed", "4", "--out", str(out)],
                   check=True, capture_output=True)
    return out


@pytest.fixture(scope="module")
def first_run(episodes, tmp_path_factory):
    with MockVlm("first") as mock:
        out = tmp_path_factory.mktemp("vlm-first")
        r = run(episodes, out, mock.url, "--threads", 2)
    return out, mock, r


def test_every_request_is_a_valid_chat_completion_with_the_decisions_images(first_run):
    out, mock, _ = first_run
    assert mock.errors == []
    rows = jsonl(out / "episodes.jsonl")
    calls = sum(r["policy_calls"] for r in rows)
    assert calls > 0 and len(mock.requests) == calls
    for body, sizes in mock.requests:
        assert body["model"] == "qwen2.5-vl-7b-pigeon"
        assert body["temperature"] == 0
        text = "".join(p.get("text", "") for p in body["messages"][0]["content"])
        assert "<image>" not in text
        # the prompt names its views; one image per view, camera views at the camera's size
        assert 1 <= len(sizes) <= 6
        assert any(s == (640, 480) for s in sizes) or len(sizes) == 1
    assert set(mock.formats) == {"PNG"}, "decision images are sent as PNG by default"


def test_answers_drive_the_agent_and_are_counted(first_run):
    out, _, r = first_run
    rows = jsonl(out / "episodes.jsonl")
    summary = json.loads((out / "summary.json").read_text())
    schema("agent-summary.schema.json").validate(summary)
    for row in rows:
        schema("agent-episode.schema.json").validate(row)
        # "1" is no answer to a confirmation (a word is expected), and an
        # answer to everything else
        assert row["unreadable_replies"] == row["decisions"].get("object_confirm", 0)
    assert summary["policy"] == "vlm"
    assert "vlm:" in r.stderr and "calls" in r.stderr


def test_the_same_answers_give_the_same_episodes_and_retries_change_nothing(episodes, first_run, tmp_path):
    out, _, _ = first_run
    with MockVlm("flaky") as mock:
        # JPEG this time: how the images travel changes nothing the agent does
        again = run(episodes, tmp_path / "flaky", mock.url, "--threads", 1, "--vlm-config", write_config(
            tmp_path, backoff_ms=5, image_encoding="jpeg", jpeg_quality=85))
    assert mock.errors == []
    assert mock.formats and set(mock.formats) == {"JPEG"}
    assert (tmp_path / "flaky" / "episodes.jsonl").read_bytes() == (out / "episodes.jsonl").read_bytes()
    assert mock.attempts == 2 * len(mock.requests)
    assert "retries" in again.stderr


def write_config(tmp_path, **keys):
    path = tmp_path / "vlm.toml"
    lines = ["[vlm]"] + [f"{k} = {json.dumps(v)}" for k, v in keys.items()]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_a_server_that_is_down_or_answers_prose_costs_unreadable_replies(episodes, tmp_path):
    for mode in ("down", "garbage"):
        with MockVlm(mode) as mock:
            out = tmp_path / mode
            run(episodes, out, mock.url, "--vlm-config", write_config(tmp_path, retries=1, backoff_ms=5))
        rows = jsonl(out / "episodes.jsonl")
        for row in rows:
            assert row["unreadable_replies"] == row["policy_calls"], (mode, row)
            selections = row["decisions"].get("frontier_select", 0) + row["decisions"].get("stair_select", 0)
            assert row["unsure_selections"] == selections


def test_the_api_key_comes_from_the_environment(episodes, tmp_path):
    with MockVlm("first", token="sk-test-123") as mock:
        env = dict(os.environ, PIGEON_TEST_VLM_KEY="sk-test-123")
        cfg = write_config(tmp_path, api_key_env="PIGEON_TEST_VLM_KEY")
        run(episodes, tmp_path / "key", mock.url, "--vlm-config", cfg, env=env)
        answered = len(mock.requests)
        # without the key every call is refused (401 is not retried) and counted
        run(episodes, tmp_path / "nokey", mock.url, "--vlm-config", cfg)
    assert answered > 0 and len(mock.requests) == answered
    rows = jsonl(tmp_path / "nokey" / "episodes.jsonl")
    assert all(r["unreadable_replies"] == r["policy_calls"] for r in rows)


def test_requests_in_flight_stay_within_the_bound(episodes, tmp_path):
    with MockVlm("slow", delay=0.05) as mock:
        run(episodes, tmp_path / "bound", mock.url, "--threads", 3,
            "--vlm-config", write_config(tmp_path, max_in_flight=2))
    assert 1 <= mock.max_in_flight <= 2


def test_bad_vlm_settings_fail_naming_the_key(episodes, tmp_path):
    r = run(episodes, tmp_path / "x", "localhost:8000", check=False)
    assert r.returncode != 0 and "`endpoint`" in r.stderr
    bad = tmp_path / "bad.toml"
    bad.write_text("[vlm]\ntemprature = 0.2\n")
    r = run(episodes, tmp_path / "y", "http://127.0.0.1:9", "--vlm-config", bad, check=False)
    assert r.returncode != 0 and "temprature" in r.stderr
    r = subprocess.run([BIN, "agent", "run", "--episodes", str(episodes), "--policy", "oracle", "--model", "m",
                        "--out", str(tmp_path / "z")], capture_output=True, text=True)
    assert r.returncode != 0 and "--policy vlm" in r.stderr
