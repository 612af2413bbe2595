"""One setting of the interaction phase (thesis 6.1): perceive, then try every action once.

Every action starts from the very same state: the simulator's snapshot taken after the
first perception, which also holds the noise generator, so each "after" scan is
reproducible on its own. An action whose physics went unstable yields no instance; it is
listed in the setting's ``dropped`` instead.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from affexp.collection.sampler import SamplerConfig, sample_scene, setting_streams
from affexp.data.records import InstanceRecord, SettingRecord, as_features, effect_of, stored_observation
from affexp.errors import ConfigError
from affexp.protocols import FeatureExtractor, Simulator
from affexp.simulators.behaviours import perform
from affexp.types import Observation, Scene


@dataclass
class Timings:
    """Seconds spent per concern, to tell which one bounds the collection's speed."""

    physics: float = 0.0    # reset, save/restore and act
    scan: float = 0.0       # observe
    features: float = 0.0   # feature extraction
    storage: float = 0.0    # hashing and writing chunks

    def add(self, other: "Timings") -> None:
        for k in ("physics", "scan", "features", "storage"):
            setattr(self, k, getattr(self, k) + getattr(other, k))

    def as_dict(self) -> dict[str, float]:
        return {"physics": self.physics, "scan": self.scan, "features": self.features, "storage": self.storage}


@dataclass
class RawSetting:
    """A setting before feature extraction."""

    index: int
    sim_seed: int
    scene: Scene
    resamples: int
    before: Observation
    afters: list[tuple[str, Observation, dict]] = field(default_factory=list)
    dropped: list[dict[str, str]] = field(default_factory=list)


def build_setting(sim: Simulator, sampler: SamplerConfig, seed: int, index: int,
                  timings: Timings) -> tuple[Scene, int, int]:
    """Sample scenes for setting ``index`` until the simulator accepts one (it raises
    :class:`ConfigError` for an overlap); returns ``(scene, sim_seed, resamples)``."""
    rng, sim_seed = setting_streams(seed, index)
    last = ""
    for attempt in range(sampler.max_resample + 1):
        scene = sample_scene(rng, sampler)
        t = time.perf_counter()
        try:
            sim.reset(scene, seed=sim_seed)
        except ConfigError as exc:
            last = str(exc)
            continue
        finally:
            timings.physics += time.perf_counter() - t
        return scene, sim_seed, attempt
    raise ConfigError(f"setting {index}: the simulator rejected {sampler.max_resample + 1} sampled scenes "
                      f"(last: {last}); widen collect.sampler.area, shrink object sizes or raise max_resample")


def tried_actions(sim: Simulator, sampler: object) -> tuple[str, ...]:
    """What every setting tries: the simulator's actions, then the sampler's sequence
    behaviours (``collect.sampler.sequences``; none for samplers without the key)."""
    return tuple(sim.actions) + tuple(getattr(sampler, "sequences", ()))


def interact(sim: Simulator, sampler: SamplerConfig, seed: int, index: int, actions: Sequence[str],
             timings: Timings) -> RawSetting:
    """Run setting ``index``: reset, perceive once, then restore-act-perceive per action."""
    scene, sim_seed, resamples = build_setting(sim, sampler, seed, index, timings)
    t0 = time.perf_counter()
    state = sim.save_state()
    t1 = time.perf_counter()
    before = stored_observation(sim.observe())
    t2 = time.perf_counter()
    timings.physics += t1 - t0
    timings.scan += t2 - t1
    out = RawSetting(index, sim_seed, scene, resamples, before)
    for action in actions:
        t0 = time.perf_counter()
        sim.restore_state(state)
        gt = perform(sim, action)
        t1 = time.perf_counter()
        timings.physics += t1 - t0
        if gt.unstable:
            out.dropped.append({"action": action, "reason": gt.unstable_reason or "unstable"})
            continue
        out.afters.append((action, stored_observation(sim.observe()), gt.to_dict()))
        timings.scan += time.perf_counter() - t1
    return out


def extract(extractor: FeatureExtractor, settings: Sequence[RawSetting], timings: Timings) -> list[SettingRecord]:
    """Features of every observation of ``settings`` in one batch, then entity and effects."""
    t = time.perf_counter()
    observations = [obs for s in settings for obs in [s.before] + [a[1] for a in s.afters]]
    feats = as_features(extractor.transform(observations))
    if feats.ndim != 2 or len(feats) != len(observations):
        raise ConfigError(f"the feature extractor returned shape {feats.shape} for {len(observations)} observations")
    records, row = [], 0
    for s in settings:
        entity = feats[row]
        after = feats[row + 1: row + 1 + len(s.afters)]
        row += 1 + len(s.afters)
        instances = tuple(InstanceRecord(action, effect_of(entity, after[k]), obs, outcome)
                          for k, (action, obs, outcome) in enumerate(s.afters))
        records.append(SettingRecord(index=s.index, sim_seed=s.sim_seed, scene=s.scene, resamples=s.resamples,
                                     before=s.before, entity=np.array(entity), instances=instances,
                                     dropped=tuple(s.dropped)))
    timings.features += time.perf_counter() - t
    return records
