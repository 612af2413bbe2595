"""Planning benchmark: per-node vs batched bfs, batched bfs vs best-first. Prints figures.

    .venv/bin/python tests/benchmarks/bench_planning.py [--goals 40] [--repeats 3]

1. Nodes and time to depth 5 for Algorithm 1 as written (one model call per node and
   action; kept here only) against ``bfs`` with the whole frontier in one call per action,
   on a goal nothing reaches, so both build the full tree of 3 906 nodes.
2. ``bfs`` against ``best_first`` on random reachable goals (depth 1-5): expansions,
   model calls and time, and a check that both return the same plan.
3. The same on thesis-like goals (advance, lift, stack, effect id) in the hand-built
   :class:`ToyPredictor` world, where effects have the robot's structure.
4. With ``--learned N``: a model learned from N settings of the kinematic world
   (``debug=kinematic``, 35 103 features), and the four goal configs from the entities of
   ``--starts`` collected settings.

Two stand-in models over a 903-feature layout (30 x 30 mean distances, encoders,
tension): ``RandomPredictor`` (prototype table, near-free calls) and an SVM-backed one
(an ``sklearn.svm.SVC`` per action on 60 entity features, 20 effect classes), whose
per-call overhead is like the learned model's.
"""

from __future__ import annotations

import argparse
import math
import time
from collections import deque
from pathlib import Path

import numpy as np
import yaml

from affexp.features.layout import Block, FeatureLayout
from affexp.planning import EffectId, Goal, Term
from affexp.planning.best_first import BestFirstSearch
from affexp.planning.bfs import BreadthFirstSearch
from affexp.testing.planning import RandomPredictor, ToyPredictor, toy_entity
from timing import timed


CONF = Path(__file__).resolve().parents[2] / "conf" / "goal"


def layout() -> FeatureLayout:
    return FeatureLayout([Block("scan.mean", "scanner", (30, 30), 8.0),
                          Block("encoder.translation", "encoders", (), 1.6),
                          Block("encoder.rotation", "encoders", (), math.pi / 4),
                          Block("crane.tension", "crane", (), 20.0)])


