"""A real collection, checked as a trainer and a sceptic would: the REAL
binary collects the shipped smoke recipe (datasets/recipes/smoke.toml); then
`datasets` loads it (PIL images, one `<image>` per image, answers valid
against schemas/answer.schema.json), EasyR1's way of reading the `images`
column reads every row, the REAL reward server scores every selection row's
best candidate 1.0 and its answer 0 as the mean, the stored distances equal
`pigeon scene distance` from the stored candidate points, and the
greedy share of the epsilon policy's picks follows min(0.6, 3 / d_goal)."""

from __future__ import annotations

import io
import json
import math
import os
import subprocess
from collections import defaultdict

os.environ.setdefault("HF_DATASETS_OFFLINE", "1")
os.environ.setdefault("HF_HUB_OFFLINE", "1")

import datasets  # noqa: E402
import PIL.Image  # noqa: E402
import pytest  # noqa: E402

from conftest import Server  # noqa: E402
from pigeon_cli import pigeon_bin, schema_validator  # noqa: E402

datasets.disable_progress_bars()
BIN = pigeon_bin()
SELECTIONS = ("frontier_select", "stair_select")


def pigeon(*args, check=True, timeout=900):
    r = subprocess.run([BIN, *map(str, args)], capture_output=True, text=True, timeout=timeout)
    if check and r.returncode != 0:
        raise AssertionError(f"pigeon {' '.join(map(str, args))} failed:\n{r.stderr}")
    return r


@pytest.fixture(scope="module")
def corpus(smoke_corpus):
    return smoke_corpus


@pytest.fixture(scope="module")
def manifest(corpus):
    return json.loads((corpus / "manifest.json").read_text())


@pytest.fixture(scope="module")
def splits(corpus, tmp_path_factory):
    cache = tmp_path_factory.mktemp("hf-cache")
    return {
        split: datasets.load_dataset("parquet", data_dir=str(corpus / split), split="train", cache_dir=str(cache))
        for split in ("train", "val")
    }


def rows(splits):
    for split in ("train", "val"):
        yield from splits[split]


def test_smoke_corpus_validates_and_matches_its_manifest(corpus, manifest, splits):
    r = pigeon("validate", corpus)
    assert "ok" in r.stdout, r.stdout + r.stderr
    schema_validator("manifest.schema.json").validate(manifest)
    schema_validator("recipe.schema.json").validate(manifest["recipe"])
    assert manifest["recipe"]["name"] == "smoke"
    for split, target in (("train", 200), ("val", 40)):
        assert sum(manifest["counts"][split].values()) == len(splits[split]) == target
    assert not list(corpus.glob(".*")), "no checkpoint or temporary file is left behind"
    ids = [r["sample_id"] for r in rows(splits)]
    assert len(ids) == len(set(ids))
    train_scenes = {r["scene_id"] for r in splits["train"]}
    assert train_scenes and not train_scenes & {r["scene_id"] for r in splits["val"]}


def test_rows_load_as_pil_images_with_matching_tags_and_valid_answers(splits):
    answers = schema_validator("answer.schema.json")
    tasks = defaultdict(int)
    for row in rows(splits):
        images = row["images"]
        assert images and all(isinstance(im, PIL.Image.Image) for im in images)
        views = json.loads(row["meta"])["views"]
        assert len(views) == len(images)
        # camera views at the recipe's size; a stagnation review adds the agent's own map
        assert all(im.size == (640, 480) for im, v in zip(images, views) if v != "map")
        assert row["prompt"].count("<image>") == len(images)
        answer = json.loads(row["answer"])
        answers.validate(answer)
        assert answer["task"] == row["task"] and answer["goal"] == row["goal"]
        assert isinstance(json.loads(row["meta"]), dict)
        tasks[row["task"]] += 1
    assert tasks["frontier_select"] > 0 and tasks["object_confirm"] > 0, dict(tasks)


def easyr1_image(image, max_pixels=1_003_520, min_pixels=3_136):
    """What EasyR1's dataset does with one entry of the `images` column: a
    dict's bytes or raw bytes are opened with PIL, then sized into
    [min_pixels, max_pixels] and made RGB."""
    if isinstance(image, dict):
        image = PIL.Image.open(io.BytesIO(image["bytes"]))
    elif isinstance(image, bytes):
        image = PIL.Image.open(io.BytesIO(image))
    for bound, too_far in ((max_pixels, lambda n: n > max_pixels), (min_pixels, lambda n: n < min_pixels)):
        if too_far(image.width * image.height):
            f = math.sqrt(bound / (image.width * image.height))
            image = image.resize((int(image.width * f), int(image.height * f)))
    return image.convert("RGB") if image.mode != "RGB" else image


def test_easyr1_reads_every_row_its_way(corpus):
    # EasyR1 loads a folder with data_dir=..., split="train", then splits the
    # prompt on <image> into content parts and processes each image.
    ds = datasets.load_dataset("parquet", data_dir=str(corpus / "train"), split="train")
    for row in ds:
        parts = []
        for i, text in enumerate(row["prompt"].split("<image>")):
            if i:
                parts.append({"type": "image"})
            if text:
                parts.append({"type": "text", "text": text})
        images = [easyr1_image(im) for im in row["images"]]
        assert sum(p["type"] == "image" for p in parts) == len(images)
        assert all(im.mode == "RGB" and im.width * im.height <= 1_003_520 for im in images)
        assert row["answer"]  # EasyR1 passes it on as ground_truth


