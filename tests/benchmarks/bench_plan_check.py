"""What the plan check costs (``planner.min_agreement``). Prints figures.

    .venv/bin/python tests/benchmarks/bench_plan_check.py [--model model.affexp] [--repeats 3]

The model: ``--model``, else the newest learn-stage output under ``runs/cache/learn/`` whose
effect predictor keeps its instances (``effect_predictor=neighbors``, the default method's).
The start entities: the sample scenes of figures 7.2/7.3, perceived in DART
(``bench_planning.sample_entities``).

1. Per scene, bfs without and with the check (0.6 of 5 replays): plan, nodes expanded, plans
   checked and turned down, best time of ``--repeats``; the totals and their ratio.
2. The check itself on every batch of plans the searches checked: batched as the planner
   does (one model call per action and step for a chunk of plans x replays) against the
   naive way (each replay of each plan one entity at a time); same agreements.
3. Peak RSS of this process.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from affexp.learning.model import AffordanceModel
from affexp.planning import base
from affexp.planning.bfs import BreadthFirstSearch
from affexp.planning.plan_check import NeighborRollouts
from bench_planning import ROOT, goal_of, peak_rss_mb, sample_entities
from timing import timed_cpu


def find_model(path: str | None) -> Path:
    if path:
        return Path(path)
    for p in sorted((ROOT / "runs" / "cache" / "learn").glob("*/model.affexp"), key=lambda p: -p.stat().st_mtime):
        model = AffordanceModel.load(p)
        if all(hasattr(m.effect_predictor, "predict_ranked") for m in model.models.values()):
            return p
    raise SystemExit("no learned model with effect_predictor=neighbors under runs/cache/learn: run ./run.sh "
                     "'stages=[collect,learn]' (the default method) first, or pass --model")


def load_model(path: str | None) -> AffordanceModel:
    """The ``--model`` (or newest neighbour) model, loaded and named on stdout."""
    found = find_model(path)
    model = AffordanceModel.load(found)
    print(f"model {found} ({model.hash})")
    return model


def naive_agreement(check: NeighborRollouts, plan: list[str]) -> float:
    """Each replay of ``plan`` alone, one entity per model call."""
    hits = 0
    for j in range(check.rollouts):
        e = check.entity.copy()
        ids = np.zeros(1, dtype=np.int64)
        for action in plan:
            ids, eff = check.model.predict_action_ranked(action, e[None, :], np.array([j]))
            e = e + eff[0]
        hits += bool(check.goal.satisfied(e[None, :], (e - check.entity)[None, :], plan[-1], ids)[0])
    return hits / check.rollouts


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--model")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    model = load_model(args.model)
    scenes = sample_entities(model.layout)
    plain, checked = BreadthFirstSearch(), BreadthFirstSearch(min_agreement=0.6)
    totals = {"plain": 0.0, "checked": 0.0}
    print(f"{'scene':32s} {'without the check':34s} {'with the check (0.6 of 5)':40s} checked/rejected  seconds")
    for name, goal_name, entity in scenes:
        goal = goal_of(goal_name, model.layout)
        p0, _, c0 = timed_cpu(lambda: plain.plan(model, entity, goal), args.repeats)
        p1, _, c1 = timed_cpu(lambda: checked.plan(model, entity, goal), args.repeats)
        totals["plain"] += c0
        totals["checked"] += c1
        st = p1.stats.get("plan_check", {})
        print(f"{name:32s} {' '.join(a[:4] for a in p0.actions) or '-':26s} {p0.nodes_expanded:5d} n  "
              f"{' '.join(a[:4] for a in p1.actions) or '-':32s} {p1.nodes_expanded:5d} n  "
              f"{st.get('plans_checked', 0):4d}/{st.get('plans_rejected', 0):<4d}  {c0:.2f} / {c1:.2f}")
    print(f"total CPU: {totals['plain']:.2f} s without the check, {totals['checked']:.2f} s with it "
          f"({totals['checked'] / max(totals['plain'], 1e-9):.2f}x)")

    # 2. every plan one search checked, batched as the planner does and the naive way
    recorded: list[tuple[NeighborRollouts, list[list[str]]]] = []

    class Recording(NeighborRollouts):
        def accept(self, plans):   # type: ignore[no-untyped-def]
            recorded.append((self, [list(p) for p in plans]))
            return super().accept(plans)

    base.NeighborRollouts = Recording
    try:
        for name, goal_name, entity in scenes:
            checked.plan(model, entity, goal_of(goal_name, model.layout))
    finally:
        base.NeighborRollouts = NeighborRollouts
    n_plans = sum(len(p) for _, p in recorded)
    batched, _, cb = timed_cpu(lambda: [c.agreement(p) for c, p in recorded], args.repeats)
    naive, _, cn = timed_cpu(lambda: [[naive_agreement(c, q) for q in p] for c, p in recorded], args.repeats)
    assert all(np.allclose(b, n) for b, n in zip(batched, naive))
    print(f"the check on the {n_plans} plans the searches checked ({len(recorded)} batches): batched "
          f"{cb:.2f} s ({cb / max(n_plans, 1) * 1e3:.0f} ms a plan), naive (one replay, one entity per call) "
          f"{cn:.2f} s ({cn / max(cb, 1e-9):.1f}x)")
    print(f"peak RSS {peak_rss_mb():.0f} MB")


if __name__ == "__main__":
    main()