class SVMPredictor:
    """Prototypes of a RandomPredictor, effect ids from one fitted SVC per action."""

    def __init__(self, lay: FeatureLayout, n_classes: int = 20, n_relevant: int = 60, seed: int = 0):
        from sklearn.svm import SVC

        rng = np.random.default_rng(seed)
        table = RandomPredictor(lay, n_classes=n_classes, seed=seed, density=0.1)
        self.layout, self.actions, self._table = lay, table.actions, table
        self._svm, self._relevant = {}, {}
        for a in self.actions:
            rel = np.sort(rng.choice(lay.n_features, n_relevant, replace=False))
            x = rng.normal(size=(400, n_relevant))
            y = np.argmax(x[:, :n_classes] + 0.1 * rng.normal(size=(400, n_classes)), axis=1)
            self._svm[a] = SVC(kernel="rbf", gamma="scale").fit(x, y)
            self._relevant[a] = rel

    def predict_action(self, action: str, entities: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        ids = self._svm[action].predict(entities[:, self._relevant[action]] / 3.0).astype(np.int64)
        return ids, self._table.prototypes[action][ids]

    def effect_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return self._table.effect_bounds()


def per_node_bfs(model, entity: np.ndarray, goal: Goal, max_depth: int) -> tuple[list[str] | None, int]:
    """Algorithm 1 verbatim: pop one node, test it, call every action's model on it alone."""
    queue = deque([(entity, (), np.zeros_like(entity), None, None)])
    expanded = 0
    while queue:
        s, plan, effect, action, eid = queue.popleft()
        if goal.satisfied(s[None], effect[None], action, None if eid is None else np.array([eid]))[0]:
            return list(plan), expanded
        if len(plan) >= max_depth:
            continue
        expanded += 1
        for a in model.actions:
            ids, e = model.predict_action(a, s[None])
            queue.append((s + e[0], plan + (a,), effect + e[0], a, int(ids[0])))
    return None, expanded


def random_goal(model, lay: FeatureLayout, rng: np.random.Generator) -> tuple[np.ndarray, Goal, int]:
    start = np.concatenate([rng.uniform(0.4, 8.0, 900), [0.0, 0.0, 0.0]])
    depth = int(rng.integers(1, 6))
    e, total = start.copy(), np.zeros_like(start)
    for _ in range(depth):
        _, eff = model.predict_action(model.actions[int(rng.integers(5))], e[None])
        e, total = e + eff[0], total + eff[0]
    changed = np.flatnonzero(np.abs(total) > 0.02 * lay.max_change)
    picks = rng.choice(changed, size=min(3, changed.size), replace=False) if changed.size else [lay.n_features - 3]
    return start, Goal(lay, effect=[Term(lay.name(int(i)), target=float(total[i])) for i in picks]), depth


def bench_per_node(model, name: str, repeats: int) -> None:
    lay = model.layout
    start = np.concatenate([np.full(900, 4.0), [0.0, 0.0, 0.0]])
    never = Goal(lay, effect=[Term("crane.tension", target=1e3)])           # nothing reaches it
    (plan_a, exp_a), t_a = timed(lambda: per_node_bfs(model, start, never, 5), repeats)
    res_b, t_b = timed(lambda: BreadthFirstSearch(max_depth=5).plan(model, start, never), repeats)
    assert plan_a is None and not res_b.found and exp_a == res_b.nodes_expanded
    print(f"[{name}] full tree to depth 5 (unreachable goal), best of {repeats}")
    print(f"  per-node bfs : {exp_a:5d} nodes expanded, {5 * exp_a:5d} model calls, {t_a * 1e3:9.1f} ms")
    print(f"  batched bfs  : {res_b.nodes_expanded:5d} nodes expanded, {res_b.stats['model_calls']:5d} model calls, "
          f"{t_b * 1e3:9.1f} ms")
    print(f"  speed-up batched / per-node: x{t_a / t_b:.1f}")


def bench_informed(model, name: str, n_goals: int, repeats: int) -> None:
    lay = model.layout
    rng = np.random.default_rng(7)
    rows = []
    for _ in range(n_goals):
        start, goal, depth = random_goal(model, lay, rng)
        a, t_a = timed(lambda: BreadthFirstSearch().plan(model, start, goal), repeats)
        b, t_b = timed(lambda: BestFirstSearch().plan(model, start, goal), repeats)
        assert (a.found, a.actions, a.effect_ids) == (b.found, b.actions, b.effect_ids), "strategies disagree"
        rows.append((len(a.steps) if a.found else -1, a.nodes_expanded, b.nodes_expanded,
                     a.stats["model_calls"], b.stats["model_calls"], t_a, t_b))
    r = np.array(rows, dtype=float)
    found = r[:, 0] >= 0
    print(f"[{name}] {n_goals} random goals ({int(found.sum())} reachable within depth 5; same plans from both)")
    print(f"  plan depth         : " + ", ".join(f"{d}:{int((r[:, 0] == d).sum())}" for d in range(0, 6)))
    for label, i, j, unit in [("nodes expanded", 1, 2, ""), ("model calls", 3, 4, ""), ("time", 5, 6, " ms")]:
        k = 1e3 if unit else 1
        print(f"  {label:18s} : bfs {r[:, i].sum() * k:9.1f}{unit}  best_first {r[:, j].sum() * k:9.1f}{unit}  "
              f"ratio bfs/best_first x{r[:, i].sum() / max(r[:, j].sum(), 1e-12):.1f}")
    deep = r[:, 0] >= 4
    if deep.any():
        print(f"  depth 4-5 plans ({int(deep.sum())}): nodes bfs {r[deep, 1].mean():.0f} vs best_first "
              f"{r[deep, 2].mean():.0f} per goal (x{r[deep, 1].sum() / max(r[deep, 2].sum(), 1):.1f}), "
              f"time x{r[deep, 5].sum() / r[deep, 6].sum():.1f}")


def bench_toy(repeats: int) -> None:
    model = ToyPredictor()
    lay = model.layout
    advance = Goal(lay, effect=[Term("encoder.translation", target=1.2), Term("encoder.rotation", target=0.0)])
    lift = Goal(lay, effect=[Term("crane.tension", min=4.0)])
    cases = [("advance, clear", advance, toy_entity(8.0)), ("advance, box 0.9 m", advance, toy_entity(0.9)),
             ("advance, box under magnet", advance, toy_entity(0.5)), ("lift, box 1.3 m", lift, toy_entity(1.3)),
             ("lift, box 2.0 m", lift, toy_entity(2.0)),
             ("lift id, box 1.7 m", Goal(lay, effect_id=EffectId("lift", 1)), toy_entity(1.7)),
             ("drop, then advance", Goal(lay, effect=[Term("crane.tension", max=-4.0),
                                                       Term("encoder.translation", target=0.8)]),
              toy_entity(8.0, tension=9.8)),
             ("lift, nothing to lift", lift, toy_entity(8.0))]
    print(f"[toy robot] thesis-like goals, best of {repeats}")
    tot = np.zeros(4)
    for label, goal, start in cases:
        a, t_a = timed(lambda: BreadthFirstSearch().plan(model, start, goal), repeats)
        b, t_b = timed(lambda: BestFirstSearch().plan(model, start, goal), repeats)
        assert (a.found, a.actions) == (b.found, b.actions), label
        tot += [a.nodes_expanded, b.nodes_expanded, t_a, t_b]
        plan = " > ".join(a.actions) if a.found else "no plan"
        print(f"  {label:26s} nodes bfs {a.nodes_expanded:4d}  best_first {b.nodes_expanded:4d}  "
              f"(x{a.nodes_expanded / max(b.nodes_expanded, 1):5.1f})  {plan}")
    print(f"  total: nodes x{tot[0] / tot[1]:.1f} fewer, time x{tot[2] / tot[3]:.1f} faster with best_first")


def learned_model(settings: int, out_dir: Path):
    """Collect ``settings`` kinematic-world settings and learn a model, in-process."""
    from hydra import compose, initialize_config_module
    from omegaconf import OmegaConf

    from affexp.learning.fit import fit_affordance_model
    from affexp.recording import Recorder
    from affexp.stages.collect import collect
    from affexp.tracking import Tracker

    with initialize_config_module("affexp.conf", version_base=None):
        cfg = compose("config", overrides=["debug=kinematic", f"collect.settings={settings}", "collect.workers=1"])
    c = OmegaConf.to_container(cfg, resolve=False)
    ds = collect(c["collect"], c["simulator"], c["features"], 1, out_dir, tracker=Tracker.disabled(),
                 recorder=Recorder.disabled(), progress=False)
    model = fit_affordance_model(np.asarray(ds.entities), np.asarray(ds.effects), np.asarray(ds.actions), ds.layout,
                                 clusterer=c["clusterer"], classifier=c["classifier"], settings=c["learn"], seed=1)
    return model, np.asarray(ds.entities), np.asarray(ds.actions)


class WithoutBounds:
    """A model seen without its effect_bounds(): best-first then assumes nothing."""

    def __init__(self, model):
        self.actions, self._model = model.actions, model

    def predict_action(self, action, entities):
        return self._model.predict_action(action, entities)


def bench_learned(settings: int, starts: int) -> None:
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        model, entities, actions = learned_model(settings, Path(tmp))
        print(f"[learned model] {settings} kinematic settings, {model.layout.n_features} features, "
              f"learned in {time.perf_counter() - t:.0f} s; {starts} start entities per goal")
    rows = np.flatnonzero(actions == "move-forward")[:starts]
    for name in ("advance", "approach", "lift", "stack"):
        goal = Goal.from_config(yaml.safe_load((CONF / f"{name}.yaml").read_text()), model.layout)
        tot = np.zeros(6)
        for r in rows:
            e = entities[r].astype(np.float64)
            a, t_a = timed(lambda: BreadthFirstSearch().plan(model, e, goal), 1)
            b, t_b = timed(lambda: BestFirstSearch().plan(model, e, goal), 1)
            c = BestFirstSearch().plan(WithoutBounds(model), e, goal)
            assert (a.found, a.actions) == (b.found, b.actions) == (c.found, c.actions), name
            tot += [a.found, a.nodes_expanded, b.nodes_expanded, c.nodes_expanded, t_a, t_b]
        print(f"  {name:9s} found {int(tot[0])}/{len(rows)}  nodes bfs {tot[1]:5.0f}  best_first {tot[2]:5.0f} "
              f"(x{tot[1] / max(tot[2], 1):4.1f}; without bounds {tot[3]:5.0f})  time bfs {tot[4]:6.2f} s  "
              f"best_first {tot[5]:6.2f} s (x{tot[4] / tot[5]:.1f})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--goals", type=int, default=40)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--learned", type=int, default=0, help="settings to collect for a learned model (0: skip)")
    parser.add_argument("--starts", type=int, default=10)
    args = parser.parse_args()
    lay = layout()
    for name, model in [("table model", RandomPredictor(lay, n_classes=6, seed=1, density=0.1)),
                        ("SVM model", SVMPredictor(lay))]:
        bench_per_node(model, name, args.repeats)
        bench_informed(model, name, args.goals, args.repeats)
        print()
    bench_toy(args.repeats)
    if args.learned:
        print()
        bench_learned(args.learned, args.starts)


if __name__ == "__main__":
    main()
