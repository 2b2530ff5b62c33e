"""Shards as trainers load them: the REAL binary writes the small synthetic
corpus (`pigeon dataset example`) in each layout, and `datasets` / `pyarrow`
read it as EasyR1, verl and TRL would: PIL images (lists of them), one
`<image>` per image, answers that validate against schemas/answer.schema.json,
the Hugging Face features in the Arrow schema metadata, verl's struct
columns, TRL's prompt parts. `pigeon validate` passes it and fails a
damaged copy, naming the file and row."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
import tomllib

os.environ.setdefault("HF_DATASETS_OFFLINE", "1")
os.environ.setdefault("HF_HUB_OFFLINE", "1")

import datasets  # noqa: E402
import PIL.Image  # noqa: E402
import pyarrow as pa  # noqa: E402
import pyarrow.parquet as pq  # noqa: E402
import pytest  # noqa: E402

from pigeon_cli import ROOT, pigeon_bin, schema_validator  # noqa: E402

sys.path.insert(0, str(ROOT / "integrations" / "reference"))
import pigeon_reference  # noqa: E402

datasets.disable_progress_bars()
BIN = pigeon_bin()
LAYOUTS = ("easyr1", "verl", "trl")
IMAGE_TYPE = pa.list_(pa.field("item", pa.struct([("bytes", pa.binary()), ("path", pa.string())])))


def pigeon(*args, check=True):
    r = subprocess.run([BIN, *map(str, args)], capture_output=True, text=True, timeout=300)
    if check and r.returncode != 0:
        raise AssertionError(f"pigeon {' '.join(map(str, args))} failed:\n{r.stderr}")
    return r


@pytest.fixture(scope="module")
def corpora(tmp_path_factory):
    root = tmp_path_factory.mktemp("corpora")
    for layout in LAYOUTS:
        r = pigeon("dataset", "example", "--out", root / layout, "--layout", layout)
        assert "synthetic" in r.stdout
    return root


@pytest.fixture(scope="module")
def loaded(corpora, tmp_path_factory):
    """Each layout's splits loaded the EasyR1 way: `load_dataset("parquet",
    data_dir=<split folder>, split="train")` (a folder's files form one
    "train" split whatever the folder is called)."""
    cache = tmp_path_factory.mktemp("hf-cache")
    return {
        (layout, split): datasets.load_dataset(
            "parquet", data_dir=str(corpora / layout / split), split="train", cache_dir=str(cache)
        )
        for layout in LAYOUTS
        for split in ("train", "val")
    }


def manifest(corpora, layout):
    return json.loads((corpora / layout / "manifest.json").read_text())


def answers_validator():
    return schema_validator("answer.schema.json")


def check_answer(text, task):
    answers_validator().validate(json.loads(text))
    assert pigeon_reference.parse_answer(text)["task"] == task


def test_example_corpus_validates_and_matches_its_manifest(corpora, loaded):
    manifests = schema_validator("manifest.schema.json")
    recipes = schema_validator("recipe.schema.json")
    for layout in LAYOUTS:
        r = pigeon("validate", corpora / layout)
        assert "ok" in r.stdout and "40 rows" in r.stdout, r.stdout
        m = manifest(corpora, layout)
        manifests.validate(m)
        recipes.validate(m["recipe"])
        assert m["recipe"]["name"] == "synthetic-example" and "SYNTHETIC" in m["recipe"]["description"]
        assert m["layout"] == layout
        for split in ("train", "val"):
            assert len(loaded[(layout, split)]) == sum(m["counts"][split].values())
            files = sorted(p.name for p in (corpora / layout / split).iterdir())
            assert files == sorted(s["file"].split("/")[1] for s in m["shards"] if s["split"] == split)
        for shard in m["shards"]:
            data = (corpora / layout / shard["file"]).read_bytes()
            assert hashlib.sha256(data).hexdigest() == shard["sha256"] and len(data) == shard["bytes"]


def test_shipped_recipes_match_the_recipe_schema():
    recipes = schema_validator("recipe.schema.json")
    for path in sorted((ROOT / "datasets" / "recipes").glob("*.toml")):
        recipes.validate(tomllib.loads(path.read_text("utf-8")))
    names = {p.stem for p in (ROOT / "datasets" / "recipes").glob("*.toml")}
    assert {"smoke", "pigeon-30k"} <= names


@pytest.mark.parametrize("layout", LAYOUTS)
def test_arrow_schema_carries_image_type_and_hf_features(corpora, layout):
    for path in sorted((corpora / layout).glob("*/*.parquet")):
        schema = pq.read_schema(path)
        assert schema.field("images").type == IMAGE_TYPE
        assert schema.field("images").type.value_field.name == "item"
        features = json.loads(schema.metadata[b"huggingface"])["info"]["features"]
        assert features["images"] == [{"_type": "Image"}]
        assert list(features) == schema.names
        meta = pq.ParquetFile(path).metadata
        assert b"huggingface" in meta.metadata, "also in Parquet's key-value metadata"
        for g in range(meta.num_row_groups):
            assert meta.row_group(g).num_rows <= 5
            for c in range(meta.num_columns):
                assert meta.row_group(g).column(c).compression == "ZSTD"


def test_easyr1_rows_give_pil_images_matching_image_tags(loaded):
    for split in ("train", "val"):
        ds = loaded[("easyr1", split)]
        assert str(ds.features["images"]) == "List(Image(mode=None, decode=True))"
        for row in ds:
            images = row["images"]
            assert isinstance(images, list) and images
            assert all(isinstance(im, PIL.Image.Image) for im in images)
            assert all(im.size == (96, 72) and im.mode == "RGB" for im in images)
            assert row["prompt"].count("<image>") == len(images)
            check_answer(row["answer"], row["task"])
            assert isinstance(json.loads(row["meta"]), dict)
            assert row["sample_id"].startswith(row["episode_id"]) and isinstance(row["step"], int)


def test_splits_share_no_scene_and_ids_are_unique(loaded):
    for layout in LAYOUTS:
        def ids(split):
            ds = loaded[(layout, split)]
            rows = ds["extra_info"] if layout == "verl" else ds
            return [(r["sample_id"], r["scene_id"]) for r in rows]

        train, val = ids("train"), ids("val")
        assert not {s for _, s in train} & {s for _, s in val}
        all_ids = [i for i, _ in train + val]
        assert len(all_ids) == len(set(all_ids)) == 40


def test_verl_rows_have_struct_columns_and_chat_prompts(corpora, loaded):
    schema = pq.read_schema(next((corpora / "verl" / "train").glob("*.parquet")))
    assert pa.types.is_struct(schema.field("extra_info").type)
    assert pa.types.is_struct(schema.field("reward_model").type)
    assert [f.name for f in schema.field("extra_info").type] == [
        "sample_id", "task", "scene_id", "episode_id", "step", "goal", "meta",
    ]
    for row in loaded[("verl", "train")]:
        extra = row["extra_info"]
        assert isinstance(extra, dict) and extra.get("task") and isinstance(extra.get("step"), int)
        assert row["data_source"] == f"pigeon/{extra['task']}"
        assert row["ability"] == "objectnav"
        assert row["reward_model"]["style"] == "rule"
        check_answer(row["reward_model"]["ground_truth"], extra["task"])
        [message] = row["prompt"]
        assert message["role"] == "user" and isinstance(message["content"], str)
        assert message["content"].count("<image>") == len(row["images"])
        assert all(isinstance(im, PIL.Image.Image) for im in row["images"])


def test_trl_prompts_are_conversational_parts_in_image_order(loaded, corpora):
    easy = {r["sample_id"]: r["prompt"] for r in loaded[("easyr1", "train")]}
    for row in loaded[("trl", "train")]:
        [message] = row["prompt"]
        assert message["role"] == "user"
        parts = message["content"]
        assert set(parts[0]) == {"type", "text"}, "no `image` key: TRL fills the placeholders"
        images = [p for p in parts if p["type"] == "image"]
        assert len(images) == len(row["images"])
        assert all(p["text"] is None for p in images)
        texts = [p["text"] for p in parts if p["type"] == "text"]
        assert all(t and "<image>" not in t for t in texts)
        rebuilt = "".join("<image>" if p["type"] == "image" else p["text"] for p in parts)
        assert rebuilt == easy[row["sample_id"]], "the parts spell the EasyR1 prompt, images in order"
        check_answer(row["answer"], row["task"])


def rewrite_answer(corpus, file, row, answer):
    """Replace one row's answer with pyarrow, keeping the schema and its
    metadata, and fix the manifest's checksum so only the answer is wrong."""
    path = corpus / file
    table = pq.read_table(path)
    values = table.column("answer").to_pylist()
    values[row] = answer
    table = table.set_column(table.schema.get_field_index("answer"), "answer", pa.array(values, pa.string()))
    pq.write_table(table, path, compression="zstd", row_group_size=5, use_compliant_nested_type=False)
    m = json.loads((corpus / "manifest.json").read_text())
    data = path.read_bytes()
    for shard in m["shards"]:
        if shard["file"] == file:
            shard["sha256"], shard["bytes"] = hashlib.sha256(data).hexdigest(), len(data)
    (corpus / "manifest.json").write_text(json.dumps(m, indent=2))


def test_validate_fails_on_damaged_copies_naming_file_and_row(corpora, tmp_path):
    flipped = tmp_path / "flipped"
    shutil.copytree(corpora / "easyr1", flipped)
    shard = flipped / "train" / "part-00001.parquet"
    data = bytearray(shard.read_bytes())
    data[len(data) // 2] ^= 0xFF
    shard.write_bytes(bytes(data))
    r = pigeon("validate", flipped, check=False)
    assert r.returncode == 1
    assert "train/part-00001.parquet: SHA-256 is" in r.stderr, r.stderr

    bad = tmp_path / "bad-answer"
    shutil.copytree(corpora / "easyr1", bad)
    rewrite_answer(bad, "train/part-00000.parquet", 3, '{"v":1,"task":"floor_switch","should_switch":1}')
    r = pigeon("validate", bad, check=False)
    assert r.returncode == 1
    assert "train/part-00000.parquet row 3 field `answer`: answer field `should_switch`" in r.stderr, r.stderr
    assert "SHA-256" not in r.stderr

    stray = tmp_path / "stray"
    shutil.copytree(corpora / "trl", stray)
    (stray / "val" / ".part-00001.parquet.tmp").write_bytes(b"partial")
    r = pigeon("validate", stray, check=False)
    assert r.returncode == 1 and "val/.part-00001.parquet.tmp: is not a finished shard" in r.stderr, r.stderr


def test_example_refuses_an_existing_corpus_and_a_bad_layout(corpora, tmp_path):
    r = pigeon("dataset", "example", "--out", corpora / "easyr1", check=False)
    assert r.returncode == 1 and "already holds a corpus" in r.stderr
    r = pigeon("dataset", "example", "--out", tmp_path / "x", "--layout", "megatron", check=False)
    assert r.returncode != 0 and "unknown layout" in r.stderr
    assert not (tmp_path / "x").exists()
