"""`pigeon eval` against a mock of a served VLM speaking the OpenAI
chat-completions wire protocol (tests/python/mock_vlm.py; a 7B model cannot
run here): scripted replies of every kind and the report counting exactly
what the mock answered; the request body field by field; an oracle-speaking
mock giving the SR of `pigeon agent run --policy oracle`; an endpoint down
at start and one that dies midway (then --resume); MCAP recordings read
back by the `mcap` package and `pigeon replay`; `pigeon eval compare`."""

import base64
import io
import json
import pathlib
import re
import socket
import subprocess
from collections import Counter

import jsonschema
import pytest
from mcap.reader import make_reader
from PIL import Image

from mock_vlm import SELECTIONS, MockVlm, token_entropy, tokens_of
from pigeon_cli import pigeon_bin, schema_validator as schema

BIN = pigeon_bin()
MODEL = "qwen2.5-vl-7b-pigeon"
# Each task cycles on its own, so the counts below do not hang on the order
# the episodes' decisions reach the mock (frontier selections and
# confirmations both start with "zero": #Out=0 and #Unconf. are never 0).
SCRIPT = {
    "*": ["ok", "zero", "garbage", "e500", "ok", "e429", "zero", "slow", "drop"],
    "frontier_select": ["zero", "ok", "garbage", "e500", "ok", "e429", "zero", "slow", "drop"],
    "object_confirm": ["zero", "ok", "garbage", "e500"],
}


def jsonl(path):
    return [json.loads(line) for line in pathlib.Path(path).read_text().splitlines() if line.strip()]


def write_config(path, vlm=None, eval=None, record=None):
    lines = []
    for table, keys in (("vlm", vlm), ("eval", eval), ("record", record)):
        if keys:
            lines.append(f"[{table}]")
            lines += [f"{k} = {json.dumps(v)}" for k, v in keys.items()]
    path.write_text("\n".join(lines) + "\n")
    return path


def pigeon_eval(episodes, out, url, config, *extra, check=True):
    r = subprocess.run(
        [BIN, "eval", "--episodes", str(episodes), "--endpoint", url, "--model", MODEL, "--config", str(config),
         "--out", str(out), "--log", "error", *map(str, extra)],
        capture_output=True, text=True, timeout=600,
    )
    if check:
        assert r.returncode == 0, r.stderr
    return r


@pytest.fixture(scope="module")
def episodes(tmp_path_factory):
    out = tmp_path_factory.mktemp("eval-ep") / "episodes.jsonl"
    # houses whose episodes ask every kind of question but stagnation reviews of floors
    subprocess.run([BIN, "episodes", "sample", "procedural:20..24", "--count", "6", "--seed", "2", "--out", str(out)],
                   check=True, capture_output=True)
    return out


