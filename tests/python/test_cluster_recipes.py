"""The Kubernetes Indexed Job and the Slurm array script of integrations/, run as they are.

Each file's command is executed the way its scheduler would (the pod's
`sh -c` with JOB_COMPLETION_INDEX set, the sbatch script with
SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT set, `pigeon` found on PATH)
on the smoke recipe, for a piece with scene jobs and for one past the last
job (K = 16 > 12 scenes): the arguments they pass must make piece I of K of
the recipe, whose rows are exactly that piece's rows of the single run.
Their merge steps then join the pieces made here into a valid corpus.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
from pathlib import Path

import yaml

from pigeon_cli import ROOT, corpus_rows, pigeon_bin

K8S = ROOT / "integrations" / "k8s"
SLURM = ROOT / "integrations" / "slurm"
SMOKE = ROOT / "datasets" / "recipes" / "smoke.toml"


def with_pigeon_on_path() -> dict[str, str]:
    return {**os.environ, "PATH": f"{Path(pigeon_bin()).parent}{os.pathsep}{os.environ['PATH']}"}


def container(doc: dict) -> dict:
    (c,) = doc["spec"]["template"]["spec"]["containers"]
    return c


def env_of(c: dict) -> dict[str, str]:
    return {e["name"]: e["value"] for e in c["env"]}


def assert_piece_of_single(piece: Path, index: int, count: int, single: Path) -> None:
    manifest = json.loads((piece / "manifest.json").read_text())
    assert manifest["partitions"] == [index] and manifest["partition_count"] == count
    whole = corpus_rows(single)
    mine = corpus_rows(piece)
    for split, rows in mine.items():
        for sample_id, row in rows.items():
            assert whole[split][sample_id] == row, sample_id


def test_the_indexed_job_runs_the_piece_its_completion_index_names(smoke_corpus, tmp_path):
    job = yaml.safe_load((K8S / "pigeon-collect-job.yaml").read_text())
    spec = job["spec"]
    assert job["kind"] == "Job" and spec["completionMode"] == "Indexed"
    c = container(job)
    env = env_of(c)
    count = spec["completions"]
    assert env["PIGEON_PIECES"] == str(count), "PIGEON_PIECES must equal completions"
    assert c["command"] == ["/bin/sh", "-c"]
    script = c["args"][0]
    for flag in ("--shard-index \"$JOB_COMPLETION_INDEX\"", "--shard-count \"$PIGEON_PIECES\"", "--resume"):
        assert flag in script
    assert spec["template"]["spec"]["restartPolicy"] == "Never" and spec["backoffLimitPerIndex"] >= 1

    out = tmp_path / "corpus-k8s"
    env.update(PIGEON_RECIPE=str(SMOKE), PIGEON_OUT=str(out), PIGEON_THREADS="2")
    for index in (3, count - 1):
        run = subprocess.run(
            ["/bin/sh", "-c", script],
            env={**with_pigeon_on_path(), **env, "JOB_COMPLETION_INDEX": str(index)},
            capture_output=True,
            text=True,
            timeout=900,
        )
        assert run.returncode == 0, run.stderr
        piece = out / "pieces" / f"piece-{index:05d}-of-{count:05d}"
        assert_piece_of_single(piece, index, count, smoke_corpus)
    last = json.loads((out / "pieces" / f"piece-{count - 1:05d}-of-{count:05d}" / "manifest.json").read_text())
    assert last["shards"] == [], "a piece past the last scene job is whole and empty"


def test_the_merge_job_joins_pieces_validates_and_renames(smoke_corpus, tmp_path):
    merge = yaml.safe_load((K8S / "pigeon-merge-job.yaml").read_text())
    c = container(merge)
    collect = container(yaml.safe_load((K8S / "pigeon-collect-job.yaml").read_text()))
    assert env_of(c)["PIGEON_OUT"] == env_of(collect)["PIGEON_OUT"]
    assert env_of(c)["PIGEON_PIECES"] == env_of(collect)["PIGEON_PIECES"]
    out = tmp_path / "corpus-k8s"
    count = 2  # two pieces keep the test short; the script takes any PIGEON_PIECES
    for index in range(count):
        piece = out / "pieces" / f"piece-{index:05d}-of-{count:05d}"
        subprocess.run(
            [pigeon_bin(), "collect", "--recipe", str(SMOKE), "--out", str(piece), "--progress", "none",
             "--shard-index", str(index), "--shard-count", str(count)],
            check=True, capture_output=True, timeout=900,
        )  # fmt: skip
    run = subprocess.run(
        ["/bin/sh", "-c", c["args"][0]],
        env={**with_pigeon_on_path(), "PIGEON_OUT": str(out), "PIGEON_PIECES": str(count)},
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert run.returncode == 0, run.stderr
    assert not (out / "corpus.partial").exists()
    assert corpus_rows(out / "corpus") == corpus_rows(smoke_corpus)


def sbatch_option(script: str, name: str) -> str:
    match = re.search(rf"(?m)^#SBATCH --{name}=(\S+)$", script)
    assert match, f"no #SBATCH --{name}"
    return match.group(1)


def test_the_slurm_array_runs_the_piece_its_task_id_names(smoke_corpus, tmp_path):
    path = SLURM / "pigeon-collect.sbatch"
    script = path.read_text()
    first, last = map(int, sbatch_option(script, "array").split("-"))
    assert first == 0, "the array must start at 0: task ids are piece indices"
    count = last + 1
    assert "--requeue" in script
    for flag in ('--shard-index "$I"', '--shard-count "$K"', "--resume", "K=${SLURM_ARRAY_TASK_COUNT", "I=${SLURM_ARRAY_TASK_ID"):
        assert flag in script
    merge = (SLURM / "pigeon-merge.sbatch").read_text()
    assert f"PIECES=${{PIECES:-{count}}}" in merge, "the merge script's default PIECES must match the array"

    out = tmp_path / "corpus-slurm"
    for index in (5, count - 1):
        env = {
            **with_pigeon_on_path(),
            "RECIPE": str(SMOKE),
            "OUT": str(out),
            "SLURM_ARRAY_TASK_ID": str(index),
            "SLURM_ARRAY_TASK_COUNT": str(count),
            "SLURM_CPUS_PER_TASK": sbatch_option(script, "cpus-per-task"),
        }
        run = subprocess.run(["bash", str(path)], env=env, capture_output=True, text=True, timeout=900)
        assert run.returncode == 0, run.stderr
        assert_piece_of_single(out / "pieces" / f"piece-{index:05d}-of-{count:05d}", index, count, smoke_corpus)

    # outside an array job the script says what is wrong instead of collecting
    env = {**with_pigeon_on_path(), "RECIPE": str(SMOKE), "OUT": str(tmp_path / "x")}
    run = subprocess.run(["bash", str(path)], env=env, capture_output=True, text=True, timeout=60)
    assert run.returncode != 0 and "array job" in run.stderr
