"""`pigeon scene distance` prints JSON that matches
schemas/distance-query.schema.json, with null (never a number) for an
unreachable goal, and `pigeon scene bev` writes a PNG."""

import json
import subprocess
from pathlib import Path

import jsonschema
import pytest

from pigeon_cli import ROOT, pigeon_bin


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([pigeon_bin(), *args], capture_output=True, text=True, timeout=120)


SCHEMA = json.loads((ROOT / "schemas" / "distance-query.schema.json").read_text("utf-8"))


def validate(doc: dict) -> None:
    jsonschema.Draft202012Validator.check_schema(SCHEMA)
    jsonschema.validate(doc, SCHEMA, cls=jsonschema.Draft202012Validator)


@pytest.fixture(scope="module")
def house(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("truth") / "house.json"
    r = run("scene", "generate", "--seed", "5", "--floors", "2", "--out", str(out))
    assert r.returncode == 0, r.stderr
    return out


def walkable_start(house: Path) -> tuple[float, float]:
    """A walkable point in the largest room on floor 0: the first point of a
    grid over the room (centre first) that the CLI itself reports as
    navigable, since furniture may stand at the room's centre."""
    scene = json.loads(house.read_text("utf-8"))
    def area(poly):
        return abs(sum(a[0] * b[1] - b[0] * a[1] for a, b in zip(poly, poly[1:] + poly[:1]))) / 2
    room = max(scene["floors"][0]["rooms"], key=lambda r: area(r["polygon"]))
    xs = [p[0] for p in room["polygon"]]
    ys = [p[1] for p in room["polygon"]]
    cx, cy = (min(xs) + max(xs)) / 2, (min(ys) + max(ys)) / 2
    candidates = [(cx, cy)] + [
        (min(xs) + (max(xs) - min(xs)) * i / 8, min(ys) + (max(ys) - min(ys)) * j / 8)
        for i in range(1, 8)
        for j in range(1, 8)
    ]
    for x, y in candidates:
        r = run("scene", "distance", str(house), "--category", "chair", "--from", f"{x},{y},0")
        assert r.returncode == 0, r.stderr
        if json.loads(r.stdout)["navigable"]:
            return x, y
    pytest.fail(f"no walkable point found in room {room['id']} of {house}")


def test_reachable_answer_matches_schema(house):
    x, y = walkable_start(house)
    found = 0
    for category in ["chair", "bed", "toilet", "sofa", "plant", "tv_monitor"]:
        r = run("scene", "distance", str(house), "--category", category, "--from", f"{x},{y},0")
        assert r.returncode == 0, r.stderr
        doc = json.loads(r.stdout)
        validate(doc)
        assert doc["category"] == category
        assert doc["from"] == {"x": pytest.approx(x), "y": pytest.approx(y), "floor": 0}
        if doc["distance"] is not None:
            found += 1
            assert doc["floor"] in doc["goal_floors"]
            assert isinstance(doc["object"], str)
            assert doc["goal_on_floor"] == (0 in doc["goal_floors"])
    assert found >= 4


def test_unreachable_is_null(house):
    # far outside the house: nothing can be reached from there
    r = run("scene", "distance", str(house), "--category", "bed", "--from", "-500,-500")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    validate(doc)
    assert doc["navigable"] is False
    assert doc["distance"] is None and doc["floor"] is None and doc["object"] is None


def test_bad_queries_fail_with_a_message(house):
    r = run("scene", "distance", str(house), "--category", "unicorn", "--from", "1,1")
    assert r.returncode != 0 and "unicorn" in r.stderr
    r = run("scene", "distance", str(house), "--category", "bed", "--from", "1,x")
    assert r.returncode != 0 and "--from" in r.stderr
    r = run("scene", "distance", str(house), "--category", "bed", "--from", "1,1,9")
    assert r.returncode != 0 and "floor 9" in r.stderr


def test_bev_writes_a_png(house, tmp_path):
    out = tmp_path / "map.png"
    r = run("scene", "bev", str(house), "--out", str(out), "--category", "bed")
    assert r.returncode == 0, r.stderr
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
