"""What a learned macro buys the planner: nodes expanded and planning time, with and without.

Run: ``.venv/bin/python tests/benchmarks/bench_macros.py [--full]``.

Part 1 (seconds) is model-free: a predictor with known prototypes over the real feature
layout of the range-grid extractor at the debug scan size (move-forward advances 0.4 m),
the goal "advance k x 0.4 m", planned by every registered strategy with the atomic actions
only and with the macro ``move-forward x 3``. It isolates the search: same goals, one more
action, shallower plans.

Part 2 (``--full``, about two minutes) is the whole ``experiment=macros`` on the kinematic
world: collect 200 settings, learn, run the 81-scene robustness grid (best plan plus two
alternatives per scene), learn macros from the runs and plan every scene again with them;
it prints the stage's comparison metrics (success rates are ground truth).
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from affexp import registry
from affexp.features.layout import FeatureLayout
from affexp.learning.classifiers import ConstantClassifier
from affexp.learning.model import ActionModel
from affexp.planning.goals import Goal
from affexp.sequences.macros import Macro, MacroPredictor
from affexp.types import ACTIONS


def _layout() -> FeatureLayout:
    from affexp.features.range_grid import RangeGridExtractor
    from affexp.simulators.kinematic import KinematicSimulator

    sim = KinematicSimulator(scanner={"rows": 90, "cols": 90})
    from affexp.types import Scene

    sim.reset(Scene(), seed=0)
    ext = RangeGridExtractor().fit([sim.observe()])
    sim.close()
    return ext.layout_


class StepPredictor:
    """move-forward: +0.4 m translation and a scan change; turns: +-0.3 rad; lift/drop: nothing."""

    actions = ACTIONS

    def __init__(self, layout: FeatureLayout):
        self.layout = layout
        self.t = layout.index("encoder.translation")
        self.r = layout.index("encoder.rotation")
        self.scan = layout.indices("scan.mean[20:30,10:20]")

    def predict_action(self, action: str, entities: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        e = np.atleast_2d(entities)
        eff = np.zeros(e.shape)
        if action == "move-forward":
            eff[:, self.t] = 0.4
            eff[:, self.scan] = -0.1
        elif action in ("turn-left", "turn-right"):
            eff[:, self.r] = 0.3 if action == "turn-left" else -0.3
        return np.zeros(len(e), dtype=np.int64), eff


def forward_macro(layout: FeatureLayout, base: StepPredictor, n: int) -> Macro:
    idx = np.sort(np.concatenate([[base.t], base.scan]))
    proto = np.where(idx == base.t, 0.4 * n, -0.1 * n)[None, :]
    model = ActionModel(action="+".join(["move-forward"] * n), relevant_effect=idx,
                        relevant_entity=np.zeros(0, dtype=np.int64), rows=np.array([0]), labels=np.array([0]),
                        prototypes_mean=proto, prototypes_medoid=proto, medoid_rows=np.array([0]),
                        prototype_kind="mean", classifier=ConstantClassifier().fit(np.zeros((1, 0)), np.array([0])),
                        entity_weights=np.zeros(layout.n_features, dtype=np.float32))
    return Macro.from_model(model)


def part1() -> None:
    layout = _layout()
    base = StepPredictor(layout)
    with_macro = MacroPredictor(base, [forward_macro(layout, base, 3)])
    start = np.zeros(layout.n_features)
    print(f"Part 1: {layout.n_features} features, macro = move-forward x 3, goal = advance k x 0.4 m, heading kept")
    print(f"{'planner':<11} {'k':>2} {'depth a/m':>9} {'nodes a':>8} {'nodes m':>8} {'ratio':>6} "
          f"{'ms a':>8} {'ms m':>8} {'ratio':>6}")
    for strategy in registry.available("planner"):
        for k in (3, 4, 5):
            goal = Goal.from_config({"name": "advance", "effect": [
                {"feature": "encoder.translation", "target": 0.4 * k},
                {"feature": "encoder.rotation", "target": 0.0}]}, layout)
            planner = registry.build("planner", {"name": strategy, "max_depth": 5})
            rows = []
            for model in (base, with_macro):
                best = np.inf
                for _ in range(3):
                    t0 = time.perf_counter()
                    plan = planner.plan(model, start, goal)
                    best = min(best, time.perf_counter() - t0)
                rows.append((plan, best))
            (pa, ta), (pm, tm) = rows
            print(f"{strategy:<11} {k:>2} {len(pa.steps):>4}/{len(pm.steps):<4} {pa.nodes_expanded:>8} "
                  f"{pm.nodes_expanded:>8} {pm.nodes_expanded / max(pa.nodes_expanded, 1):>6.2f} "
                  f"{1e3 * ta:>8.1f} {1e3 * tm:>8.1f} {tm / ta:>6.2f}")


def part2() -> None:
    from hydra import compose, initialize_config_module

    from affexp.recording import Recorder
    from affexp.sequences.stage import run_sequences
    from affexp.stages.collect import collect
    from affexp.stages.learn import learn
    from affexp.tracking import Tracker

    overrides = ["experiment=macros", "debug=kinematic", "collect.settings=200", "collect.workers=2",
                 "collect.chunk_size=25", "clusterer.n_clusters=10", "planner.max_depth=4"]
    with initialize_config_module("affexp.conf", version_base="1.3"):
        cfg = compose("config", overrides=overrides)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        off = Tracker.disabled()
        t0 = time.perf_counter()
        ds = collect(cfg.collect, cfg.simulator, cfg.features, cfg.seed, root / "collect", tracker=off,
                     recorder=Recorder.disabled(), progress=False)
        model = learn(ds, cfg.learn, cfg.clusterer, cfg.classifier, cfg.seed, root / "learn", tracker=off,
                      effect_predictor_cfg=cfg.effect_predictor)
        t1 = time.perf_counter()
        out = run_sequences(cfg, model, root / "out")
        t2 = time.perf_counter()
    print(f"\nPart 2: {' '.join(overrides)}")
    print(f"collect + learn {t1 - t0:.1f} s, sequences stage {t2 - t1:.1f} s")
    for k, v in out.items():
        if k.startswith("sequences/") or k == "macros":
            print(f"  {k:<45} {v:.4g}" if isinstance(v, float) else f"  {k:<45} {v}")


if __name__ == "__main__":
    part1()
    if "--full" in sys.argv:
        part2()
