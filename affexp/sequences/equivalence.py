"""Entity, behaviour and affordance equivalence of planned action sequences (thesis 4.2, 7.6).

Two (scene, action sequence) pairs planned for the same goal are *effect-equivalent* when
both reach the goal. Among effect-equivalent pairs the thesis names three relations:

* **entity equivalence** - different scenes, the same sequence (figure 7.2, cases a and c of
  "advance": two ``move-forward`` with a sphere ahead and with a clear front);
* **behaviour equivalence** - the same scene, different sequences (figure 7.2 b: lift then
  move, or turn, move, turn back);
* **affordance equivalence** - different scenes *and* different sequences (the three
  "approach" plans of figure 7.2).

The classes reported here are the groups those relations make: an entity class is one
(goal, sequence) with the scenes it reached the goal from (at least two), a behaviour class
is one (goal, scene) with the sequences that reached the goal there (at least two), and the
affordance class of a goal is every (scene, sequence) pair that reached it, reported when two
of its pairs differ in both scene and sequence. A pair that did not reach the goal belongs to
no class. Repeated trials of one (goal, scene, sequence) count once.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from itertools import combinations
from typing import Any

from affexp.errors import ConfigError
from affexp.sequences.naming import behaviour_name
from affexp.types import Scene

#: The three relations, in the order tables and figures list them.
KINDS: tuple[str, ...] = ("entity", "behaviour", "affordance")


@dataclass(frozen=True)
class Trial:
    """One planned (and perhaps executed) sequence: did it reach ``goal`` from ``scene``?"""

    scene: str
    goal: str
    behaviour: str
    reached: bool


@dataclass(frozen=True)
class EquivalenceClass:
    """One class of ``kind`` for ``goal``; ``key`` is the shared sequence (entity class), the
    shared scene (behaviour class) or the goal (affordance class). ``members`` are sorted
    (scene, sequence) pairs; ``label`` is a short id such as ``E1`` used in figures."""

    kind: str
    goal: str
    key: str
    members: tuple[tuple[str, str], ...]
    label: str

    @property
    def scenes(self) -> tuple[str, ...]:
        return tuple(sorted({s for s, _ in self.members}))

    @property
    def behaviours(self) -> tuple[str, ...]:
        return tuple(sorted({b for _, b in self.members}))


def relation(a: Trial, b: Trial) -> str | None:
    """Which equivalence holds between two trials: one of :data:`KINDS`, or None when they
    are for different goals, either missed its goal, or they are the same (scene, sequence)."""
    if a.goal != b.goal or not (a.reached and b.reached):
        return None
    same_scene, same_behaviour = a.scene == b.scene, a.behaviour == b.behaviour
    if same_scene and same_behaviour:
        return None
    if same_behaviour:
        return "entity"
    if same_scene:
        return "behaviour"
    return "affordance"


def _reached_pairs(trials: Iterable[Trial]) -> dict[str, list[tuple[str, str]]]:
    """goal -> sorted distinct (scene, behaviour) pairs that reached it."""
    by_goal: dict[str, set[tuple[str, str]]] = {}
    for t in trials:
        if t.reached:
            by_goal.setdefault(t.goal, set()).add((t.scene, t.behaviour))
    return {g: sorted(p) for g, p in sorted(by_goal.items())}


def equivalence_classes(trials: Iterable[Trial]) -> list[EquivalenceClass]:
    """Every entity, behaviour and affordance class of ``trials`` (see the module docstring),
    ordered by kind, goal and key; labels count within a kind from 1 (``E1``, ``B1``, ``A1``)."""
    pairs_of = _reached_pairs(trials)
    found: dict[str, list[tuple[str, str, tuple[tuple[str, str], ...]]]] = {k: [] for k in KINDS}
    for goal, pairs in pairs_of.items():
        by_behaviour: dict[str, list[tuple[str, str]]] = {}
        by_scene: dict[str, list[tuple[str, str]]] = {}
        for p in pairs:
            by_behaviour.setdefault(p[1], []).append(p)
            by_scene.setdefault(p[0], []).append(p)
        for b, members in sorted(by_behaviour.items()):
            if len(members) >= 2:
                found["entity"].append((goal, b, tuple(members)))
        for s, members in sorted(by_scene.items()):
            if len(members) >= 2:
                found["behaviour"].append((goal, s, tuple(members)))
        if any(p[0] != q[0] and p[1] != q[1] for p, q in combinations(pairs, 2)):
            found["affordance"].append((goal, goal, tuple(pairs)))
    out = []
    for kind in KINDS:
        for i, (goal, key, members) in enumerate(found[kind], start=1):
            out.append(EquivalenceClass(kind, goal, key, members, f"{kind[0].upper()}{i}"))
    return out


def pair_counts(trials: Iterable[Trial]) -> dict[str, int]:
    """How many unordered pairs of distinct reaching (scene, sequence) pairs of one goal stand
    in each relation; ``reached`` and ``trials`` count the distinct pairs."""
    trials = list(trials)
    counts = {k: 0 for k in KINDS}
    for goal, pairs in _reached_pairs(trials).items():
        for p, q in combinations(pairs, 2):
            kind = relation(Trial(p[0], goal, p[1], True), Trial(q[0], goal, q[1], True))
            if kind is not None:
                counts[kind] += 1
    distinct = {(t.goal, t.scene, t.behaviour) for t in trials}
    reached = {(t.goal, t.scene, t.behaviour) for t in trials if t.reached}
    return {**counts, "trials": len(distinct), "reached": len(reached)}


REACHED: tuple[str, ...] = ("executed", "planned")


def trials_from_results(rows: Iterable[Mapping[str, Any]], reached: str = "executed") -> list[Trial]:
    """Trials from ``results.jsonl`` rows (``name``, ``goal``, ``plan_found``, ``plan``,
    ``executed_actions``, ``success``); a scene is named by its scenario ``name``.

    ``reached="executed"`` counts a sequence as reaching its goal when its execution
    succeeded on the simulator's ground truth, and takes the *executed* actions as the
    sequence (they differ from the plan after a replan); ``"planned"`` counts every found
    plan (the model predicts it reaches the goal - figure 7.2 discusses planned sequences)
    and takes the plan. Rows without a found plan are skipped: they have no sequence.
    """
    if reached not in REACHED:
        raise ConfigError(f"sequences.reached must be one of {list(REACHED)}, got {reached!r}")
    out = []
    for row in rows:
        if not row.get("plan_found") or not row.get("plan"):
            continue
        actions = row["plan"]
        if reached == "executed":
            if not row.get("executed"):
                continue
            actions = row.get("executed_actions") or actions
        ok = bool(row.get("success")) if reached == "executed" else True
        out.append(Trial(scene=str(row["name"]), goal=str(row["goal"]), behaviour=behaviour_name(actions), reached=ok))
    return out


def scenes_from_results(rows: Iterable[Mapping[str, Any]]) -> dict[str, Scene]:
    """Scenario name -> its start scene, for the report's scene map."""
    return {str(r["name"]): Scene.from_dict(r["scene"]) for r in rows if isinstance(r.get("scene"), Mapping)}


