"""The same config and seed twice, in separate folders: the same dataset, model, plans and results."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

AFFEXP = Path(sys.executable).with_name("affexp")
ARGS = ["debug=kinematic", "collect.settings=16", "seed=11", "recording.enabled=false"]


def _run(cwd: Path) -> tuple[str, list[dict]]:
    env = {**os.environ, "AFFEXP_CACHE": str(cwd / "cache")}
    env.pop("MLFLOW_TRACKING_URI", None)
    out = subprocess.run([str(AFFEXP), *ARGS], cwd=cwd, capture_output=True, text=True, env=env, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    results = next(cwd.glob("runs/20*/*/results.jsonl"))
    rows = [json.loads(line) for line in results.read_text().splitlines()]
    for row in rows:  # wall-clock timings are the only fields allowed to differ
        row.pop("timings", None)
    return out.stdout, rows


def _line(stdout: str, prefix: str) -> str:
    return next(ln for ln in stdout.splitlines() if ln.startswith(prefix)).split()[1]


def test_two_runs_with_the_same_seed_agree(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    out_a, rows_a = _run(tmp_path / "a")
    out_b, rows_b = _run(tmp_path / "b")
    assert _line(out_a, "dataset") == _line(out_b, "dataset")
    assert _line(out_a, "model") == _line(out_b, "model")
    assert [r["plan"] for r in rows_a] == [r["plan"] for r in rows_b]
    assert rows_a == rows_b
    assert any(r["plan_found"] for r in rows_a)
