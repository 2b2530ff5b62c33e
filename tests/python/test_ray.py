"""Partitioned collection on a real local Ray cluster (integrations/ray/pigeon_collect_ray.py).

One head node with 2 CPUs (`ray start --head`, the way a cluster is started)
serves every test. For K = 3 (one task's worker killed mid-piece and retried
by Ray), K = 1 and K = 7 (more pieces than CPUs), the merged corpus must hold
exactly the rows of a single-machine run of the same recipe: the same
sample_ids with the same prompt, answer and image bytes; and `pigeon
validate` must pass. The pieces use the smoke recipe with shards of 20 rows
(so a piece has finished shards to resume from when its worker dies); the
single run is the smoke recipe as shipped: shard size changes no row.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import free_port
from pigeon_cli import ROOT, corpus_rows, pigeon_bin

LAUNCHER = ROOT / "integrations" / "ray" / "pigeon_collect_ray.py"
RAY = Path(sys.executable).parent / "ray"


@pytest.fixture(scope="module")
def recipe(tmp_path_factory) -> Path:
    text = (ROOT / "datasets" / "recipes" / "smoke.toml").read_text()
    text = re.sub(r"(?m)^rows_per_shard = \d+$", "rows_per_shard = 20", text)
    text = re.sub(r"(?m)^row_group_rows = \d+$", "row_group_rows = 10", text)
    path = tmp_path_factory.mktemp("ray-recipe") / "smoke-small-shards.toml"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def single(smoke_corpus) -> Path:
    """The single-machine run: the smoke recipe (its shard size does not change its rows)."""
    return smoke_corpus


@pytest.fixture(scope="module")
def cluster():
    port = free_port()
    # a local test cluster: Ray 2.61 starts with token authentication unless told otherwise
    env = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0", "RAY_AUTH_MODE": "disabled"}
    subprocess.run(
        [str(RAY), "start", "--head", f"--port={port}", "--num-cpus=2", "--include-dashboard=false", "--disable-usage-stats"],
        check=True,
        env=env,
        capture_output=True,
        timeout=180,
    )
    try:
        yield f"127.0.0.1:{port}"
    finally:
        subprocess.run([str(RAY), "stop", "--force"], env=env, capture_output=True, timeout=120)


def launcher(cluster: str, recipe: Path, out: Path, pieces: int, pigeon: str | None = None) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, str(LAUNCHER), "--address", cluster, "--recipe", str(recipe), "--out", str(out),
         "--pieces", str(pieces), "--pigeon", pigeon or pigeon_bin()],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "RAY_USAGE_STATS_ENABLED": "0", "RAY_AUTH_MODE": "disabled"},
    )  # fmt: skip


def finish(proc: subprocess.Popen, timeout: float = 900) -> tuple[int, str]:
    _, err = proc.communicate(timeout=timeout)
    return proc.returncode, err


def attempts(out: Path) -> list[dict]:
    log = out / "launcher" / "attempts.jsonl"
    return [json.loads(line) for line in log.read_text().splitlines()] if log.exists() else []


def assert_same_rows_and_valid(corpus: Path, single: Path) -> None:
    merged, whole = corpus_rows(corpus), corpus_rows(single)
    assert set(merged) == set(whole)
    for split in whole:
        assert merged[split].keys() == whole[split].keys(), split
        assert merged[split] == whole[split], split
    check = subprocess.run([pigeon_bin(), "validate", str(corpus)], capture_output=True, text=True)
    assert check.returncode == 0, check.stdout + check.stderr


def test_three_pieces_with_a_killed_worker_add_up_to_the_single_run(cluster, recipe, single, tmp_path):
    out = tmp_path / "run"
    proc = launcher(cluster, recipe, out, 3)
    piece = out / "pieces" / "piece-00001-of-00003"
    checkpoint = piece / ".collect-progress.json"
    victim, before = None, []
    deadline = time.monotonic() + 600
    while victim is None and time.monotonic() < deadline and proc.poll() is None:
        starts = [a for a in attempts(out) if a["event"] == "start" and a["piece"] == 1]
        if starts and checkpoint.exists():
            try:
                before = json.loads(checkpoint.read_text())["shards"]
            except (json.JSONDecodeError, OSError):
                before = []
            if before:
                victim = starts[0]["worker_pid"]
                os.kill(victim, signal.SIGKILL)
                break
        time.sleep(0.05)
    assert victim is not None, "piece 1 never had a finished shard to resume from: " + (proc.stderr.read() if proc.poll() is not None else "")
    code, err = finish(proc)
    assert code == 0, err
    runs = [a for a in attempts(out) if a["piece"] == 1 and a["event"] == "start"]
    assert len(runs) == 2, runs
    assert runs[1]["worker_pid"] != victim
    # the retry resumed: the shards finished before the kill are still the same files
    finished = json.loads((piece / "manifest.json").read_text())["shards"]
    for shard in before:
        assert shard in finished, shard
    assert_same_rows_and_valid(out / "corpus", single)

    # a second launch finds every piece whole and the corpus merged
    code, err = finish(launcher(cluster, recipe, out, 3))
    assert code == 0, err
    assert "3 pieces (3 already whole)" in err
    # and pieces of another K are refused before anything starts
    code, err = finish(launcher(cluster, recipe, out, 4))
    assert code == 2
    assert "pieces of another run" in err and "--pieces 4" in err


@pytest.mark.parametrize("pieces", [1, 7])
def test_any_number_of_pieces_adds_up_to_the_single_run(cluster, recipe, single, tmp_path, pieces):
    out = tmp_path / "run"
    code, err = finish(launcher(cluster, recipe, out, pieces))
    assert code == 0, err
    assert len(list((out / "pieces").iterdir())) == pieces
    starts = [a for a in attempts(out) if a["event"] == "start"]
    assert sorted(a["piece"] for a in starts) == list(range(pieces))
    assert_same_rows_and_valid(out / "corpus", single)


def test_a_missing_binary_or_an_unwritable_output_stops_before_anything_starts(cluster, recipe, tmp_path):
    out = tmp_path / "run"
    code, err = finish(launcher(cluster, recipe, out, 2, pigeon=str(tmp_path / "no-such-pigeon")))
    assert code == 2
    assert f"the pigeon binary {tmp_path / 'no-such-pigeon'} does not exist" in err
    assert not (out / "pieces").exists()

    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory\n")
    code, err = finish(launcher(cluster, recipe, blocker / "out", 2))
    assert code == 2
    assert "is not writable" in err and str(blocker / "out") in err

    code, err = finish(launcher(cluster, tmp_path / "no-recipe.toml", tmp_path / "run2", 2))
    assert code == 2
    assert "no-recipe.toml is not a readable file" in err
