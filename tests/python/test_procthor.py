"""ProcTHOR import with ProcTHOR's REAL asset database (PyPI procthor==0.0.1.dev2,
installed --no-deps by scripts/test), on the project's hand-written houses.

The Rust tests (tests/procthor_*.rs) use the fixture database with our own
sizes; this test checks that the houses resolve against the real one, that
sizes come from it, that the locator finds the installed package, and that
the outputs match their JSON Schemas.
"""

import json
import math
import os
import pathlib
import subprocess
import sys

import jsonschema
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
FIXTURES = ROOT / "datasets" / "procthor-fixtures"
SCHEMAS = ROOT / "schemas"
HOW_TO_GET_DB = "pip install --no-deps procthor==0.0.1.dev2 (scripts/test does this)"


def pigeon_bin():
    path = os.environ.get("PIGEON_BIN")
    assert path, "PIGEON_BIN is not set: run through scripts/test or export PIGEON_BIN=target/release/pigeon"
    return path


def real_asset_db():
    path = os.environ.get("PIGEON_PROCTHOR_ASSET_DB")
    if not path:
        try:
            import procthor  # noqa: PLC0415 - the package is data only
        except ImportError:
            pytest.fail(f"ProcTHOR's asset database is needed: {HOW_TO_GET_DB}")
        path = os.path.join(os.path.dirname(procthor.__file__), "databases", "asset-database.json")
    assert os.path.isfile(path), f"{path} does not exist: {HOW_TO_GET_DB}"
    return pathlib.Path(path)


@pytest.fixture(scope="module")
def assets():
    with open(real_asset_db()) as f:
        db = json.load(f)
    return {a["assetId"]: a for group in db.values() for a in group}


def run_import(houses, out, *extra, env=None):
    proc = subprocess.run(
        [pigeon_bin(), "scene", "import-procthor", str(houses), "--out", str(out), "--log", "warn", *extra],
        capture_output=True, text=True, env=env, timeout=120,
    )
    summary = json.loads(proc.stdout) if proc.stdout.strip() else None
    return proc, summary


@pytest.fixture(scope="module")
def imported(tmp_path_factory):
    out = tmp_path_factory.mktemp("procthor")
    proc, summary = run_import(FIXTURES / "houses.jsonl.gz", out, "--asset-db", str(real_asset_db()))
    assert proc.returncode == 0, proc.stderr
    return out, summary


def walk(objects):
    for o in objects:
        yield o
        yield from walk(o.get("children", []))


def test_fixture_houses_import_against_the_real_database(imported):
    out, summary = imported
    assert summary["imported"] == 3 and summary["failed"] == 0
    assert [s["id"] for s in summary["scenes"]] == ["houses-0", "houses-1", "houses-2"]
    # the fixture houses are laid out so that every room and object is reachable
    for s in summary["scenes"]:
        assert s["problems"] == [], (s["id"], s["problems"])


def test_object_sizes_come_from_the_real_database(imported, assets):
    out, _ = imported
    for i, name in enumerate(["rect_room.json", "l_room.json", "four_rooms.json"]):
        house = json.loads((FIXTURES / name).read_text())
        scene = json.loads((out / f"houses-{i}.json").read_text())
        objects = {o["id"]: o for o in scene["floors"][0]["objects"]}
        source = list(walk(house["objects"]))
        assert len(objects) == len(source), name
        for o in source:
            bb = assets[o["assetId"]]["boundingBox"]
            ours = objects[o["id"]]
            tilted = abs(o["rotation"]["x"]) > 1e-6 or abs(o["rotation"]["z"]) > 1e-6
            if tilted:
                # a bat lying on its side: its length (Unity y) is in plan
                assert math.isclose(max(ours["size"][:2]), bb["y"], rel_tol=1e-5), o["id"]
            else:
                assert ours["size"] == pytest.approx([bb["x"], bb["z"], bb["y"]], rel=1e-5), o["id"]
            # (x, y up, z) -> (x, z, y)
            p = o["position"]
            assert ours["center"] == pytest.approx([p["x"], p["z"], p["y"]], abs=1e-5), o["id"]
            yaw = -math.radians(o["rotation"]["y"])
            assert math.isclose(math.cos(ours["yaw"]), math.cos(yaw), abs_tol=1e-5), o["id"]
            assert math.isclose(math.sin(ours["yaw"]), math.sin(yaw), abs_tol=1e-5), o["id"]


