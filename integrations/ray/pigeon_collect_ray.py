"""Run a partitioned `pigeon collect` on a Ray cluster, then merge the pieces.

    python integrations/ray/pigeon_collect_ray.py \\
        --recipe /shared/recipes/pigeon-30k.toml --out /shared/corpus-30k \\
        --pieces 16 --pigeon /opt/pigeon/bin/pigeon [--address auto]

(or `python -m pigeon_collect_ray ...` with this file on the Python path).

One Ray task per piece runs the `pigeon` binary on a worker with
`--shard-index I --shard-count K --resume` into OUT/pieces/piece-I-of-K; when
every piece is whole, `pigeon collect merge` joins them into OUT/corpus, the
corpus a trainer loads. A piece's rows depend only on the recipe and the
piece's scene jobs, so the merged corpus holds exactly the rows of a
single-machine run, whatever K and however the tasks were scheduled or
retried (docs/scale.md).

A task whose worker dies (a node lost, a pre-empted VM) is retried by Ray and
resumes its piece's partial output from its last finished shard; a piece
already whole is not run again, so the launcher itself can be re-run after an
interruption. `pigeon collect` locks its output directory, so no piece is ever
written by two processes at once.

Before it starts anything the launcher checks, on every alive node, that the
binary runs and the recipe and the output directory are reachable, and stops
with a message that names what is wrong otherwise.

Needs `ray` (tested with ray==2.61.0); `tqdm` for progress bars if installed.
The workers need only the `pigeon` binary and the shared directory.
"""

from __future__ import annotations

import argparse
import ctypes
import json
import os
import re
import resource
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import ray
from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

PIECES_DIR = "pieces"
CORPUS_DIR = "corpus"
LOG_DIR = "launcher"
MANIFEST = "manifest.json"
CHECKPOINT = ".collect-progress.json"
PIECE_NAME = re.compile(r"^piece-(\d+)-of-(\d+)$")
# Exit code of a launcher run stopped before it started anything.
EXIT_PREFLIGHT = 2


class PreflightError(RuntimeError):
    """The cluster cannot run this collection; nothing was started."""


class PieceInterrupted(RuntimeError):
    """`pigeon collect` was killed or found its directory busy: worth a retry."""


class PieceFailed(RuntimeError):
    """`pigeon collect` stopped with an error (bad input): a retry would fail too."""


def piece_dir(out: Path, index: int, count: int) -> Path:
    return out / PIECES_DIR / f"piece-{index:05d}-of-{count:05d}"


def piece_is_whole(directory: Path) -> bool:
    """A finished piece has its manifest and no checkpoint (`pigeon collect` removes it last)."""
    return (directory / MANIFEST).is_file() and not (directory / CHECKPOINT).exists()


def _die_with_parent() -> None:
    """Child side of fork: get SIGKILL when the Ray worker that started us dies."""
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except OSError:
        pass  # not Linux: the directory lock still keeps a retry from writing beside us


def _children_cpu() -> float:
    """User + system CPU seconds of this process's finished children."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _log(out: Path, record: dict[str, Any]) -> None:
    """Append one line to OUT/launcher/attempts.jsonl (one write, so lines never interleave)."""
    record = {"time": time.time(), "host": socket.gethostname(), **record}
    line = (json.dumps(record, sort_keys=True) + "\n").encode()
    fd = os.open(out / LOG_DIR / "attempts.jsonl", os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
    try:
        os.write(fd, line)
    finally:
        os.close(fd)


@ray.remote
class Board:
    """The latest progress line of every piece, for the launcher's bars."""

    def __init__(self) -> None:
        self.lines: dict[int, dict[tuple[str, str], dict[str, Any]]] = {}

    def update(self, index: int, line: dict[str, Any]) -> None:
        key = (line.get("event", ""), line.get("split", ""))
        self.lines.setdefault(index, {})[key] = line

    def rows(self) -> int:
        total = 0
        for lines in self.lines.values():
            done = lines.get(("done", ""))
            if done is not None:
                total += done["rows"]["train"] + done["rows"]["val"]
            else:
                total += sum(v["rows"] for (event, _), v in lines.items() if event == "progress")
        return total