def class_rows(classes: Sequence[EquivalenceClass]) -> dict[str, list[Any]]:
    """The classes as table columns (one row per class) for ``Tracker.log_table``."""
    return {
        "label": [c.label for c in classes],
        "kind": [c.kind for c in classes],
        "goal": [c.goal for c in classes],
        "key": [c.key for c in classes],
        "n_scenes": [len(c.scenes) for c in classes],
        "n_behaviours": [len(c.behaviours) for c in classes],
        "members": ["; ".join(f"{s} : {b}" for s, b in c.members) for c in classes],
    }


def trial_rows(trials: Sequence[Trial], classes: Sequence[EquivalenceClass]) -> dict[str, list[Any]]:
    """One row per distinct trial with the labels of the classes it belongs to."""
    member_of: dict[tuple[str, str, str], dict[str, list[str]]] = {}
    for c in classes:
        for s, b in c.members:
            member_of.setdefault((c.goal, s, b), {k: [] for k in KINDS})[c.kind].append(c.label)
    seen: dict[tuple[str, str, str], bool] = {}
    for t in trials:
        key = (t.goal, t.scene, t.behaviour)
        seen[key] = seen.get(key, False) or t.reached
    keys = sorted(seen)
    labels = [member_of.get(k, {kind: [] for kind in KINDS}) for k in keys]
    return {
        "goal": [k[0] for k in keys],
        "scene": [k[1] for k in keys],
        "behaviour": [k[2] for k in keys],
        "reached": [seen[k] for k in keys],
        **{f"{kind}_class": [",".join(lab[kind]) for lab in labels] for kind in KINDS},
    }
