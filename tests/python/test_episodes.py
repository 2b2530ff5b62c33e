"""Real `pigeon episodes sample` and `pigeon sim walk` output validated
against schemas/episode.schema.json, walk-log.schema.json and
episode-metrics.schema.json, plus the command-line behaviour users rely on
(determinism, limits, clear errors, nothing half-written)."""

import json
import pathlib
import subprocess

import pytest

from pigeon_cli import ROOT, pigeon_bin, schema_validator as schema

BIN = pigeon_bin()


def pigeon(*args, check=True):
    r = subprocess.run([BIN, *map(str, args)], capture_output=True, text=True, timeout=600)
    if check and r.returncode != 0:
        raise AssertionError(f"pigeon {' '.join(map(str, args))} failed:\n{r.stderr}")
    return r


def jsonl(path):
    return [json.loads(line) for line in pathlib.Path(path).read_text().splitlines() if line.strip()]


@pytest.fixture(scope="module")
def house(tmp_path_factory):
    d = tmp_path_factory.mktemp("scenes")
    path = d / "house.json"
    pigeon("scene", "generate", "--seed", 11, "--floors", 2, "--out", path)
    return path


@pytest.fixture(scope="module")
def episodes(house, tmp_path_factory):
    out = tmp_path_factory.mktemp("ep") / "episodes.jsonl"
    pigeon("episodes", "sample", house, "procedural:0..2", "--count", 30, "--seed", 5, "--out", out)
    return out


def test_sampled_episodes_match_the_schema(episodes):
    v = schema("episode.schema.json")
    rows = jsonl(episodes)
    assert len(rows) == 30
    for row in rows:
        v.validate(row)
    assert len({r["episode_id"] for r in rows}) == 30
    assert len({r["scene_id"] for r in rows}) == 3


def test_sampling_respects_distance_and_balances_categories(episodes):
    rows = jsonl(episodes)
    assert all(r["info"]["geodesic_distance"] >= 1.0 for r in rows)
    counts = {}
    for r in rows:
        counts[r["goal_category"]] = counts.get(r["goal_category"], 0) + 1
    assert set(counts) <= {"chair", "bed", "plant", "toilet", "tv_monitor", "sofa"}
    assert max(counts.values()) - min(counts.values()) <= 1, counts


def test_sampling_is_deterministic_for_a_seed(house, tmp_path):
    a, b, c = tmp_path / "a.jsonl", tmp_path / "b.jsonl", tmp_path / "c.jsonl"
    for out, seed in ((a, 9), (b, 9), (c, 10)):
        pigeon("episodes", "sample", house, "--count", 12, "--seed", seed, "--min-distance", 2.0, "--out", out)
    assert a.read_bytes() == b.read_bytes()
    assert a.read_bytes() != c.read_bytes()
    assert all(r["info"]["geodesic_distance"] >= 2.0 for r in jsonl(a))


def test_impossible_request_errors_and_writes_nothing(house, tmp_path):
    out = tmp_path / "none.jsonl"
    r = pigeon("episodes", "sample", house, "--count", 5, "--min-distance", 500, "--out", out, check=False)
    assert r.returncode != 0
    assert "only 0 of 5 episodes" in r.stderr
    assert not out.exists()
    r = pigeon("episodes", "sample", tmp_path / "missing.json", "--count", 5, "--out", out, check=False)
    assert r.returncode != 0 and "missing.json" in r.stderr


def walk(house, out, *extra):
    return pigeon("sim", "walk", house, "--out", out, *extra)


def test_walk_log_and_metrics_match_the_schemas(house, episodes, tmp_path):
    ep = jsonl(episodes)[0]
    start = f"{ep['start']['x']},{ep['start']['y']},{ep['start']['yaw'] * 57.29577951308232},{ep['start']['floor']}"
    out = tmp_path / "walk"
    walk(ep["scene_path"], out, "--actions", "2F,L,R,U,D,3F,S", "--start", start, "--goal", ep["goal_category"])
    log_schema = schema("walk-log.schema.json")
    lines = jsonl(out / "walk.jsonl")
    assert len(lines) == 11
    for line in lines:
        log_schema.validate(line)
        assert (out / line["frame"]).is_file()
    assert lines[0]["action"] is None and lines[-1]["action"] == "STOP"
    assert lines[-1]["ended"] == "stopped"
    metrics = json.loads((out / "metrics.json").read_text())
    schema("episode-metrics.schema.json").validate(metrics)
    assert metrics["steps"] == 10 and metrics["stopped"] is True
    assert abs(metrics["start_goal_distance"] - ep["info"]["geodesic_distance"]) < 1e-3


def test_walk_without_goal_or_frames(house, tmp_path):
    out = tmp_path / "plain"
    walk(house, out, "--actions", "F,F,L", "--no-frames")
    lines = jsonl(out / "walk.jsonl")
    v = schema("walk-log.schema.json")
    for line in lines:
        v.validate(line)
        assert "distance_to_goal" not in line and "frame" not in line
    assert not (out / "metrics.json").exists()
    assert not list(out.glob("*.png"))


def test_walk_rejects_bad_actions_before_writing(house, tmp_path):
    out = tmp_path / "bad"
    r = pigeon("sim", "walk", house, "--out", out, "--actions", "F,S,F", check=False)
    assert r.returncode != 0 and "after STOP" in r.stderr
    r = pigeon("sim", "walk", house, "--out", out, "--actions", "F,Q", check=False)
    assert r.returncode != 0 and "unknown action 'Q'" in r.stderr
    assert not out.exists()


def test_walk_replays_an_episode(episodes, tmp_path):
    ep = jsonl(episodes)[3]
    out = tmp_path / "replay"
    pigeon("sim", "walk", "--episode", f"{episodes}#{ep['episode_id']}", "--actions", "L,F,S", "--out", out,
           "--no-frames")
    first = jsonl(out / "walk.jsonl")[0]
    assert (first["x"], first["y"], first["floor"]) == (ep["start"]["x"], ep["start"]["y"], ep["start"]["floor"])
    metrics = json.loads((out / "metrics.json").read_text())
    schema("episode-metrics.schema.json").validate(metrics)
    assert metrics["start_goal_distance"] == ep["info"]["geodesic_distance"]
    r = pigeon("sim", "walk", "--episode", f"{episodes}#nope", "--actions", "S", "--out", out, check=False)
    assert r.returncode != 0 and "no episode with episode_id 'nope'" in r.stderr