@ray.remote
def check_node(pigeon: str, recipe: str, out: str) -> dict[str, Any]:
    """Run on one node: does the binary run, and are the recipe and the output directory there?"""
    host = socket.gethostname()
    problems = []
    version = None
    if not os.path.isfile(pigeon):
        problems.append(f"the pigeon binary {pigeon} does not exist")
    elif not os.access(pigeon, os.X_OK):
        problems.append(f"the pigeon binary {pigeon} is not executable")
    else:
        try:
            run = subprocess.run([pigeon, "--version"], capture_output=True, text=True, timeout=60)
            if run.returncode == 0:
                version = run.stdout.strip()
            else:
                problems.append(f"{pigeon} --version failed: {run.stderr.strip()[-300:]}")
        except (OSError, subprocess.TimeoutExpired) as e:
            problems.append(f"{pigeon} does not run: {e}")
    if not os.path.isfile(recipe) or not os.access(recipe, os.R_OK):
        problems.append(f"the recipe {recipe} is not a readable file")
    probe = Path(out) / LOG_DIR / f".probe-{host}-{os.getpid()}"
    try:
        probe.parent.mkdir(parents=True, exist_ok=True)
        probe.write_text("pigeon launcher probe\n")
        probe.unlink()
    except OSError as e:
        problems.append(f"the output directory {out} is not writable: {e.strerror or e}")
    return {"host": host, "version": version, "problems": problems}


@ray.remote
def collect_piece(
    pigeon: str, recipe: str, out: str, index: int, count: int, threads: int, board: Any
) -> dict[str, Any]:
    """Make piece `index` of `count` whole: resume its partial output, or skip it if it is whole."""
    out_path = Path(out)
    directory = piece_dir(out_path, index, count)
    if piece_is_whole(directory):
        manifest = json.loads((directory / MANIFEST).read_text())
        board.update.remote(index, _done_from_manifest(manifest, index, count))
        return {"index": index, "skipped": True, "wall_time_s": manifest.get("wall_time_s", 0.0)}
    command = [
        pigeon, "collect", "--recipe", recipe, "--out", str(directory),
        "--shard-index", str(index), "--shard-count", str(count),
        "--resume", "--threads", str(threads), "--progress", "jsonl",
    ]  # fmt: skip
    started = time.time()
    cpu_before = _children_cpu()
    child = subprocess.Popen(
        command, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
        text=True, preexec_fn=_die_with_parent,
    )  # fmt: skip
    _log(out_path, {"event": "start", "piece": index, "pieces": count, "worker_pid": os.getpid(), "pigeon_pid": child.pid})
    messages: list[str] = []
    assert child.stderr is not None
    for raw in child.stderr:
        line = raw.strip()
        if line.startswith("{"):
            try:
                board.update.remote(index, json.loads(line))
                continue
            except json.JSONDecodeError:
                pass
        if line:
            messages = (messages + [line])[-30:]
    code = child.wait()
    cpu = _children_cpu() - cpu_before
    _log(out_path, {"event": "end", "piece": index, "pieces": count, "worker_pid": os.getpid(), "exit": code, "cpu_s": cpu})
    tail = "\n".join(messages)
    if code < 0 or "another `pigeon collect` is writing" in tail:
        raise PieceInterrupted(f"piece {index} of {count}: pigeon stopped (exit {code}); retrying\n{tail}")
    if code != 0:
        raise PieceFailed(f"piece {index} of {count}: pigeon collect failed (exit {code}):\n{tail}")
    return {"index": index, "skipped": False, "wall_time_s": time.time() - started}


@ray.remote
def merge_pieces(pigeon: str, out: str, count: int) -> str:
    """`pigeon collect merge` of every piece into OUT/corpus.partial, renamed to OUT/corpus when whole."""
    out_path = Path(out)
    corpus = out_path / CORPUS_DIR
    if (corpus / MANIFEST).is_file():
        return f"{corpus}: already merged"
    partial = out_path / f"{CORPUS_DIR}.partial"
    if partial.exists():
        shutil.rmtree(partial)  # a merge cut off: it holds only hard links, redo it
    pieces = [str(piece_dir(out_path, i, count)) for i in range(count)]
    run = subprocess.run([pigeon, "collect", "merge", *pieces, "--out", str(partial)], capture_output=True, text=True)
    if run.returncode != 0:
        raise PieceFailed(f"pigeon collect merge failed (exit {run.returncode}):\n{run.stderr[-3000:]}")
    os.rename(partial, corpus)
    return run.stderr.strip()


def _done_from_manifest(manifest: dict[str, Any], index: int, count: int) -> dict[str, Any]:
    counts = manifest.get("counts", {})
    rows = {split: sum(counts.get(split, {}).values()) for split in ("train", "val")}
    return {"event": "done", "shard_index": index, "shard_count": count, "rows": rows}


