"""Planning benchmark on a learned thesis-size model and the thesis' sample scenes. Prints figures.

    .venv/bin/python tests/benchmarks/bench_planning.py [--model model.affexp] [--repeats 3]

The model: ``--model`` (a ``model.affexp``), else the newest learn-stage output under
``runs/cache/learn/``, else one learned here by ``affexp 'stages=[collect,learn]'`` (the main
job's DART collection, 1 000 settings, about 3 minutes). The start entities: each scene of
``affexp/scenarios/sample_plans.yaml`` reset in the DART simulator and scanned, as the
execute stage does.

1. Depth 5 on every scene, side by side: the bfs of before (Algorithm 1 with the whole
   frontier in one model call per action and full 35 103-feature entities, kept here only),
   today's bfs with its switches off (``compact``, ``prune_noops``, ``merge_states``: Algorithm
   1 as written), the default bfs and best_first. Time (best of ``--repeats``), nodes
   expanded, and a check that every variant returns the very same plan.
2. Peak RSS of a depth-8 search (``--deep``), each run in a fresh process, on the scenes
   without a plan (the exhaustive searches): default bfs and best_first.
3. ``max_depth=100``: each search ends inside its node budget with the one-line message.

On a shared machine, ``--threads 1`` shows how much of the time is BLAS threads waiting
for busy cores: the searches are a series of mid-sized matrix products (the SVM kernels).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import yaml

from affexp.execution.report import plan_code
from affexp.planning import Goal
from affexp.planning.best_first import BestFirstSearch
from affexp.planning.bfs import BreadthFirstSearch
from timing import timed_cpu

ROOT = Path(__file__).resolve().parents[2]
GOALS = ROOT / "conf" / "goal"
ALGORITHM_1 = {"compact": False, "prune_noops": False, "merge_states": False}


def find_model(path: str | None) -> Path:
    """``path``, the newest ``runs/cache/learn/*/model.affexp``, or one learned now."""
    if path:
        return Path(path)
    found = sorted((ROOT / "runs" / "cache" / "learn").glob("*/model.affexp"), key=lambda p: p.stat().st_mtime)
    if found:
        return found[-1]
    print("no --model and no learned model under runs/cache/learn: running affexp 'stages=[collect,learn]' "
          "(DART, 1 000 settings, ~3 min)", flush=True)
    subprocess.run([str(Path(sys.executable).parent / "affexp"), "stages=[collect,learn]", "recording.enabled=false"],
                   cwd=ROOT, check=True)
    return find_model(None)


def sample_entities(layout) -> list[tuple[str, str, np.ndarray]]:
    """(scene name, goal name, start entity) of every sample scene, perceived in DART."""
    from hydra import compose, initialize_config_module

    from affexp import registry
    from affexp.execution.scenarios import load_scenarios
    from affexp.stages.evaluate import scenario_seed

    with initialize_config_module("affexp.conf", version_base=None):
        cfg = compose("config")
    sim = registry.build("simulator", cfg.simulator)
    extractor = registry.build("features", cfg.features)
    out = []
    try:
        for i, s in enumerate(load_scenarios("sample_plans", {})):
            sim.reset(s.scene, seed=scenario_seed(int(cfg.seed), i))
            obs = sim.observe()
            extractor.fit([obs])
            if extractor.layout_.fingerprint != layout.fingerprint:
                raise SystemExit(f"the model was learned on another feature layout than {cfg.features.name}'s")
            out.append((s.name, str(s.goal), np.asarray(extractor.transform([obs])[0], dtype=np.float64)))
    finally:
        sim.close()
    return out


def goal_of(name: str, layout) -> Goal:
    return Goal.from_config(yaml.safe_load((GOALS / f"{name}.yaml").read_text()), layout)