def test_reward_server_scores_best_candidate_one_and_unsure_as_the_mean(splits):
    server = Server().wait_healthy()
    try:
        items, expected = [], []
        for row in rows(splits):
            if row["task"] not in SELECTIONS:
                continue
            answer = json.loads(row["answer"])
            ds = answer["distances"]
            reachable = [d for d in ds if d is not None]
            best = answer["candidates"][ds.index(min(reachable))]
            for said in (best, 0):
                items.append({"response": f"<think>look</think><answer>{said}</answer>", "ground_truth": row["answer"]})
            expected.append(answer)
        assert expected, "the corpus has selection rows"
        status, got, _ = server.post("/v1/rewards", {"items": items})
        assert status == 200, got
        results = got["results"]
        for k, answer in enumerate(expected):
            best, unsure = results[2 * k], results[2 * k + 1]
            assert best["accuracy"] == pytest.approx(1.0), answer
            # answer 0 is worth the mean of the candidates' rewards (docs/rewards.md)
            assert 0.0 <= unsure["accuracy"] < 1.0, (answer, unsure)
            d = [x for x in answer["distances"] if x is not None]
            lo, hi = min(d), max(d)
            rewards = [0.0 if x is None else (1.0 if hi - lo < 1e-9 else 1.0 - (x - lo) / (hi - lo)) for x in answer["distances"]]
            if len(d) == len(answer["distances"]) and hi - lo >= 1e-9:
                # every candidate reachable: the mean of the linear soft rewards
                assert unsure["accuracy"] == pytest.approx(sum(rewards) / len(rewards), abs=0.02), (answer, unsure)
    finally:
        assert server.stop() == 0


def test_stored_distances_agree_with_scene_distance(splits, tmp_path):
    scenes = {}
    checked = 0
    for row in list(rows(splits))[::7]:
        if row["task"] not in SELECTIONS:
            continue
        meta, answer = json.loads(row["meta"]), json.loads(row["answer"])
        key = meta["scene"]
        if key not in scenes:
            path = tmp_path / f"{key.replace(':', '-')}.json"
            seed = key.split(":")[1]
            pigeon("scene", "generate", "--seed", seed, "--out", path)
            scenes[key] = path
        for c, d in zip(meta["candidates"], answer["distances"]):
            if c["floor"] is None:
                continue
            r = pigeon("scene", "distance", scenes[key], "--category", row["goal"], "--from", f"{c['x']},{c['y']},{c['floor']}")
            got = json.loads(r.stdout)
            # one snap rule: the command answers every stored candidate, and
            # with the very number the labeller stored
            if d is None:
                assert got["distance"] is None, (row["sample_id"], c, got)
            else:
                assert got["navigable"], (row["sample_id"], c, got)
                assert got["distance"] == pytest.approx(d, rel=1e-6, abs=1e-5), (row["sample_id"], c, got)
            checked += 1
    assert checked >= 10


def test_greedy_share_follows_the_distance_aware_probability(splits):
    # per d_goal bin: picks, expected greedy picks, their variance, greedy picks seen
    bins = defaultdict(lambda: [0, 0.0, 0.0, 0])
    for row in rows(splits):
        meta = json.loads(row["meta"])
        p, greedy = meta.get("greedy_probability"), meta.get("greedy")
        if row["task"] not in SELECTIONS or p is None or greedy is None or meta["d_goal"] is None:
            continue
        assert p == pytest.approx(min(0.6, 3.0 / max(meta["d_goal"], 1e-6)), abs=1e-3)
        if len(meta["candidates"]) < 2:
            continue
        b = bins[min(int(meta["d_goal"] // 3), 4)]
        b[0] += 1
        b[1] += p
        b[2] += p * (1 - p)
        b[3] += int(greedy)
    assert sum(b[0] for b in bins.values()) >= 30
    for k, (n, want, var, got) in sorted(bins.items()):
        if n < 10:
            continue
        # a non-greedy pick can still land on a candidate tied with the best: allow one in ten
        slack = 0.1 * n
        assert want - 3.5 * math.sqrt(var) - 1 <= got <= want + 3.5 * math.sqrt(var) + slack + 1, (
            f"d_goal bin {k}: {got} greedy picks of {n}, expected {want:.1f}"
        )


def test_validate_warns_about_rows_over_a_trainers_image_limit(corpus, manifest):
    need = manifest["max_images"]
    assert need == max(manifest["max_images_per_task"].values()) >= 1
    ok = pigeon("validate", corpus, "--limit-images", need)
    assert "warning" not in ok.stderr and f"at most {need} in a row" in ok.stdout
    low = pigeon("validate", corpus, "--limit-images", need - 1)  # still exit 0: a warning, not a problem
    assert f"--limit-images {need - 1}" in low.stderr and f"set limit_images to at least {need}" in low.stderr
    over = [t for t, n in manifest["max_images_per_task"].items() if n > need - 1]
    assert all(f" {t} rows carry more than {need - 1} images" in low.stderr for t in over), low.stderr
