"""`pigeon eval offline` against the chat-completions mock
(tests/python/mock_vlm.py): a corpus's validation rows go out with their
stored images byte for byte and their prompt, and the report's means per
task equal what `pigeon score` (the same reward engine) gives the mock's
replies against the rows' targets, read back with pyarrow."""

import base64
import json
import subprocess
from collections import defaultdict

import pyarrow.parquet as pq
import pytest

from mock_vlm import MockVlm
from pigeon_cli import pigeon_bin, schema_validator as schema

BIN = pigeon_bin()
MODEL = "qwen2.5-vl-7b-pigeon"


def corpus(tmp_path_factory, layout):
    out = tmp_path_factory.mktemp(f"offline-{layout}") / "corpus"
    subprocess.run([BIN, "dataset", "example", "--out", str(out), "--layout", layout, "--log", "error"],
                   check=True, capture_output=True)
    return out


def val_rows(path, layout):
    """(task, prompt with <image> tags, image bytes, answer JSON) of the val split, in shard order."""
    manifest = json.loads((path / "manifest.json").read_text())
    rows = []
    for shard in manifest["shards"]:
        if shard["split"] != "val":
            continue
        for r in pq.read_table(path / shard["file"]).to_pylist():
            images = [i["bytes"] for i in r["images"]]
            if layout == "easyr1":
                rows.append((r["task"], r["prompt"], images, r["answer"]))
            else:  # trl: text parts and image parts
                parts = r["prompt"][0]["content"]
                prompt = "".join("<image>" if p["type"] == "image" else p["text"] for p in parts)
                rows.append((r["task"], prompt, images, r["answer"]))
    return rows


def offline(path, url, *extra, check=True):
    r = subprocess.run([BIN, "eval", "offline", "--corpus", str(path), "--split", "val", "--endpoint", url,
                        "--model", MODEL, "--log", "error", *map(str, extra)],
                       capture_output=True, text=True, timeout=300)
    if check:
        assert r.returncode == 0, r.stderr
    return r


def expected_means(rows, text, tmp_path):
    lines = [json.dumps({"response": text, "ground_truth": answer}) for _, _, _, answer in rows]
    (tmp_path / "scores-in.jsonl").write_text("\n".join(lines) + "\n")
    out = subprocess.run([BIN, "score", "--input", str(tmp_path / "scores-in.jsonl")],
                         check=True, capture_output=True, text=True).stdout
    scores = [json.loads(line) for line in out.splitlines() if line.strip()]
    by_task = defaultdict(list)
    for (task, _, _, _), s in zip(rows, scores):
        by_task[task].append(s)
    return {t: {k: sum(s[k] for s in v) / len(v) for k in ("overall", "accuracy", "format")} | {"rows": len(v)}
            for t, v in by_task.items()}


@pytest.mark.parametrize("layout", ["easyr1", "trl"])
def test_rows_go_out_as_stored_and_are_scored_by_the_reward_engine(layout, tmp_path_factory, tmp_path):
    path = corpus(tmp_path_factory, layout)
    rows = val_rows(path, layout)
    assert rows
    with MockVlm("first") as mock:
        r = offline(path, mock.url, "--out", tmp_path / "offline.json")
    assert mock.errors == []
    report = json.loads((tmp_path / "offline.json").read_text())
    schema("eval-offline.schema.json").validate(report)
    assert report["rows_in_split"] == len(rows) == report["overall"]["rows"] == len(mock.requests)
    # every request is a row: its prompt (cut at the tags) and its images, byte for byte
    sent = []
    for body, _ in mock.requests:
        parts = body["messages"][0]["content"]
        prompt = "".join(p["text"] if p["type"] == "text" else "<image>" for p in parts)
        images = [base64.b64decode(p["image_url"]["url"].split(",", 1)[1]) for p in parts if p["type"] == "image_url"]
        sent.append((prompt, images))
    stored = [(prompt, images) for _, prompt, images, _ in rows]
    assert sorted(sent) == sorted(stored)
    text = "<think>Marker 1 leads on.</think><answer>1</answer>"
    expected = expected_means(rows, text, tmp_path)
    assert set(report["per_task"]) == set(expected)
    for task, e in expected.items():
        got = report["per_task"][task]
        assert got["rows"] == e["rows"] and got["failed"] == 0
        for k in ("overall", "accuracy", "format"):
            assert got[k] == pytest.approx(e[k]), (task, k)
    assert "| **all** |" in r.stdout and f"{report['overall']['overall']:.3f}" in r.stdout
    assert report["calls"]["answered"] == len(rows) and report["calls"]["mean_completion_tokens"] is not None


def test_samples_and_unreadable_replies(tmp_path_factory, tmp_path):
    path = corpus(tmp_path_factory, "easyr1")
    with MockVlm("garbage") as mock:
        offline(path, mock.url, "--samples", 4, "--out", tmp_path / "o.json")
    report = json.loads((tmp_path / "o.json").read_text())
    assert len(mock.requests) == report["overall"]["rows"] == 4
    assert report["overall"]["accuracy"] == 0 and report["overall"]["format"] == 0
    # a server that is not there: a clear error before any row
    quick = tmp_path / "quick.toml"
    quick.write_text("[vlm]\nretries = 1\nbackoff_ms = 10\n")
    r = offline(path, "http://127.0.0.1:9", "--config", quick, check=False)
    assert r.returncode != 0 and "does not answer" in r.stderr
    r = offline(tmp_path, "http://127.0.0.1:9", check=False)
    assert r.returncode != 0 and "manifest" in r.stderr
