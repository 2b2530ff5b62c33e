#!/usr/bin/env python3
"""What a collected corpus teaches, read as a trainer reads it.

    .venv/bin/python scripts/corpus-summary.py CORPUS_DIR [--markdown]

Prints, from the manifest: rows per task and split, the candidate-count
histogram of each selection task (with the share of rows offering 3 or more),
the most images a row of each task carries; and from the shards (pyarrow):
the object_confirm targets split into present and absent by the pixel-count
rule the reward uses (a target carries its own thresholds), the share of
greedy selections, and the mean images per row of each task. `--markdown`
prints the tables for docs/dataset.md.
"""

from __future__ import annotations

import argparse
import json
from collections import Counter, defaultdict
from pathlib import Path

import pyarrow.parquet as pq

SELECTIONS = ("frontier_select", "stair_select")


def confirmation_outcome(target: dict) -> str:
    share = target["pixel_count"] / max(target["image_pixels"], 1)
    if share >= target["present_threshold"]:
        return "present"
    if share <= target["absent_threshold"]:
        return "absent"
    return "ambiguous"


def read_rows(corpus: Path, manifest: dict):
    for shard in manifest["shards"]:
        table = pq.read_table(corpus / shard["file"], columns=["task", "answer", "images", "meta"])
        for task, answer, images, meta in zip(*(table.column(c).to_pylist() for c in ("task", "answer", "images", "meta"))):
            yield task, json.loads(answer), len(images or []), json.loads(meta)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("corpus", type=Path)
    parser.add_argument("--markdown", action="store_true", help="print the tables as Markdown")
    args = parser.parse_args()
    manifest = json.loads((args.corpus / "manifest.json").read_text())
    outcomes: Counter[str] = Counter()
    greedy: Counter[tuple[str, bool]] = Counter()
    images: dict[str, list[int]] = defaultdict(list)
    for task, answer, n_images, meta in read_rows(args.corpus, manifest):
        images[task].append(n_images)
        if task == "object_confirm":
            outcomes[confirmation_outcome(answer["target"] if "target" in answer else answer)] += 1
        if task in SELECTIONS and isinstance(meta.get("greedy"), bool):
            greedy[(task, meta["greedy"])] += 1

    counts = manifest["counts"]
    tasks = sorted({t for split in counts.values() for t, n in split.items() if n})
    total = sum(sum(split.values()) for split in counts.values())
    print(f"{args.corpus}: {total} rows ({manifest['recipe']['name']}), max_images {manifest.get('max_images')}")
    print("| task | train | val | share | images per row (mean, max) |")
    print("| --- | ---: | ---: | ---: | --- |")
    for t in tasks:
        tr, va = counts.get("train", {}).get(t, 0), counts.get("val", {}).get(t, 0)
        per = images.get(t, [])
        mean = sum(per) / len(per) if per else 0.0
        print(f"| `{t}` | {tr:,} | {va:,} | {100 * (tr + va) / max(total, 1):.1f} % | {mean:.2f}, {max(per, default=0)} |")
    print()
    for t, hist in manifest.get("candidate_counts", {}).items():
        rows = sum(hist.values())
        if not rows:
            continue
        three = sum(n for k, n in hist.items() if int(k) >= 3)
        cells = ", ".join(f"{k}: {n:,}" for k, n in sorted(hist.items(), key=lambda kv: int(kv[0])))
        print(f"`{t}` candidates per row ({rows:,} rows): {cells}; 3 or more: {100 * three / rows:.1f} %")
    for t in SELECTIONS:
        g, ng = greedy[(t, True)], greedy[(t, False)]
        if g + ng:
            print(f"`{t}` greedy picks: {g:,} of {g + ng:,} ({100 * g / (g + ng):.1f} %)")
    labelled = outcomes["present"] + outcomes["absent"]
    if labelled or outcomes["ambiguous"]:
        print(
            f"`object_confirm` targets: present {outcomes['present']:,} / absent {outcomes['absent']:,} "
            f"({100 * outcomes['present'] / max(labelled, 1):.1f} % present), ambiguous {outcomes['ambiguous']:,}"
        )
    dropped = manifest.get("dropped", {})
    if dropped:
        print("dropped: " + ", ".join(f"{k} {v:,}" for k, v in sorted(dropped.items())))


if __name__ == "__main__":
    main()