def preflight(args: argparse.Namespace, out: Path) -> None:
    """Check everything a run needs before starting any piece; raise PreflightError otherwise."""
    if args.pieces < 1:
        raise PreflightError("--pieces must be at least 1")
    if args.cpus_per_piece < 1:
        raise PreflightError("--cpus-per-piece must be at least 1")
    pieces = out / PIECES_DIR
    if pieces.is_dir():
        for entry in sorted(pieces.iterdir()):
            match = PIECE_NAME.match(entry.name)
            if match is None or int(match.group(2)) != args.pieces:
                raise PreflightError(
                    f"{entry}: the output directory holds pieces of another run "
                    f"(not of --pieces {args.pieces}); use the same --pieces or another --out"
                )
    nodes = [n for n in ray.nodes() if n.get("Alive")]
    if not nodes:
        raise PreflightError("the Ray cluster has no alive node")
    checks = [
        check_node.options(
            scheduling_strategy=NodeAffinitySchedulingStrategy(node_id=n["NodeID"], soft=False), num_cpus=0
        ).remote(args.pigeon, args.recipe, str(out))
        for n in nodes
    ]
    reports = ray.get(checks)
    problems = [f"{r['host']}: {p}" for r in reports for p in r["problems"]]
    versions = {r["version"] for r in reports if r["version"]}
    if len(versions) > 1:
        problems.append(f"the nodes run different pigeon versions: {sorted(versions)}")
    if problems:
        raise PreflightError("; ".join(problems))


def make_bars(count: int, use_tqdm: bool) -> tuple[Any, Any]:
    if use_tqdm:
        try:
            from tqdm import tqdm

            return (
                tqdm(total=count, desc="pieces", unit="piece", position=0),
                tqdm(desc="samples", unit="row", position=1),
            )
        except ImportError:
            pass
    return None, None


def run(args: argparse.Namespace) -> int:
    out = Path(args.out).resolve()
    args.recipe = str(Path(args.recipe).resolve())
    args.pigeon = str(Path(args.pigeon).resolve()) if os.sep in args.pigeon else args.pigeon
    ray.init(address=args.address, num_cpus=args.num_cpus if args.address is None else None,
             include_dashboard=False, logging_level="WARNING")  # fmt: skip
    try:
        preflight(args, out)
    except PreflightError as e:
        print(f"pigeon_collect_ray: {e}", file=sys.stderr)
        return EXIT_PREFLIGHT
    started = time.time()
    board = Board.remote()
    task = collect_piece.options(
        num_cpus=args.cpus_per_piece, max_retries=args.max_retries, retry_exceptions=[PieceInterrupted]
    )
    pending = {
        task.remote(args.pigeon, args.recipe, str(out), i, args.pieces, args.cpus_per_piece, board): i
        for i in range(args.pieces)
    }
    pieces_bar, rows_bar = make_bars(args.pieces, sys.stderr.isatty() or args.bars)
    results = []
    failure = None
    while pending:
        ready, _ = ray.wait(list(pending), num_returns=1, timeout=0.5)
        for ref in ready:
            index = pending.pop(ref)
            try:
                results.append(ray.get(ref))
            except ray.exceptions.RayError as e:
                failure = failure or f"piece {index}: {e}"
            if pieces_bar is not None:
                pieces_bar.update(1)
        if rows_bar is not None:
            rows_bar.n = ray.get(board.rows.remote())
            rows_bar.refresh()
    for bar in (pieces_bar, rows_bar):
        if bar is not None:
            bar.close()
    if failure is not None:
        print(f"pigeon_collect_ray: {failure}", file=sys.stderr)
        return 1
    summary = ray.get(merge_pieces.options(num_cpus=1).remote(args.pigeon, str(out), args.pieces))
    wall = time.time() - started
    rows = ray.get(board.rows.remote())
    skipped = sum(1 for r in results if r["skipped"])
    print(summary, file=sys.stderr)
    print(
        f"pigeon_collect_ray: {args.pieces} pieces ({skipped} already whole), {rows} rows "
        f"in {wall:.1f} s ({rows / max(wall, 1e-9):.1f} rows/s); corpus in {out / CORPUS_DIR}",
        file=sys.stderr,
    )
    return 0


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        prog="pigeon_collect_ray",
        description="Partitioned `pigeon collect` on a Ray cluster, merged at the end (docs/scale.md).",
    )
    p.add_argument("--recipe", required=True, help="the recipe TOML, at a path every worker can read")
    p.add_argument("--out", required=True, help="shared output directory: pieces/, corpus/ (the merged corpus), launcher/")
    p.add_argument("--pieces", type=int, required=True, help="K, the number of pieces (Ray tasks)")
    p.add_argument("--pigeon", required=True, help="path of the pigeon binary on the workers")
    p.add_argument("--address", default=None, help="Ray cluster address (e.g. auto, ray://head:10001); a local cluster when left out")
    p.add_argument("--num-cpus", type=int, default=None, help="CPUs of the local cluster (only without --address)")
    p.add_argument("--cpus-per-piece", type=int, default=1, help="CPUs each task reserves, and `pigeon collect --threads`")
    p.add_argument("--max-retries", type=int, default=3, help="retries of a piece whose worker dies or whose pigeon is killed")
    p.add_argument("--bars", action="store_true", help="show progress bars even when stderr is not a terminal")
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    return run(parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
