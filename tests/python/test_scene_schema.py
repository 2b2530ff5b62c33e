"""Real generated scenes, the committed fixtures and `pigeon scene stats`
output validate against the published JSON Schemas."""

import json
import subprocess

import jsonschema
import pytest

from pigeon_cli import ROOT, pigeon_bin, schema_validator as schema

BIN = pigeon_bin()


SCENE = schema("scene.schema.json")
STATS = schema("scene-stats.schema.json")


def run(*args):
    return subprocess.run([BIN, *args], check=True, capture_output=True, text=True)


@pytest.mark.parametrize("seed,floors", [(0, None), (1, None), (2, "1"), (3, "2"), (4, "3"), (77, None), (2026, "2")])
def test_generated_scene_and_stats_match_schemas(tmp_path, seed, floors):
    out = tmp_path / f"house-{seed}.json"
    args = ["scene", "generate", "--seed", str(seed), "--out", str(out)]
    if floors:
        args += ["--floors", floors]
    run(*args)
    scene = json.loads(out.read_text())
    SCENE.validate(scene)
    assert scene["source"] == {"kind": "procedural", "seed": seed, "generator_version": scene["source"]["generator_version"]}
    if floors:
        assert len(scene["floors"]) == int(floors)
        assert len(scene["stairs"]) == int(floors) - 1

    stats = json.loads(run("scene", "stats", str(out)).stdout)
    STATS.validate(stats)
    assert stats["floors"] == len(scene["floors"])
    assert stats["objects"] == sum(len(f["objects"]) for f in scene["floors"])
    assert sum(stats["rooms_by_type"].values()) == stats["rooms"]
    for goal in ["chair", "bed", "plant", "toilet", "tv_monitor", "sofa"]:
        assert stats["objects_by_category"].get(goal, 0) >= 1, goal


def test_generation_is_deterministic(tmp_path):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    run("scene", "generate", "--seed", "5", "--out", str(a))
    run("scene", "generate", "--seed", "5", "--out", str(b))
    assert a.read_bytes() == b.read_bytes()


def test_config_file_is_used(tmp_path):
    cfg = tmp_path / "cfg.toml"
    cfg.write_text("rooms = { min = 4, max = 4 }\nfloors = 1\n")
    out = tmp_path / "h.json"
    run("scene", "generate", "--seed", "9", "--config", str(cfg), "--out", str(out))
    scene = json.loads(out.read_text())
    assert sum(len(f["rooms"]) for f in scene["floors"]) == 4


def test_bad_config_is_refused_and_nothing_written(tmp_path):
    cfg = tmp_path / "cfg.toml"
    cfg.write_text("floors = 5\n")
    out = tmp_path / "h.json"
    r = subprocess.run([BIN, "scene", "generate", "--seed", "1", "--config", str(cfg), "--out", str(out)],
                       capture_output=True, text=True)
    assert r.returncode != 0
    assert "floors" in r.stderr and "cfg.toml" in r.stderr
    assert not out.exists()


@pytest.mark.parametrize("name", sorted(p.name for p in (ROOT / "datasets" / "scenes").glob("*.json")))
def test_fixtures_match_schema(name):
    path = ROOT / "datasets" / "scenes" / name
    SCENE.validate(json.loads(path.read_text()))
    STATS.validate(json.loads(run("scene", "stats", str(path)).stdout))


def test_schema_rejects_unknown_fields_and_categories():
    scene = json.loads((ROOT / "datasets" / "scenes" / "two-room-house.json").read_text())
    scene["floors"][0]["objects"][0]["category"] = "hammock"
    with pytest.raises(jsonschema.ValidationError):
        SCENE.validate(scene)
    scene = json.loads((ROOT / "datasets" / "scenes" / "two-room-house.json").read_text())
    scene["floors"][0]["colour"] = "red"
    with pytest.raises(jsonschema.ValidationError):
        SCENE.validate(scene)


def test_stats_reports_bad_file_by_name(tmp_path):
    bad = tmp_path / "broken.json"
    bad.write_text('{"format_version": 1, "id": "x"}')
    r = subprocess.run([BIN, "scene", "stats", str(bad)], capture_output=True, text=True)
    assert r.returncode != 0
    assert "broken.json" in r.stderr and "source" in r.stderr
