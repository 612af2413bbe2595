"""Conformance check for search strategies, and two small hand-built models to plan with.

:class:`ToyPredictor` is a five-feature world small enough to solve by hand: the robot
sees one distance ahead (``scan.mean[0,0]``), a box at 0.5 m or closer blocks
``move-forward`` and can be lifted, turning looks away from it. :class:`RandomPredictor`
has random sparse effect prototypes selected by thresholds on one feature per action, for
comparing strategies on many random goals. Both offer ``effect_bounds()``; the toy also
says which features each action reads and writes (``reads``/``writes``), so searches on it
use compact states. :func:`goal_reaching_sequences` enumerates every action sequence one
entity at a time: the reference a search strategy's plans are compared with.
"""

from __future__ import annotations

import itertools
import math
import re
import tracemalloc
from collections.abc import Iterator
from typing import Any

import numpy as np

from affexp.features.layout import Block, FeatureLayout
from affexp.planning.goals import EffectId, Goal, Term
from affexp.recording import Recorder
from affexp.types import ACTIONS, Plan


def _bounds(prototypes: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Elementwise min and max over every prototype of every action."""
    rows = np.concatenate(list(prototypes.values()))
    return rows.min(axis=0), rows.max(axis=0)


def toy_layout() -> FeatureLayout:
    return FeatureLayout([
        Block("scan.mean", "scanner", (1, 2), 8.0),
        Block("encoder.translation", "encoders", (), 1.6),
        Block("encoder.rotation", "encoders", (), math.pi / 4),
        Block("crane.tension", "crane", (), 20.0),
    ])


class ToyPredictor:
    """Features: ``scan.mean[0,0]`` distance ahead, ``scan.mean[0,1]`` (never changes),
    translation, rotation, tension. Effect classes (id: effect):

    * move-forward - 0: ahead -0.4, translation +0.4; 1 (ahead <= 0.5, blocked): translation +0.02
    * turn-left / turn-right - 0: ahead +2, rotation +/- pi/4
    * lift - 0: nothing; 1 (ahead <= 0.5 and tension < 1): ahead +1, tension +9.8
    * drop - 0: nothing; 1 (tension > 5): ahead -1, tension -9.8
    """

    def __init__(self) -> None:
        self.layout = toy_layout()
        self.actions = ACTIONS
        q = math.pi / 4
        self.prototypes = {
            "move-forward": np.array([[-0.4, 0, 0.4, 0, 0], [0, 0, 0.02, 0, 0]], dtype=np.float64),
            "turn-left": np.array([[2.0, 0, 0, q, 0]]),
            "turn-right": np.array([[2.0, 0, 0, -q, 0]]),
            "lift": np.array([[0, 0, 0, 0, 0], [1.0, 0, 0, 0, 9.8]]),
            "drop": np.array([[0, 0, 0, 0, 0], [-1.0, 0, 0, 0, -9.8]]),
        }

    def predict_action(self, action: str, entities: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        entities = np.asarray(entities, dtype=np.float64)
        ahead, tension = entities[:, 0], entities[:, 4]
        if action == "move-forward":
            ids = ahead <= 0.5
        elif action == "lift":
            ids = (ahead <= 0.5) & (tension < 1)
        elif action == "drop":
            ids = tension > 5
        else:
            ids = np.zeros(len(entities), dtype=bool)
        ids = ids.astype(np.int64)
        return ids, self.prototypes[action][ids]

    def effect_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return _bounds(self.prototypes)

    def reads(self, action: str) -> np.ndarray:
        """The features ``predict_action`` looks at: ahead (0) and tension (4)."""
        return {"move-forward": np.array([0]), "lift": np.array([0, 4]), "drop": np.array([4])}.get(
            action, np.zeros(0, dtype=np.int64))

    def writes(self, action: str) -> np.ndarray:
        return np.flatnonzero(np.any(self.prototypes[action] != 0, axis=0))


def goal_reaching_sequences(model: Any, entity: np.ndarray, goal: Goal, max_depth: int, min_depth: int = 1
                            ) -> Iterator[tuple[int, float, tuple[int, ...], list[int]]]:
    """Every action sequence of ``min_depth..max_depth`` actions whose predicted outcome
    satisfies ``goal``, shallowest first, predicted one entity at a time with no pruning:
    ``(depth, goal error rounded to 1e-9, action indices into model.actions, effect ids)``."""
    for depth in range(min_depth, max_depth + 1):
        for seq in itertools.product(range(len(model.actions)), repeat=depth):
            e, total, ids = entity.copy(), np.zeros_like(entity), []
            for a in seq:
                i, eff = model.predict_action(model.actions[a], e[None, :])
                e, total = e + eff[0], total + eff[0]
                ids.append(int(i[0]))
            args = (e[None, :], total[None, :], model.actions[seq[-1]], np.array([ids[-1]]))
            if goal.satisfied(*args)[0]:
                yield depth, round(float(goal.error(*args)[0]), 9), seq, ids


def toy_entity(ahead: float = 8.0, tension: float = 0.0) -> np.ndarray:
    """A start entity of :class:`ToyPredictor`: a box ``ahead`` metres away (8 = none)."""
    return np.array([ahead, 3.0, 0.0, 0.0, tension])


class RandomPredictor:
    """``n_classes`` random sparse prototypes per action; the class is chosen by
    thresholds on one random "sensor" feature per action (exact, batch-independent)."""

    def __init__(self, layout: FeatureLayout, n_classes: int = 3, seed: int = 0, density: float = 0.3):
        rng = np.random.default_rng(seed)
        self.layout = layout
        self.actions = ACTIONS
        f = layout.n_features
        self.prototypes, self._sensor, self._cuts = {}, {}, {}
        for action in self.actions:
            mask = rng.random((n_classes, f)) < density
            values = rng.uniform(-0.3, 0.3, (n_classes, f)) * layout.max_change
            self.prototypes[action] = np.where(mask, values, 0.0)
            self._sensor[action] = int(rng.integers(f))
            scale = layout.max_change[self._sensor[action]]
            self._cuts[action] = np.sort(rng.uniform(-0.5, 0.5, n_classes - 1)) * scale

    def predict_action(self, action: str, entities: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        entities = np.asarray(entities, dtype=np.float64)
        ids = np.searchsorted(self._cuts[action], entities[:, self._sensor[action]]).astype(np.int64)
        return ids, self.prototypes[action][ids]

    def effect_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return _bounds(self.prototypes)


# --------------------------------------------------------------------- the check
def _replay_ok(model: Any, goal: Goal, start: np.ndarray, plan: Plan, what: str) -> None:
    e, total = start.astype(np.float64).copy(), np.zeros_like(start, dtype=np.float64)
    for k, step in enumerate(plan.steps):
        ids, eff = model.predict_action(step.action, e[None, :])
        assert int(ids[0]) == step.effect_id, f"{what}: step {k} effect id {step.effect_id} is not the model's {ids[0]}"
        assert np.allclose(eff[0], step.predicted_effect), f"{what}: step {k} predicted_effect is not the model's"
        e, total = e + eff[0], total + eff[0]
        assert np.allclose(e, step.predicted_entity), f"{what}: step {k} predicted_entity != entity + effect"
    assert plan.total_effect is not None and np.allclose(plan.total_effect, total), \
        f"{what}: total_effect is not the sum of the steps' effects"
    last = plan.steps[-1] if plan.steps else None
    ok = goal.satisfied(e[None, :], total[None, :], None if last is None else last.action,
                        None if last is None else np.array([last.effect_id]))
    assert bool(ok[0]), f"{what}: the plan {plan.actions} does not satisfy the goal when re-simulated"


def check_search_strategy(strategy: Any) -> None:
    """Raise ``AssertionError`` naming the rule a search strategy breaks.

    On :class:`ToyPredictor`: a found plan re-simulates to the goal (entity, total effect,
    effect id), has at most ``strategy.max_depth`` steps (when the strategy has that
    parameter), comes out identical on a second call, counts its expanded nodes; an
    unreachable goal gives ``found=False`` and no steps; a goal met at the start gives an
    empty found plan; a disabled recorder is accepted.
    """
    model = ToyPredictor()
    layout = model.layout
    max_depth = getattr(strategy, "max_depth", None)
    advance = Goal(layout, name="advance", effect=[Term("encoder.translation", target=1.2),
                                                  Term("encoder.rotation", target=0.0)])
    start = toy_entity(ahead=0.9)           # best plan: forward, lift, forward, forward
    plan = strategy.plan(model, start, advance)
    assert isinstance(plan, Plan), f"plan() must return affexp.types.Plan, got {type(plan).__name__}"
    reachable = max_depth is None or max_depth >= 4
    assert plan.found == reachable, f"advance from a blocked start: found={plan.found}, expected {reachable}"
    if plan.found:
        _replay_ok(model, advance, start, plan, "advance")
        assert plan.nodes_expanded > 0, "a plan with steps must report nodes_expanded > 0"
        assert math.isfinite(plan.goal_distance), "a found plan needs a finite goal_distance"
    assert plan.seconds >= 0 and math.isfinite(plan.seconds), "seconds must be a finite duration"

    again = strategy.plan(model, start.copy(), advance, recorder=Recorder.disabled())
    assert (again.found, again.actions, again.effect_ids, again.goal_distance) == \
        (plan.found, plan.actions, plan.effect_ids, plan.goal_distance), "same model, entity and goal must give the same plan"

    lift = Goal(layout, name="lift", effect_id=EffectId("lift", 1))
    got = strategy.plan(model, start, lift)
    assert got.found == (max_depth is None or max_depth >= 2), "an effect-id goal two steps away: wrong `found`"
    if got.found:
        _replay_ok(model, lift, start, got, "effect-id goal")
        assert got.actions[-1] == "lift" and got.effect_ids[-1] == 1, "an effect-id goal must end with that action and id"

    never = Goal(layout, name="never", entity=[Term("scan.mean[0,1]", target=0.0)])
    got = strategy.plan(model, start, never)
    assert not got.found and got.steps == (), "an unreachable goal must give found=False and no steps"

    if max_depth is not None:
        far = Goal(layout, name="far", effect=[Term("encoder.translation", target=0.4 * (max_depth + 1))])
        got = strategy.plan(model, toy_entity(ahead=8.0), far)
        assert not got.found, f"a goal needing {max_depth + 1} steps was found with max_depth={max_depth}"
        near = Goal(layout, name="near", effect=[Term("encoder.translation", target=0.4 * min(max_depth, 3))])
        got = strategy.plan(model, toy_entity(ahead=8.0), near)
        assert got.found and len(got.steps) <= max_depth, "a plan must have at most max_depth steps"
        _replay_ok(model, near, toy_entity(ahead=8.0), got, "forward goal")

    held = Goal(layout, name="held", entity=[Term("crane.tension", min=5.0)])
    got = strategy.plan(model, toy_entity(ahead=8.0, tension=9.8), held)
    assert got.found and got.steps == (), "a goal met by the start entity must give an empty found plan"

    _check_budget(strategy)


#: The one-line result of a search stopped by its node budget (and what follows it).
BUDGET_MESSAGE = re.compile(r"budget exhausted after (\d+) nodes at depth (\d+)( \(.*\))?")


def _clone(strategy: Any, **params: Any) -> Any:
    """A copy of ``strategy`` with ``params`` changed (those it has), scikit-learn style."""
    get = getattr(strategy, "get_params", None)
    assert callable(get), "a search strategy needs get_params() returning its constructor's keyword arguments"
    current = dict(get())
    assert "max_nodes" in current, "a search strategy needs a node budget parameter max_nodes (see affexp.planning.budget)"
    return type(strategy)(**{**current, **{k: v for k, v in params.items() if k in current}})


def _check_budget(strategy: Any) -> None:
    """``max_nodes`` stops a deep search deterministically with the budget message, and
    ``max_memory_mb`` (when the strategy has it) bounds the memory a search allocates."""
    model = ToyPredictor()
    never = Goal(model.layout, name="never", effect_id=EffectId("lift", 7))   # no such effect class
    deep = _clone(strategy, max_nodes=7, max_depth=10 ** 6)
    runs = [deep.plan(model, toy_entity(ahead=8.0), never) for _ in range(2)]
    for got in runs:
        assert not got.found and 0 < got.nodes_expanded <= 7, \
            f"max_nodes=7 with max_depth=10**6: found={got.found}, nodes_expanded={got.nodes_expanded}"
        assert got.stats.get("status") == "budget_exhausted", \
            f"a search stopped by max_nodes needs stats['status'] == 'budget_exhausted', got {got.stats.get('status')!r}"
        m = BUDGET_MESSAGE.fullmatch(str(got.stats.get("message", "")))
        assert m and int(m.group(1)) == got.nodes_expanded, \
            f"stats['message'] must read 'budget exhausted after N nodes at depth d', got {got.stats.get('message')!r}"
    assert (runs[0].nodes_expanded, runs[0].stats["message"]) == (runs[1].nodes_expanded, runs[1].stats["message"]), \
        "the budget must stop a search at the same node every time"

    if "max_memory_mb" not in strategy.get_params():
        return
    wide = FeatureLayout([Block("scan.mean", "scanner", (30, 30), 8.0), Block("encoder.translation", "encoders", (), 1.6),
                          Block("encoder.rotation", "encoders", (), math.pi / 4), Block("crane.tension", "crane", (), 20.0)])
    random = RandomPredictor(wide, n_classes=3, seed=0)
    limit_mb = 4
    small = _clone(strategy, max_nodes=10 ** 9, max_depth=10 ** 6, max_memory_mb=limit_mb)
    start = np.full(wide.n_features, 2.0)
    tracemalloc.start()
    try:
        got = small.plan(random, start, Goal(wide, name="never", effect_id=EffectId("lift", 99)))
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert got.stats.get("status") == "budget_exhausted" and BUDGET_MESSAGE.fullmatch(str(got.stats.get("message"))), \
        f"max_memory_mb={limit_mb} with max_nodes=10**9 must end the search with the budget message"
    assert peak < 1.5 * limit_mb * 2 ** 20, \
        f"max_memory_mb={limit_mb}: the search allocated {peak / 2 ** 20:.1f} MB at its peak"