@pytest.fixture(scope="module")
def scripted(episodes, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("eval-scripted")
    config = write_config(tmp / "eval.toml", vlm={"timeout_s": 2.0, "retries": 2, "backoff_ms": 10, "max_in_flight": 4,
                                                  "temperature": 0.25, "max_tokens": 300})
    with MockVlm("script", script=SCRIPT, delay=3.0, client_timeout=2.0) as mock:
        pigeon_eval(episodes, tmp / "out", mock.url, config)
    return tmp / "out", mock


def test_the_report_counts_exactly_what_the_mock_answered(scripted):
    out, mock = scripted
    assert mock.errors == []
    report = json.loads((out / "report.json").read_text())
    schema("eval-report.schema.json").validate(report)
    c = report["calls"]
    kinds = Counter(kind for kind, _, _ in mock.decisions)
    assert c["calls"] == len(mock.decisions) > 0
    assert c["answered"] == c["calls"] and c["failed"] == 0
    assert c["retries"] == kinds["e500"] + kinds["e429"] + kinds["slow"] + kinds["drop"]
    assert c["unreadable"] == kinds["garbage"]
    assert c["answered_zero"] == sum(1 for k, t, _ in mock.decisions if k == "zero" and t in SELECTIONS)
    assert c["answered_unconfirmed"] == sum(1 for k, t, _ in mock.decisions if k == "zero" and t == "object_confirm")
    assert c["selections"] == sum(1 for _, t, _ in mock.decisions if t in SELECTIONS)
    texts = [text for _, _, text in mock.decisions]
    assert c["mean_answer_chars"] == pytest.approx(sum(map(len, texts)) / len(texts))
    assert c["mean_completion_tokens"] == pytest.approx(sum(map(tokens_of, texts)) / len(texts))
    assert c["answers_with_usage"] == len(texts)
    # the mock sends logprobs (5 alternatives a token, asked for by default):
    # every token has the same entropy, so both means are it
    assert report["top_logprobs"] == 5
    assert c["answers_with_logprobs"] == len(texts)
    assert c["mean_token_entropy"] == pytest.approx(token_entropy(5), rel=1e-9)
    assert c["pooled_token_entropy"] == pytest.approx(token_entropy(5), rel=1e-9)
    by_task = Counter(t for _, t, _ in mock.decisions)
    assert by_task["frontier_select"] > 0 and by_task["object_confirm"] > 0
    assert c["answered_unconfirmed"] > 0 and c["answered_zero"] > 0
    n = report["overall"]["episodes"]
    for task, count in by_task.items():
        assert report["overall"]["calls_per_episode_by_task"][task] == pytest.approx(count / n)
    assert report["timing"]["peak_calls_in_flight"] <= 4
    assert mock.max_in_flight <= 4
    # the records add up to the report, and follow their schema
    rows = jsonl(out / "episodes.jsonl")
    assert len(rows) == n == 6
    for row in rows:
        schema("eval-episode.schema.json").validate(row)
    assert sum(r["vlm"]["calls"] for r in rows) == c["calls"]
    assert sum(r["policy_calls"] for r in rows) == c["calls"]
    assert report["overall"]["successes"] == sum(r["metrics"]["success"] for r in rows)
    schema("eval-run.schema.json").validate(json.loads((out / "run.json").read_text()))


def test_every_request_body_is_checked_field_by_field(scripted):
    _, mock = scripted
    assert mock.requests
    for body, sizes in mock.requests:
        assert set(body) == {"model", "messages", "temperature", "max_tokens", "stream", "logprobs", "top_logprobs"}
        assert body["logprobs"] is True and body["top_logprobs"] == 5
        assert body["model"] == MODEL
        assert body["temperature"] == 0.25
        assert body["max_tokens"] == 300
        assert body["stream"] is False
        [message] = body["messages"]
        assert message["role"] == "user"
        parts = message["content"]
        images = [p for p in parts if p["type"] == "image_url"]
        texts = [p for p in parts if p["type"] == "text"]
        assert len(images) + len(texts) == len(parts) and images
        prompt = "".join(p["text"] for p in texts)
        # one label per image ("View k:" for a camera view, "Map:" for the
        # agent's map), each image right after its label, at its size
        assert len(re.findall(r"(View \d+|Map):", prompt)) == len(images)
        k_image = 0
        for k, p in enumerate(parts):
            if p["type"] == "image_url":
                assert k > 0 and parts[k - 1]["type"] == "text"
                label = re.search(r"(View \d+|Map): ?$", parts[k - 1]["text"])
                assert label, parts[k - 1]["text"][-40:]
                url = p["image_url"]["url"]
                assert url.startswith("data:image/png;base64,")
                img = Image.open(io.BytesIO(base64.b64decode(url.split(",", 1)[1])))
                assert img.format == "PNG" and img.mode == "RGB"
                assert img.size == sizes[k_image]
                if label.group(1) == "Map":
                    assert img.size[0] == img.size[1]
                else:
                    assert img.size == (640, 480)
                k_image += 1


def test_report_md_and_png_are_written(scripted):
    out, _ = scripted
    md = (out / "report.md").read_text()
    report = json.loads((out / "report.json").read_text())
    assert "#Out=0" in md and "#Unconf." in md and "report.png" in md
    sr = report["overall"]["success_rate"]
    assert f"{sr['value']:.3f} [{sr['low']:.3f}, {sr['high']:.3f}]" in md
    png = Image.open(out / "report.png")
    assert png.format == "PNG" and png.size[0] >= 560 and png.size[1] >= 400


def oracle_answers(pictures, episode_ids):
    """(prompt, reply text) of every decision of an oracle run, in order."""
    words = {"true": "True", "false": "False", "unconfirmed": "Unconfirmed", "outdoor": "Outdoor"}
    answers = []
    for eid in episode_ids:
        files = sorted((pictures / eid).glob("d*_step*.txt"), key=lambda p: int(p.name[1:].split("_")[0]))
        for f in files:
            text = f.read_text()
            head, prompt = text.split("\n\n", 1)
            reply = json.loads(re.search(r"^reply: (.*)$", head, re.M).group(1))
            choice = reply["choice"]
            if "select" in choice:
                value = str(choice["select"])
            elif "confirm" in choice:
                value = words[choice["confirm"]]
            elif "stair" in choice:
                value = choice["stair"]
            else:
                value = "yes" if choice["yes_no"] else "no"
            # the request carries the prompt cut at its <image> tags
            answers.append((prompt[:-1].replace("<image>", ""), f"<think>The oracle knows.</think><answer>{value}</answer>"))
    return answers


@pytest.fixture(scope="module")
def oracle_run(episodes, tmp_path_factory):
    out = tmp_path_factory.mktemp("eval-oracle") / "run"
    subprocess.run([BIN, "agent", "run", "--episodes", str(episodes), "--policy", "oracle", "--threads", "1",
                    "--pictures", "1000", "--picture-episodes", "1000", "--out", str(out), "--log", "error"],
                   check=True, capture_output=True, text=True)
    return out


def test_an_oracle_speaking_mock_gives_the_oracles_success_rate(episodes, oracle_run, tmp_path):
    rows = jsonl(oracle_run / "episodes.jsonl")
    answers = oracle_answers(oracle_run / "pictures", [r["episode_id"] for r in rows])
    assert len(answers) == sum(r["policy_calls"] for r in rows) > 0
    config = write_config(tmp_path / "eval.toml", vlm={"max_in_flight": 1}, eval={"episodes_in_flight": 1})
    with MockVlm("answers", answers=answers) as mock:
        pigeon_eval(episodes, tmp_path / "out", mock.url, config)
    assert mock.errors == []
    assert len(mock.requests) == len(answers)
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    summary = json.loads((oracle_run / "summary.json").read_text())
    assert report["overall"]["success_rate"]["value"] == pytest.approx(summary["success_rate"], abs=1e-6)
    assert report["overall"]["spl"]["value"] == pytest.approx(summary["spl"], abs=1e-5)
    evaluated = jsonl(tmp_path / "out" / "episodes.jsonl")
    for a, b in zip(rows, evaluated):
        assert a["episode_id"] == b["episode_id"]
        assert a["metrics"] == b["metrics"], a["episode_id"]
    assert report["calls"]["unreadable"] == 0


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_an_endpoint_down_at_start_is_a_clear_error_before_any_episode(episodes, tmp_path):
    config = write_config(tmp_path / "eval.toml", vlm={"retries": 1, "backoff_ms": 10})
    url = f"http://127.0.0.1:{free_port()}"
    r = pigeon_eval(episodes, tmp_path / "out", url, config, check=False)
    assert r.returncode != 0
    assert "does not answer" in r.stderr and "no episode was run" in r.stderr and url in r.stderr
    assert not (tmp_path / "out").exists()
    # a server that serves another model is refused by name too
    with MockVlm("first", model="another-model") as mock:
        r = pigeon_eval(episodes, tmp_path / "out2", mock.url, config, check=False)
    assert r.returncode != 0 and "another-model" in r.stderr and MODEL in r.stderr
    assert mock.requests == []


def test_an_endpoint_that_dies_midway_leaves_finished_episodes_and_resume_completes(episodes, tmp_path):
    wide = write_config(tmp_path / "wide.toml", vlm={"max_in_flight": 4, "retries": 1, "backoff_ms": 10})
    config = write_config(tmp_path / "eval.toml", vlm={"max_in_flight": 1, "retries": 1, "backoff_ms": 10},
                          eval={"episodes_in_flight": 1})
    with MockVlm("first") as mock:
        pigeon_eval(episodes, tmp_path / "full", mock.url, wide)
    full = jsonl(tmp_path / "full" / "episodes.jsonl")
    with MockVlm("first", die_after=full[0]["policy_calls"] + 1) as mock:
        r = pigeon_eval(episodes, tmp_path / "out", mock.url, config, check=False)
    assert r.returncode != 0 and "--resume" in r.stderr, r.stderr
    finished = jsonl(tmp_path / "out" / "episodes.jsonl")
    assert 1 <= len(finished) < len(full)
    assert not (tmp_path / "out" / "report.json").exists()
    # a plain rerun is refused: the directory holds a run
    r = pigeon_eval(episodes, tmp_path / "out", "http://127.0.0.1:9", config, check=False)
    assert r.returncode != 0 and "--resume" in r.stderr
    with MockVlm("first") as mock:
        pigeon_eval(episodes, tmp_path / "out", mock.url, wide, "--resume")
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    assert report["timing"]["resumed_episodes"] == len(finished)
    resumed = jsonl(tmp_path / "out" / "episodes.jsonl")
    assert [r["episode_id"] for r in resumed] == [r["episode_id"] for r in full]
    assert [r["metrics"] for r in resumed] == [r["metrics"] for r in full]
    assert sum(r["vlm"]["calls"] for r in resumed) == sum(r["vlm"]["calls"] for r in full)
    # another model cannot finish this run
    r = subprocess.run([BIN, "eval", "--episodes", str(episodes), "--endpoint", "http://127.0.0.1:9", "--model", "m2",
                        "--out", str(tmp_path / "out"), "--resume"], capture_output=True, text=True)
    assert r.returncode != 0 and "`model`" in r.stderr


@pytest.fixture(scope="module")
def recorded(episodes, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("eval-record")
    one = tmp / "one.jsonl"
    one.write_text(episodes.read_text().splitlines()[0] + "\n")
    config = write_config(tmp / "eval.toml", vlm={"max_in_flight": 2}, record={"camera_every": 3})
    with MockVlm("first") as mock:
        pigeon_eval(one, tmp / "out", mock.url, config, "--record")
    return tmp / "out"


def test_recordings_are_read_back_by_the_mcap_package(recorded):
    [path] = list((recorded / "recordings").glob("*.mcap"))
    [row] = jsonl(recorded / "episodes.jsonl")
    assert path.name == f"{row['episode_id']}.mcap"
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        counts = Counter()
        schemas = {}
        for sch, channel, message in reader.iter_messages():
            assert sch.encoding == "jsonschema" and channel.message_encoding == "json"
            if channel.topic not in schemas:
                schemas[channel.topic] = (sch.name, jsonschema.Draft202012Validator(json.loads(sch.data)))
            schemas[channel.topic][1].validate(json.loads(message.data))
            counts[channel.topic] += 1
    names = {t: n for t, (n, _) in schemas.items()}
    assert names["/camera/rgb"] == names["/camera/depth"] == names["/agent/map"] == "foxglove.CompressedImage"
    assert names["/decision/image_1"] == "foxglove.CompressedImage"
    assert names["/tf"] == "foxglove.FrameTransform" and names["/scene"] == "foxglove.SceneUpdate"
    assert names["/pigeon/decision"] == "pigeon.Decision" and names["/pigeon/result"] == "pigeon.EpisodeResult"
    steps = row["metrics"]["steps"]
    assert counts["/pigeon/episode"] == counts["/pigeon/result"] == 1
    assert counts["/pigeon/step"] == steps and counts["/tf"] == steps
    assert counts["/camera/rgb"] == counts["/camera/depth"] == (steps + 2) // 3
    assert counts["/pigeon/decision"] == row["vlm"]["calls"] == row["policy_calls"] > 0
    assert summary.statistics.message_count == sum(counts.values())


def test_pigeon_replay_prints_the_decisions_and_writes_the_frames(recorded, tmp_path):
    [path] = list((recorded / "recordings").glob("*.mcap"))
    [row] = jsonl(recorded / "episodes.jsonl")
    r = subprocess.run([BIN, "replay", str(path), "--frames", str(tmp_path / "frames")],
                       capture_output=True, text=True, check=True)
    assert f"episode {row['episode_id']}" in r.stdout
    assert f"decisions ({row['policy_calls']})" in r.stdout
    frames = sorted((tmp_path / "frames" / "camera_rgb").glob("step_*.jpg"))
    assert len(frames) == (row["metrics"]["steps"] + 2) // 3
    assert Image.open(frames[0]).size == (640, 480)
    assert list((tmp_path / "frames" / "agent_map").glob("step_*.png"))
    r = subprocess.run([BIN, "replay", str(recorded / "report.json")], capture_output=True, text=True)
    assert r.returncode != 0 and "MCAP" in r.stderr


def test_compare_puts_eval_and_agent_run_directories_side_by_side(scripted, oracle_run, episodes, tmp_path):
    out, _ = scripted
    random_run = tmp_path / "random"
    subprocess.run([BIN, "agent", "run", "--episodes", str(episodes), "--policy", "random", "--out", str(random_run),
                    "--log", "error"], check=True, capture_output=True)
    r = subprocess.run([BIN, "eval", "compare", str(out), str(oracle_run), str(random_run)],
                       capture_output=True, text=True, check=True)
    lines = r.stdout.splitlines()
    assert lines[0] == f"| | {out.name} | {oracle_run.name} | random |"
    report = json.loads((out / "report.json").read_text())
    sr = report["overall"]["success_rate"]
    sr_row = next(line for line in lines if line.startswith("| SR |"))
    assert f"{sr['value']:.3f} [{sr['low']:.3f}, {sr['high']:.3f}]" in sr_row
    oracle = json.loads((oracle_run / "summary.json").read_text())
    assert f"{oracle['success_rate']:.3f}" in sr_row.split("|")[3]
    assert "Note:" not in r.stdout  # the same episodes everywhere
    r = subprocess.run([BIN, "eval", "compare", str(tmp_path)], capture_output=True, text=True)
    assert r.returncode != 0 and "neither report.json" in r.stderr


def test_the_eval_episode_schema_repeats_the_agent_episode_schema():
    agent = json.loads((pathlib.Path(__file__).resolve().parents[2] / "schemas" / "agent-episode.schema.json").read_text())
    ev = json.loads((pathlib.Path(__file__).resolve().parents[2] / "schemas" / "eval-episode.schema.json").read_text())
    for key, sub in agent["properties"].items():
        assert ev["properties"][key] == sub, key
    assert set(ev["required"]) == set(agent["required"]) | {"vlm", "seconds"}