def test_the_locator_finds_the_installed_package(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "PIGEON_PROCTHOR_ASSET_DB"}
    # the binary asks `python3 -c 'import procthor'`: put this interpreter first
    env["PATH"] = os.path.dirname(sys.executable) + os.pathsep + env.get("PATH", "")
    proc, summary = run_import(FIXTURES / "rect_room.json", tmp_path, env=env)
    assert proc.returncode == 0, proc.stderr
    assert summary["asset_db"].endswith(os.path.join("procthor", "databases", "asset-database.json"))
    assert os.path.samefile(summary["asset_db"], real_asset_db())
    assert (tmp_path / "rect_room.json").is_file()


def test_a_bad_house_names_file_house_and_field(tmp_path):
    proc, summary = run_import(
        FIXTURES / "broken" / "mixed.jsonl.gz", tmp_path, "--keep-going", "--asset-db", str(real_asset_db())
    )
    assert proc.returncode != 0
    assert [e["house_index"] for e in summary["errors"]] == [1, 3, 5]
    first = summary["errors"][0]
    assert first["field"] == "objects[2].assetId"
    assert "mixed.jsonl.gz" in first["message"] and "house #1" in first["message"]
    assert "Houseplant_999" in first["message"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mixed-0.json", "mixed-2.json", "mixed-4.json"]


def test_the_summary_matches_its_schema(imported, tmp_path):
    schema = json.loads((SCHEMAS / "procthor-import-summary.schema.json").read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    _, summary = imported
    jsonschema.validate(summary, schema)
    _, with_errors = run_import(
        FIXTURES / "broken" / "mixed.jsonl.gz", tmp_path, "--keep-going", "--asset-db", str(real_asset_db())
    )
    jsonschema.validate(with_errors, schema)


def test_imported_scenes_match_the_scene_schema(imported):
    path = SCHEMAS / "scene.schema.json"
    if not path.is_file():
        pytest.skip("schemas/scene.schema.json is not on this branch yet (the scene-gen branch writes it)")
    schema = json.loads(path.read_text())
    out, summary = imported
    for s in summary["scenes"]:
        jsonschema.validate(json.loads(pathlib.Path(s["file"]).read_text()), schema)


def test_small_objects_count_under_their_real_categories(tmp_path):
    """ProcTHOR-10K names small objects `small|R|K`; their type is their
    asset's, so `scene stats` counts a plant renamed so as a plant."""
    house = json.loads((FIXTURES / "four_rooms.json").read_text())

    def rename(objects):
        for o in objects:
            if not o["id"].startswith(("door", "window")):
                o["id"] = "small|" + "|".join(o["id"].split("|")[-2:])
            rename(o.get("children", []))

    def stats_of(house, name):
        src = tmp_path / f"{name}.json"
        src.write_text(json.dumps(house))
        out = tmp_path / name
        proc, _ = run_import(src, out, "--asset-db", str(real_asset_db()))
        assert proc.returncode == 0, proc.stderr
        (scene,) = list(out.glob("*.json"))
        proc = subprocess.run([pigeon_bin(), "scene", "stats", str(scene), "--log", "warn"],
                              capture_output=True, text=True, timeout=60)
        assert proc.returncode == 0, proc.stderr
        return json.loads(proc.stdout)

    typed = stats_of(house, "typed")
    rename(house["objects"])
    assert all(o["id"].startswith("small|") for o in walk(house["objects"]))
    small = stats_of(house, "small")
    assert small["objects_by_category"] == typed["objects_by_category"]
    assert small["objects_by_category"].get("plant", 0) >= 1
