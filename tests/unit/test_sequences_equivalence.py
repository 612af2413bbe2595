"""Entity, behaviour and affordance equivalence on a constructed set (thesis 7.6, figure 7.2)."""

from __future__ import annotations

import pytest

from affexp.errors import ConfigError
from affexp.sequences.equivalence import (
    Trial,
    class_rows,
    equivalence_classes,
    pair_counts,
    relation,
    trial_rows,
    trials_from_results,
)

MF2 = "move-forward+move-forward"
LIFT = "lift+move-forward"
TURN = "turn-left+move-forward+turn-right"

# Figure 7.2's discussion as data: "advance" from a sphere ahead (a), a box ahead (b) and a
# clear front (c); "approach" with three different plans in three scenes.
TRIALS = [
    Trial("a", "advance", MF2, True),
    Trial("c", "advance", MF2, True),
    Trial("b", "advance", LIFT, True),
    Trial("b", "advance", TURN, True),
    Trial("b", "advance", MF2, False),            # planned, but the box blocks it
    Trial("a", "advance", MF2, True),             # a repeat counts once
    Trial("a", "approach", "move-forward", True),
    Trial("b", "approach", "turn-left+move-forward", True),
    Trial("c", "approach", "turn-right+move-forward", True),
]


def _by(kind, classes):
    return [c for c in classes if c.kind == kind]


def test_relation_of_two_trials():
    assert relation(TRIALS[0], TRIALS[1]) == "entity"          # other scene, same plan
    assert relation(TRIALS[2], TRIALS[3]) == "behaviour"       # same scene, other plan
    assert relation(TRIALS[0], TRIALS[2]) == "affordance"      # both differ
    assert relation(TRIALS[0], TRIALS[4]) is None              # b's MF2 missed the goal
    assert relation(TRIALS[0], TRIALS[5]) is None              # the same pair
    assert relation(TRIALS[0], TRIALS[6]) is None              # different goals


def test_classes_of_the_constructed_set():
    classes = equivalence_classes(TRIALS)
    entity = _by("entity", classes)
    assert [(c.goal, c.key, c.scenes) for c in entity] == [("advance", MF2, ("a", "c"))]
    behaviour = _by("behaviour", classes)
    assert [(c.goal, c.key, c.behaviours) for c in behaviour] == [("advance", "b", tuple(sorted([LIFT, TURN])))]
    affordance = _by("affordance", classes)
    assert [c.goal for c in affordance] == ["advance", "approach"]
    assert affordance[0].members == (("a", MF2), ("b", LIFT), ("b", TURN), ("c", MF2))
    assert len(affordance[1].members) == 3
    assert [c.label for c in classes] == ["E1", "B1", "A1", "A2"]


def test_pair_counts():
    # advance: 4 reaching pairs -> 6 pairs: (a,c) entity, (bL,bT) behaviour, 4 affordance.
    # approach: 3 pairs, all differ in scene and plan -> 3 affordance.
    assert pair_counts(TRIALS) == {"entity": 1, "behaviour": 1, "affordance": 7, "trials": 8, "reached": 7}


def test_no_affordance_class_without_a_pair_differing_in_both():
    trials = [Trial("a", "g", "x", True), Trial("b", "g", "x", True), Trial("a", "g", "y", True)]
    kinds = [c.kind for c in equivalence_classes(trials)]
    assert kinds == ["entity", "behaviour", "affordance"]  # (b, x) and (a, y) differ in both
    assert [c.kind for c in equivalence_classes(trials[:2])] == ["entity"]
    assert equivalence_classes([Trial("a", "g", "x", False), Trial("b", "g", "x", False)]) == []


def test_tables_list_every_class_and_trial():
    classes = equivalence_classes(TRIALS)
    rows = class_rows(classes)
    assert rows["label"] == ["E1", "B1", "A1", "A2"]
    assert rows["n_scenes"] == [2, 1, 3, 3]
    per_trial = trial_rows(TRIALS, classes)
    assert len(per_trial["scene"]) == 8
    i = per_trial["scene"].index("b") + [b for s, b in zip(per_trial["scene"], per_trial["behaviour"])
                                          if s == "b"].index(LIFT)
    labels = (per_trial["entity_class"][i], per_trial["behaviour_class"][i], per_trial["affordance_class"][i])
    assert labels == ("", "B1", "A1")


def test_trials_from_results_rows():
    rows = [
        {"name": "a", "goal": "advance", "plan_found": True, "plan": ["move-forward", "move-forward"],
         "executed": True, "executed_actions": ["move-forward", "move-forward"], "success": True},
        {"name": "b", "goal": "advance", "plan_found": True, "plan": ["lift", "move-forward"],
         "executed": True, "executed_actions": ["lift", "turn-left"], "success": False},
        {"name": "c", "goal": "advance", "plan_found": False, "plan": [], "executed": False, "success": None},
        {"name": "d", "goal": "advance", "plan_found": True, "plan": ["drop"], "executed": False, "success": None},
    ]
    executed = trials_from_results(rows)
    assert executed == [Trial("a", "advance", MF2, True), Trial("b", "advance", "lift+turn-left", False)]
    planned = trials_from_results(rows, reached="planned")
    assert [(t.scene, t.behaviour, t.reached) for t in planned] == [
        ("a", MF2, True), ("b", LIFT, True), ("d", "drop", True)]
    with pytest.raises(ConfigError, match="sequences.reached"):
        trials_from_results(rows, reached="maybe")


def test_the_report_logs_counts_and_saves_its_figure(tmp_path):
    from affexp.sequences.report import log_equivalence
    from affexp.tracking import Tracker
    from affexp.types import Scene, SceneObject

    box = Scene((SceneObject("box", (0.15, 0.15, 0.15), (0.6, 0.0)),))
    scenes = {"a": Scene(), "b": box, "c": Scene(), "e": box}
    out = log_equivalence(Tracker.disabled(), TRIALS, scenes, figure_dir=tmp_path, unplanned={"e": "advance"})
    assert out["metrics"]["classes/entity"] == 1 and out["metrics"]["pairs/affordance"] == 7
    assert (tmp_path / "sequences_equivalence.png").stat().st_size > 10_000
    empty = log_equivalence(Tracker.disabled(), [], {}, figure_dir=tmp_path / "empty", unplanned={"e": "advance"})
    assert empty["classes"] == [] and empty["metrics"]["trials"] == 0
