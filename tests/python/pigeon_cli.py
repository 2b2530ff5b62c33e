"""Where the tests find the binary and the schemas, in one place: every Python
test runs the REAL release binary (scripts/test exports PIGEON_BIN) and
validates its output against the published schemas."""

from __future__ import annotations

import json
import os
from pathlib import Path

import jsonschema
import pytest

ROOT = Path(__file__).resolve().parents[2]


def pigeon_bin() -> str:
    path = os.environ.get("PIGEON_BIN", str(ROOT / "target" / "release" / "pigeon"))
    if not Path(path).is_file():
        pytest.fail(f"pigeon binary not found at {path} (build with `cargo build --release` or set PIGEON_BIN)")
    return path


def schema_validator(name: str) -> jsonschema.Draft202012Validator:
    """A validator for `schemas/<name>`, after checking the schema itself."""
    s = json.loads((ROOT / "schemas" / name).read_text("utf-8"))
    jsonschema.Draft202012Validator.check_schema(s)
    return jsonschema.Draft202012Validator(s)


def corpus_rows(corpus: Path) -> dict[str, dict[str, tuple]]:
    """split -> sample_id -> (prompt, answer, image bytes) of a corpus, read with pyarrow.

    What "the same rows" means when partitioned or resumed runs are compared
    with a single run (the shard boundaries may differ; the rows may not)."""
    import pyarrow.parquet as pq

    manifest = json.loads((corpus / "manifest.json").read_text())
    out: dict[str, dict[str, tuple]] = {}
    for shard in manifest["shards"]:
        split = out.setdefault(shard["split"], {})
        for row in pq.read_table(corpus / shard["file"]).to_pylist():
            assert row["sample_id"] not in split, f"{corpus}: {row['sample_id']} twice"
            split[row["sample_id"]] = (row["prompt"], row["answer"], tuple(i["bytes"] for i in row["images"]))
    return out
