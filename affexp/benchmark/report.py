"""Benchmark tables over jobs: every method beside the thesis', over pipeline seeds.

``python -m affexp.benchmark.report <job or sweep dir>...`` reads each job's
``results.jsonl`` and ``.hydra/config.yaml`` (its ``method.name``, ``seed`` and overrides),
groups the jobs by their label (the method, or the overrides that differ from the seed)
and prints a Markdown table per goal: the success rate on positives pooled over seeds with
its 95 % Wilson interval and the per-seed range, success with replanning, the share of
negatives that got a plan, the median extra steps over the witness, mean nodes and
planning time, and the monitor's precision and recall; then one table of the positives
by whether the goal's object starts in the scanner's field (``affexp.benchmark.view``).
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from affexp.benchmark.summary import goal_metrics, wilson
from affexp.errors import AffexpError, DataError
from affexp.execution.results import read_results
from affexp.simulators.spec import ScannerSpec

RESULTS = "results.jsonl"


def find_jobs(paths: Sequence[str | Path]) -> list[Path]:
    """Job directories (holding ``results.jsonl``) at or below ``paths``."""
    out: list[Path] = []
    for p in map(Path, paths):
        if (p / RESULTS).is_file():
            out.append(p)
        elif p.is_dir():
            out.extend(sorted(f.parent for f in p.rglob(RESULTS)))
        else:
            raise DataError(f"{p} is neither a job directory with {RESULTS} nor a folder of jobs")
    return out


def job_label(job: Path) -> tuple[str, int]:
    """``(label, seed)`` of a job: its method name and the overrides other than seed/method."""
    cfg_file = job / ".hydra" / "config.yaml"
    over_file = job / ".hydra" / "overrides.yaml"
    cfg = yaml.safe_load(cfg_file.read_text()) if cfg_file.is_file() else {}
    overrides = yaml.safe_load(over_file.read_text()) if over_file.is_file() else []
    cfg = cfg or {}
    method = (cfg.get("method") or {}).get("name", "?")
    ablation = (cfg.get("ablation") or {}).get("name")
    scene_set = (((cfg.get("execute") or {}).get("generators") or {}).get("benchmark") or {}).get("seed", "?")
    shown = ("seed", "method", "experiment", "ablation", "execute.generators.benchmark.seed")
    extra = [o for o in overrides or [] if not o.split("=")[0].lstrip("+~") in shown and not o.startswith("hydra")]
    label = " ".join([method + (f"+{ablation}" if ablation else ""), *extra, f"(set {scene_set})"])
    return label, int(cfg.get("seed", 0))


def job_scanner(job: Path) -> ScannerSpec:
    """The scanner of a job's simulator (its config's ``simulator.scanner``, else the defaults)."""
    cfg_file = job / ".hydra" / "config.yaml"
    cfg = (yaml.safe_load(cfg_file.read_text()) if cfg_file.is_file() else None) or {}
    return ScannerSpec.geometry_of((cfg.get("simulator") or {}).get("scanner"))


def group_jobs(jobs: Sequence[Path]) -> dict[str, dict[int, list[dict[str, Any]]]]:
    """label -> seed -> results."""
    out: dict[str, dict[int, list[dict[str, Any]]]] = {}
    for job in jobs:
        label, seed = job_label(job)
        out.setdefault(label, {})[seed] = read_results(job / RESULTS)
    return out


def _pct(x: float) -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{100 * x:.0f} %"


def _num(x: float, fmt: str = "{:.1f}") -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else fmt.format(x)


def rows_for(groups: Mapping[str, Mapping[int, Sequence[Mapping[str, Any]]]], goal: str,
             order: Sequence[str] | None = None,
             scanners: Mapping[str, ScannerSpec] | None = None) -> list[dict[str, Any]]:
    """One row per label for ``goal``: pooled metrics and per-seed success range."""
    rows = []
    scanners = scanners or {}
    for label in order or sorted(groups, key=lambda s: (s != "thesis", s)):
        by_seed = groups[label]
        per_seed = {s: [r for r in rs if r["goal"] == goal] for s, rs in by_seed.items()}
        pooled = [r for rs in per_seed.values() for r in rs]
        if not pooled:
            continue
        m = goal_metrics(pooled, scanners.get(label))
        seeds = {s: goal_metrics(rs)["success"] for s, rs in per_seed.items() if rs}
        k = round(m["success"] * m["positives"]) if m["positives"] else 0
        lo, hi = wilson(k, int(m["positives"]))
        rows.append({"label": label, "seeds": len(seeds), "metrics": m, "per_seed": seeds, "ci": (lo, hi)})
    return rows


def markdown(groups: Mapping[str, Mapping[int, Sequence[Mapping[str, Any]]]],
             order: Sequence[str] | None = None, scanners: Mapping[str, ScannerSpec] | None = None) -> str:
    """The per-goal tables and the in-view table (see the module docstring); ``scanners``
    gives each label's scanner (default: :class:`~affexp.simulators.spec.ScannerSpec`'s)."""
    goals = sorted({r["goal"] for by_seed in groups.values() for rs in by_seed.values() for r in rs})
    head = ("| method | seeds | success (95 % CI) | per seed | with replanning | plans on negatives "
            "| extra steps | nodes | plan s | monitor P / R |")
    sep = "|" + "---|" * 10
    rows = {goal: rows_for(groups, goal, order, scanners) for goal in goals}
    out = []
    for goal in goals:
        out += [f"**{goal}**", "", head, sep]
        for row in rows[goal]:
            m = row["metrics"]
            lo, hi = row["ci"]
            seeds = " ".join(_pct(v) for _, v in sorted(row["per_seed"].items()))
            out.append(f"| {row['label']} | {row['seeds']} | {_pct(m['success'])} ({_pct(lo)}-{_pct(hi)}) | {seeds} "
                       f"| {_pct(m['success_replan'])} | {_pct(m['false_plans'])} | {_num(m['extra_steps'], '{:+.0f}')} "
                       f"| {_num(m['nodes'], '{:.0f}')} | {_num(m['plan_s'], '{:.2f}')} "
                       f"| {_pct(m['monitor_precision'])} / {_pct(m['monitor_recall'])} |")
        out.append("")
    out += ["**positives whose goal object starts in the scanner's field**", "",
            "| method | goal | in view | success in view | success out of view |", "|" + "---|" * 5]
    for goal in goals:
        for row in rows[goal]:
            m = row["metrics"]
            if not m["positives"]:
                continue
            out.append(f"| {row['label']} | {goal} | {m['positives_in_view']:.0f} of {m['positives']:.0f} "
                       f"| {_pct(m['success_in_view'])} | {_pct(m['success_out_of_view'])} |")
    out.append("")
    return "\n".join(out)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m affexp.benchmark.report", description=__doc__.splitlines()[0])
    parser.add_argument("paths", nargs="+", help="job directories or folders of jobs (e.g. a sweep's)")
    args = parser.parse_args(argv)
    try:
        jobs = find_jobs(args.paths)
        scanners = {job_label(job)[0]: job_scanner(job) for job in jobs}
        print(markdown(group_jobs(jobs), scanners=scanners))
    except AffexpError as exc:
        print(f"affexp: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