def full_entity_bfs(model, entity: np.ndarray, goal: Goal, max_depth: int) -> tuple[list[str], list[int], int]:
    """The bfs of before issue 13: level by level, the whole frontier of full entities in
    one call per action, every child kept; stops at the first depth holding a plan and
    returns its best (smallest error, then queue order). ``(actions, effect ids, expanded)``."""
    actions = model.actions
    idx = goal.effect_index
    entities, effects = entity[None, :], np.zeros((1, idx.size))
    paths: list[tuple[int, ...]] = [()]
    id_paths: list[tuple[int, ...]] = [()]
    expanded = 0
    for _ in range(max_depth):
        expanded += len(paths)
        kids_e, kids_f, kids_p, kids_i, hits = [], [], [], [], []
        for a, action in enumerate(actions):
            ids, eff = model.predict_action(action, entities)
            nxt, nxt_f = entities + eff, effects + eff[:, idx]
            sat = goal.satisfied(nxt, nxt_f, action, ids)
            err = goal.error(nxt, nxt_f, action, ids)
            for j in range(len(paths)):
                p, q = paths[j] + (a,), id_paths[j] + (int(ids[j]),)
                if sat[j]:
                    hits.append((round(float(err[j]), 9), p, q))
                kids_p.append(p)
                kids_i.append(q)
            kids_e.append(nxt)
            kids_f.append(nxt_f)
        if hits:
            _, p, q = min(hits)          # smallest error, then lexicographic action order
            return [actions[a] for a in p], list(q), expanded
        entities, effects, paths, id_paths = np.concatenate(kids_e), np.concatenate(kids_f), kids_p, kids_i
    return [], [], expanded


