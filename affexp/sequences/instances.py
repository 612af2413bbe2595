"""Relation instances of action sequences (thesis 4.3, 7.6), stored like the atomic ones.

An executed plan is one relation instance of a *behaviour that is a sequence*: its entity is
what the robot perceived when it planned, its behaviour the executed actions (named by
:func:`~affexp.sequences.naming.behaviour_name`, e.g. ``lift+move-forward``), and its effect
the total change ``entity after the last action - entity at planning time`` - the entities
perceived in between and the effects of the single actions are ignored, as in 4.3.

Such instances are written with :func:`affexp.data.dataset.write_dataset`, one setting per
executed plan with one instance whose ``action`` is the behaviour name, so that every reader
of atomic datasets (``Dataset.load``, ``fit_affordance_model``) reads them unchanged. The
executed actions are the ones actually run: after a replan they are the executed prefix of
the first plan followed by the replanned actions, because the observed effect is theirs.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from affexp.data.dataset import Dataset, write_dataset
from affexp.data.records import FEATURE_DTYPE, InstanceRecord, SettingRecord, effect_of, stored_observation
from affexp.errors import ConfigError
from affexp.features.layout import FeatureLayout
from affexp.sequences.naming import behaviour_name
from affexp.types import Observation, Scene

#: Source tag written into a sequence dataset's manifest.
SOURCE = "executed-plans"


@dataclass(frozen=True)
class SequenceInstance:
    """One executed plan as a relation instance.

    ``before``/``after`` are the raw observations at planning time and after the last
    action (None when the executor kept only features; then no instance of the dataset
    may have them). ``info`` is free-form JSON (scenario, goal, success, ...) stored as the
    instance's outcome next to ``final_state``.
    """

    scenario: str
    goal: str
    scene: Scene
    actions: tuple[str, ...]
    entity: np.ndarray
    entity_after: np.ndarray
    before: Observation | None = None
    after: Observation | None = None
    success: bool | None = None
    final_state: Mapping[str, Any] | None = None
    seed: int = 0
    info: Mapping[str, Any] = field(default_factory=dict)

    @property
    def behaviour(self) -> str:
        return behaviour_name(self.actions)

    @property
    def effect(self) -> np.ndarray:
        return effect_of(self.entity, self.entity_after)


def _empty_observation() -> Observation:
    return Observation(ranges=np.zeros((0, 0), FEATURE_DTYPE), elevation=np.zeros(0), azimuth=np.zeros(0),
                       max_range=0.0, translation=0.0, rotation=0.0, tension=0.0)


def setting_records(instances: Sequence[SequenceInstance]) -> list[SettingRecord]:
    """One :class:`SettingRecord` per instance, in the given order."""
    has_raw = {inst.before is not None and inst.after is not None for inst in instances}
    if len(has_raw) > 1:
        raise ConfigError("some sequence instances have raw observations and some do not; "
                          "a dataset stores raw data for all of its instances or for none")
    records = []
    for i, inst in enumerate(instances):
        if not inst.actions:
            raise ConfigError(f"sequence instance {i} ({inst.scenario}) has no executed actions; skip empty plans")
        if inst.before is not None and inst.after is not None:
            before, after = stored_observation(inst.before), stored_observation(inst.after)
        else:
            before = after = _empty_observation()
        outcome = {"scenario": inst.scenario, "goal": inst.goal, "success": inst.success,
                   "n_actions": len(inst.actions), "final_state": dict(inst.final_state or {}), **dict(inst.info)}
        records.append(SettingRecord(
            index=i, sim_seed=int(inst.seed), scene=inst.scene, resamples=0, before=before,
            entity=np.asarray(inst.entity, dtype=FEATURE_DTYPE),
            instances=(InstanceRecord(inst.behaviour, inst.effect, after, outcome),)))
    return records


def write_sequence_dataset(root: str | Path, instances: Sequence[SequenceInstance], layout: FeatureLayout,
                           extra: Mapping[str, Any] | None = None) -> Dataset:
    """Write ``instances`` as a dataset under ``root`` (any previous one there is replaced)
    and open it; ``Dataset.actions`` then holds the behaviour names."""
    if not instances:
        raise ConfigError("no executed plans to store as sequence instances; run the execute stage with "
                          "scenarios whose plans are found")
    for inst in instances:
        for name, v in (("entity", inst.entity), ("entity_after", inst.entity_after)):
            if np.shape(v) != (layout.n_features,):
                raise ConfigError(f"sequence instance {inst.scenario}: {name} has shape {np.shape(v)}, the layout "
                                  f"has {layout.n_features} features")
    return write_dataset(root, setting_records(instances), layout,
                         extra={"source": SOURCE, **dict(extra or {})})


def behaviour_counts(dataset: Dataset) -> dict[str, int]:
    """Instances per behaviour of a (sequence) dataset, most frequent first (ties by name)."""
    names, counts = np.unique(dataset.actions, return_counts=True)
    order = sorted(range(len(names)), key=lambda i: (-int(counts[i]), str(names[i])))
    return {str(names[i]): int(counts[i]) for i in order}
