"""Real `pigeon agent run` output validated against
schemas/agent-episode.schema.json and agent-summary.schema.json, the agent
config file against agent-config.schema.json, and the command-line behaviour
users rely on: the same seed gives the same episodes.jsonl at any thread
count, bad configs and episode files fail naming what is wrong, and
`--pictures` writes images and prompts that match each other.

Kept short (six episodes on three procedural houses) so the file runs in
well under a minute on two cores."""

import json
import pathlib
import subprocess
import tomllib

import pytest

from pigeon_cli import pigeon_bin, schema_validator as schema

BIN = pigeon_bin()

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

# AgentConfig::default() (src/agent/config.rs), written out as a user would.
# tests/it/agent_schemas.rs checks that the schema lists exactly these keys.
DEFAULT_CONFIG = """\
tau_stair = 0.15
tau_sus = 0.25
tau_target = 0.70
t_con = 5
t_acon = 3
h_floor = -0.4
alpha_exp = 100.0
alpha_stuck = 0.01
n_floor = 6
t_stuck = 40
n_stair = 4
n_prox = 4
r_ban = 3.0
cell = 0.05
map_size = 50.0
agent_radius = 0.18
min_obstacle_height = 0.15
max_obstacle_height = 0.88
depth_stride = 3
min_frontier_cells = 8
max_views = 4
marker_edge_margin = 24.0
reach_radius = 0.35
stop_radius = 0.45
confirm_gain = 2.0
reject_factor = 0.2
"""


def pigeon(*args, check=True):
    r = subprocess.run([BIN, *map(str, args)], capture_output=True, text=True, timeout=300)
    if check and r.returncode != 0:
        raise AssertionError(f"pigeon {' '.join(map(str, args))} failed:\n{r.stderr}")
    return r


def jsonl(path):
    return [json.loads(line) for line in pathlib.Path(path).read_text().splitlines() if line.strip()]


@pytest.fixture(scope="module")
def episodes(tmp_path_factory):
    out = tmp_path_factory.mktemp("ep") / "episodes.jsonl"
    pigeon("episodes", "sample", "procedural:0..3", "--count", 6, "--seed", 1, "--out", out)
    return out


@pytest.fixture(scope="module")
def oracle_run(episodes, tmp_path_factory):
    """Oracle on two threads, with pictures of the first two decisions of two episodes."""
    out = tmp_path_factory.mktemp("oracle")
    pigeon(
        "agent", "run", "--episodes", episodes, "--policy", "oracle", "--seed", 3,
        "--threads", 2, "--out", out, "--pictures", 2, "--picture-episodes", 2,
    )
    return out


def test_oracle_run_output_matches_the_schemas(episodes, oracle_run):
    ep_schema, summary_schema = schema("agent-episode.schema.json"), schema("agent-summary.schema.json")
    rows = jsonl(oracle_run / "episodes.jsonl")
    for row in rows:
        ep_schema.validate(row)
    # one record per episode, in input order
    assert [r["episode_id"] for r in rows] == [e["episode_id"] for e in jsonl(episodes)]
    for r in rows:
        assert r["policy_calls"] == sum(r["decisions"].values())
        assert (r["end_reason"] == "stopped") == r["metrics"]["stopped"]
        assert (r["agent_end"] is None) == (r["end_reason"] == "step_limit")
    summary = json.loads((oracle_run / "summary.json").read_text())
    summary_schema.validate(summary)
    assert summary["policy"] == "oracle" and summary["seed"] == 3
    assert summary["episodes"] == len(rows) == 6
    assert summary["success_rate"] == pytest.approx(sum(r["metrics"]["success"] for r in rows) / 6, abs=1e-6)
    assert sum(g["episodes"] for g in summary["per_category"].values()) == 6
    assert sum(g["episodes"] for g in summary["per_floor_kind"].values()) == 6
    assert summary["timing"]["threads"] == 2
    # the oracle finds the goal on the start floor in these houses at least once
    assert summary["per_floor_kind"]["same_floor"]["success_rate"] > 0


def test_same_seed_gives_identical_episodes_at_any_thread_count(episodes, oracle_run, tmp_path):
    # one thread and no pictures: neither the threads nor the picture
    # observer may change a single byte of the records
    pigeon("agent", "run", "--episodes", episodes, "--policy", "oracle", "--seed", 3, "--threads", 1, "--out", tmp_path)
    assert (tmp_path / "episodes.jsonl").read_bytes() == (oracle_run / "episodes.jsonl").read_bytes()
    a = json.loads((tmp_path / "summary.json").read_text())
    b = json.loads((oracle_run / "summary.json").read_text())
    assert a.pop("timing")["threads"] == 1
    b.pop("timing")
    assert a == b, "everything in summary.json but timing is deterministic"