def peak_rss_mb() -> float:
    """This process's peak resident set (VmHWM; unlike ru_maxrss it is not inherited from
    the parent across exec), in MB."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def child(args: argparse.Namespace) -> None:
    """One search in this process: prints time, status and peak RSS as JSON."""
    from affexp.learning.model import AffordanceModel

    model = AffordanceModel.load(args.model)
    data = np.load(args.child)
    cls = BestFirstSearch if args.strategy == "best_first" else BreadthFirstSearch
    goal = goal_of(str(data["goal"]), model.layout)
    rss0 = peak_rss_mb()
    t = time.perf_counter()
    plan = cls(max_depth=args.depth).plan(model, data["entity"], goal)
    print(json.dumps({"s": time.perf_counter() - t, "status": plan.stats["status"], "message": plan.stats["message"],
                      "nodes": plan.nodes_expanded, "estimate_mb": plan.stats["memory_estimate_mb"], "rss0_mb": rss0,
                      "rss_mb": peak_rss_mb(), "plan": " ".join(plan.actions)}))


def in_child(model: Path, strategy: str, depth: int, goal: str, entity: np.ndarray, tmp: Path,
             threads: list[str]) -> dict:
    np.savez(tmp, goal=goal, entity=entity)
    out = subprocess.run([sys.executable, __file__, "--model", str(model), "--child", str(tmp), "--strategy", strategy,
                          "--depth", str(depth), *threads], capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def bench_depth5(model, scenes, repeats: int) -> list[str]:
    """Section 1; returns the names of the scenes without a plan."""
    variants = [("bfs, switches off", BreadthFirstSearch(**ALGORITHM_1)), ("bfs (default)", BreadthFirstSearch()),
                ("best_first", BestFirstSearch())]
    name, goal_name, e = scenes[0]
    BreadthFirstSearch(max_depth=2).plan(model, e, goal_of(goal_name, model.layout))      # warm up BLAS and caches
    print(f"[1] depth 5 on the {len(scenes)} sample scenes, best of {repeats}; time in s (nodes expanded)")
    print(f"  {'scene':24s} {'before':>13s} " + " ".join(f"{v:>19s}" for v, _ in variants) + "  plan")
    empty, rows = [], []
    for name, goal_name, e in scenes:
        goal = goal_of(goal_name, model.layout)
        (acts, ids, n_old), t_old, c_old = timed_cpu(lambda: full_entity_bfs(model, e, goal, 5), repeats)
        cells, times, cpu = [], [t_old], [c_old]
        for label, s in variants:
            plan, t, c = timed_cpu(lambda: s.plan(model, e, goal), repeats)
            assert (plan.actions, plan.effect_ids) == (acts, ids), f"{name}: {label} plans {plan.actions}, before {acts}"
            cells.append(f"{t:8.3f} ({plan.nodes_expanded:4d})")
            times.append(t)
            cpu.append(c)
        rows.append((bool(acts), times, cpu))
        if not acts:
            empty.append(name)
        print(f"  {name:24s} {t_old:6.3f} ({n_old:4d}) " + " ".join(f"{c:>19s}" for c in cells) +
              f"  {' '.join(acts) or 'no plan'}")
    none = np.array([not r[0] for r in rows])
    print("  same plans from all four on every scene")
    for what, col in (("wall", 1), ("CPU", 2)):
        t = np.array([r[col] for r in rows])
        for label, sel in (("no plan (exhaustive)", none), ("plan found", ~none)):
            if sel.any():
                m = t[sel].mean(axis=0)
                print(f"  {what:4s} {label:20s}: mean before {m[0]:.3f} s, switches off {m[1]:.3f} s, bfs {m[2]:.3f} s "
                      f"(x{m[0] / m[2]:.0f}; per scene x{(t[sel, 0] / t[sel, 2]).min():.0f}..x"
                      f"{(t[sel, 0] / t[sel, 2]).max():.0f}, slowest {t[sel, 2].max():.3f} s), best_first {m[3]:.3f} s "
                      f"(x{m[0] / m[3]:.0f})")
    return empty


def bench_children(model_path: Path, scenes, names: list[str], depth: int, label: str, threads: int | None) -> None:
    import tempfile

    print(f"[{label}] max_depth={depth} on the scenes without a plan at depth 5, each search in a fresh process "
          f"(plans as letters: F forward, L/R turn, U lift, D drop; same plan from both unless a budget stopped one)")
    with tempfile.TemporaryDirectory() as tmp:
        for name, goal_name, e in scenes:
            if name not in names:
                continue
            got = {}
            for strategy in ("bfs", "best_first"):
                r = got[strategy] = in_child(model_path, strategy, depth, goal_name, e, Path(tmp) / "start.npz",
                                             ["--threads", str(threads)] if threads else [])
                print(f"  {name:24s} {strategy:10s} {r['s']:7.2f} s  {r['nodes']:6d} nodes  peak RSS {r['rss_mb']:6.0f} MB "
                      f"(model loaded: {r['rss0_mb']:.0f} MB, search estimate {r['estimate_mb']:.0f} MB)  {r['message']}"
                      + (f": {plan_code(r['plan'].split())}" if r["plan"] else ""))
            if all(r["status"] != "budget_exhausted" for r in got.values()):
                assert got["bfs"]["plan"] == got["best_first"]["plan"], f"{name}: bfs and best_first disagree"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default=None, help="a model.affexp (default: the newest under runs/cache/learn)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--deep", type=int, default=8, help="max_depth of the peak-RSS section")
    parser.add_argument("--threads", type=int, default=None,
                        help="limit BLAS to this many threads (default: the library's own, one per core)")
    parser.add_argument("--child", default=None, help=argparse.SUPPRESS)
    parser.add_argument("--strategy", default="bfs", help=argparse.SUPPRESS)
    parser.add_argument("--depth", type=int, default=5, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.threads:
        from threadpoolctl import threadpool_limits

        threadpool_limits(args.threads)
    if args.child:
        child(args)
        return
    from affexp.learning.model import AffordanceModel

    path = find_model(args.model)
    model = AffordanceModel.load(path)
    load = os.getloadavg()
    from threadpoolctl import threadpool_info

    blas = ", ".join(f"{i['internal_api']} {i['num_threads']} threads" for i in threadpool_info())
    print(f"model {path} ({model.hash}, {model.layout.n_features} features); load average {load[0]:.1f} "
          f"on {os.cpu_count()} cores; {blas}")
    scenes = sample_entities(model.layout)
    empty = bench_depth5(model, scenes, args.repeats)
    print()
    bench_children(path, scenes, empty, args.deep, "2", args.threads)
    print()
    bench_children(path, scenes, empty, 100, "3", args.threads)
    print(f"load average at the end {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
