"""The oracle's success on the ProcTHOR-style fixture houses stays in its band.

datasets/procthor-fixtures/procthor-style-15.jsonl.gz holds 15 houses written
by scripts/procthor-style-houses.py (--count 15 --seed 1), imported here with
ProcTHOR's real asset database. On them the oracle's SR is within 0.05 of its
SR on the 240-episode, 60-house sample of docs/agent.md ("How well it does"),
so these houses tell the truth about real-style homes. A change that moves the
oracle out of the band fails here: if it is an improvement, re-measure the
large sample and move the band with it (docs/agent.md says how).
"""

import json
import subprocess

from test_procthor import FIXTURES, pigeon_bin, run_import

HOUSES = FIXTURES / "procthor-style-15.jsonl.gz"

# Measured with the command in docs/agent.md (SR 0.883, SPL 0.496 here; the
# 240-episode sample: 0.892, 0.516); the band is the figure +- 0.05.
SR_LOW, SR_HIGH = 0.833, 0.933
SPL_LOW, SPL_HIGH = 0.446, 0.546


def test_oracle_on_the_fixture_houses_stays_in_its_band(tmp_path):
    proc, summary = run_import(HOUSES, tmp_path / "scenes")
    assert proc.returncode == 0, proc.stderr
    assert summary["imported"] == 15, summary
    out = tmp_path / "run"
    proc = subprocess.run(
        [pigeon_bin(), "eval", "--policy", "oracle", "--sample", str(tmp_path / "scenes"), "--count", "60",
         "--sample-seed", "7", "--out", str(out), "--log", "warn"],
        capture_output=True, text=True, timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["episodes"] == 60
    assert SR_LOW <= s["success_rate"] <= SR_HIGH, (s["success_rate"], s["failures"])
    assert SPL_LOW <= s["spl"] <= SPL_HIGH, (s["spl"], s["failures"])
    failed = round((1 - s["success_rate"]) * 60)
    assert sum(s["failures"].values()) == failed, "every failure has a cause"