def test_pictures_are_pngs_and_prompts_tag_every_image(oracle_run):
    root = oracle_run / "pictures"
    dirs = sorted(p for p in root.iterdir() if p.is_dir())
    assert 1 <= len(dirs) <= 2
    decisions = 0
    for d in dirs:
        pngs = sorted(d.glob("*.png"))
        assert pngs, f"{d} holds no pictures"
        for png in pngs:
            assert png.read_bytes()[:8] == PNG_SIGNATURE, png
        # every episode ends with a map picture, if nothing else
        assert any(p.name.endswith("_map.png") for p in pngs)
        texts = sorted(d.glob("d*.txt"))
        assert len(texts) <= 2, "--pictures 2 keeps two decisions per episode"
        for txt in texts:
            decisions += 1
            stem = txt.stem
            images = sorted(d.glob(f"{stem}_image*.png"))
            text = txt.read_text()
            assert images, f"{stem}: a decision shows at least one image"
            assert text.count("<image>") == len(images), f"{stem}: {len(images)} images"
            task = stem.split("_", 2)[2]
            assert text.startswith(f"task: {task}\n")
            assert (d / f"{stem}_map.png").is_file()
    assert decisions >= 1, "the pictured episodes asked no decision at all"


def test_random_policy_runs_and_matches_the_schemas(episodes, tmp_path):
    pigeon("agent", "run", "--episodes", episodes, "--policy", "random", "--seed", 1, "--threads", 2, "--out", tmp_path)
    v = schema("agent-episode.schema.json")
    rows = jsonl(tmp_path / "episodes.jsonl")
    assert len(rows) == 6
    for row in rows:
        v.validate(row)
    summary = json.loads((tmp_path / "summary.json").read_text())
    schema("agent-summary.schema.json").validate(summary)
    assert summary["policy"] == "random"


def test_default_config_file_matches_the_schema_and_is_accepted(episodes, tmp_path):
    config = tmp_path / "agent.toml"
    config.write_text(DEFAULT_CONFIG)
    schema("agent-config.schema.json").validate(tomllib.loads(DEFAULT_CONFIG))
    two = tmp_path / "two.jsonl"
    two.write_text("".join(line + "\n" for line in episodes.read_text().splitlines()[:2]))
    with_file, without = tmp_path / "with", tmp_path / "without"
    for out, extra in ((with_file, ["--config", config]), (without, [])):
        pigeon("agent", "run", "--episodes", two, "--policy", "oracle", "--threads", 2, "--out", out, *extra)
    # the file holds the defaults, so it changes nothing
    assert (with_file / "episodes.jsonl").read_bytes() == (without / "episodes.jsonl").read_bytes()


@pytest.mark.parametrize(
    "line, field",
    [("tau_sus = 1.5", "tau_sus"), ("t_acon = 9", "t_acon"), ("tau_suss = 0.3", "tau_suss")],
)
def test_bad_config_fails_naming_the_field(episodes, tmp_path, line, field):
    config = tmp_path / "agent.toml"
    config.write_text(line + "\n")
    data = tomllib.loads(line)
    # the schema rejects what the binary rejects (t_acon <= t_con is a
    # cross-field rule the schema cannot say; it is in its description)
    if field != "t_acon":
        assert not schema("agent-config.schema.json").is_valid(data)
    r = pigeon("agent", "run", "--episodes", episodes, "--policy", "oracle", "--config", config, "--out", tmp_path / "o", check=False)
    assert r.returncode != 0
    assert f"`{field}`" in r.stderr and "agent.toml" in r.stderr, r.stderr
    assert not (tmp_path / "o" / "episodes.jsonl").exists()


def test_missing_scene_file_fails_naming_the_file_and_episode(episodes, tmp_path):
    row = jsonl(episodes)[0]
    missing = tmp_path / "no-such-scene.json"
    row["scene_path"] = str(missing)
    bad = tmp_path / "bad.jsonl"
    bad.write_text(json.dumps(row) + "\n")
    r = pigeon("agent", "run", "--episodes", bad, "--policy", "oracle", "--out", tmp_path / "o", check=False)
    assert r.returncode != 0
    assert str(missing) in r.stderr and row["episode_id"] in r.stderr, r.stderr


def test_unknown_policy_fails_listing_the_valid_ones(episodes, tmp_path):
    r = pigeon("agent", "run", "--episodes", episodes, "--policy", "greedy", "--out", tmp_path, check=False)
    assert r.returncode != 0
    assert "greedy" in r.stderr
    for name in ("oracle", "epsilon", "random"):
        assert name in r.stderr, r.stderr
