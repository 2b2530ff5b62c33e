#!/usr/bin/env python3
"""Contact sheet of random rows of a corpus: each row's views (as the policy
saw them, markers drawn), its task, goal, the start of its prompt and its
target, so a person can judge a corpus at a glance.

    .venv/bin/python scripts/contact-sheet.py corpus/ --rows 6 --seed 1 --out sheet.png
    .venv/bin/python scripts/contact-sheet.py corpus/ --rows 6 --tasks object_confirm,stagnation_ban --out sheet.png

With --tasks, the rows are shared evenly among the tasks named.

Needs pyarrow and Pillow (the test venv has both)."""

from __future__ import annotations

import argparse
import io
import json
import random
import textwrap
from pathlib import Path

import pyarrow.parquet as pq
from PIL import Image, ImageDraw, ImageFont

THUMB_W = 320
TEXT_W = 560
PAD = 8


def rows_of(corpus: Path):
    for path in sorted(corpus.glob("*/*.parquet")):
        table = pq.read_table(path, columns=["sample_id", "task", "goal", "prompt", "answer", "images"])
        yield from table.to_pylist()


def thumb(image_bytes: bytes) -> Image.Image:
    im = Image.open(io.BytesIO(image_bytes)).convert("RGB")
    h = round(im.height * THUMB_W / im.width)
    return im.resize((THUMB_W, h))


def caption(row) -> list[str]:
    answer = json.loads(row["answer"])
    target = {k: v for k, v in answer.items() if k not in ("v", "task", "goal")}
    if "distances" in target:
        target["distances"] = [None if d is None else round(d, 2) for d in target["distances"]]
    prompt = " ".join(row["prompt"].replace("<image>", "[img]").split())
    lines = [f"{row['sample_id']}", f"task {row['task']}, goal {row['goal']}", ""]
    lines += textwrap.wrap("target: " + json.dumps(target), 80)
    lines += [""] + textwrap.wrap("prompt: " + prompt, 80)[:9]
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("corpus", type=Path)
    ap.add_argument("--rows", type=int, default=6)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--tasks", help="comma-separated tasks to show, the rows shared evenly among them")
    args = ap.parse_args()
    rows = list(rows_of(args.corpus))
    if not rows:
        raise SystemExit(f"{args.corpus}: no rows")
    random.Random(args.seed).shuffle(rows)
    if args.tasks:
        tasks = args.tasks.split(",")
        each = max(1, args.rows // len(tasks))
        picked = [r for t in tasks for r in [r for r in rows if r["task"] == t][:each]]
        if not picked:
            raise SystemExit(f"{args.corpus}: no rows of {args.tasks}")
    else:
        picked = rows[: args.rows]
    font = ImageFont.load_default()
    bands = []
    for row in picked:
        thumbs = [thumb(im["bytes"]) for im in row["images"]][:4]
        h = max(max(t.height for t in thumbs), 14 * len(caption(row)) + PAD)
        band = Image.new("RGB", (TEXT_W + 4 * (THUMB_W + PAD) + PAD, h + PAD), "white")
        draw = ImageDraw.Draw(band)
        for i, line in enumerate(caption(row)):
            draw.text((PAD, PAD + 14 * i), line, fill="black", font=font)
        x = TEXT_W
        for t in thumbs:
            band.paste(t, (x, PAD // 2))
            x += THUMB_W + PAD
        bands.append(band)
    sheet = Image.new("RGB", (bands[0].width, sum(b.height for b in bands)), "white")
    y = 0
    for b in bands:
        sheet.paste(b, (0, y))
        y += b.height
    sheet.save(args.out)
    print(f"{args.out}: {len(picked)} of {len(rows)} rows")


if __name__ == "__main__":
    main()
