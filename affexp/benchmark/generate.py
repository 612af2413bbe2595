"""The scene benchmark (``execute.scenarios=benchmark``): seeded scenes per goal, each
positive with a witness plan verified in the simulator, each negative unsolvable by
construction (see :mod:`affexp.benchmark.families`).

Draw ``j`` of a goal uses its own stream ``SeedSequence(seed, spawn_key=(crc32(goal),
kind, j))``, so the set depends only on the parameters, the simulator and the goal files
(not on which other goals are generated, nor in which order). Drawing
and verifying a few hundred scenes takes minutes, so the result is kept as a scenario
file under ``<cache_dir>/benchmark/<hash of all that>/scenarios.yaml`` and every later
job - other pipeline seeds, other methods - plans on the very same scenes.
"""

from __future__ import annotations

import json
import sys
import time
import zlib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from affexp import registry
from affexp.benchmark.families import FAMILIES, Candidate, Draw, Objects
from affexp.benchmark.verify import Verifier
from affexp.errors import ConfigError
from affexp.execution.goal_files import GoalConfigs
from affexp.execution.outcomes import SuccessCriteria
from affexp.execution.scenarios import Scenario, parse_scenarios
from affexp.planning.goals import Goal
from affexp.simulators.spec import RobotSpec
from affexp.types import ACTIONS, Scene
from affexp.stages.cache import _plain, atomic_write_text, is_complete, mark_complete, stage_dir, stage_lock

#: Bump when a family's drawing or the verification changes, so that cached benchmarks are
#: not reused. 2: approach negatives have an empty crane, and every negative is probed.
VERSION = 2
SCENARIO_FILE = "scenarios.yaml"


@dataclass(frozen=True)
class BenchmarkSpec:
    """``execute.generators.benchmark``, checked."""

    seed: int
    goals: tuple[str, ...]
    positives: int
    negatives: int
    max_draws: int
    objects: Objects
    max_distractors: int
    distractor_area: tuple[tuple[float, float], tuple[float, float]]
    path_clearance: float

    @classmethod
    def from_config(cls, d: Mapping[str, Any]) -> "BenchmarkSpec":
        d = dict(_plain(d))
        known = {"seed", "goals", "positives", "negatives", "max_draws", "objects", "max_distractors",
                 "distractor_area", "path_clearance"}
        extra = set(d) - known
        if extra:
            raise ConfigError(f"unknown execute.generators.benchmark key(s) {sorted(extra)}; known: {sorted(known)}")
        missing = known - set(d)
        if missing:
            raise ConfigError(f"execute.generators.benchmark is missing {sorted(missing)}; see conf/execute/default.yaml")
        goals = tuple(str(g) for g in d["goals"])
        unknown = [g for g in goals if g not in FAMILIES]
        if unknown or not goals:
            raise ConfigError(f"execute.generators.benchmark.goals must name some of {sorted(FAMILIES)}, got {list(goals)}")
        ints = {}
        for k in ("seed", "positives", "negatives", "max_draws", "max_distractors"):
            v = d[k]
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise ConfigError(f"execute.generators.benchmark.{k} must be an integer >= 0, got {v!r}")
            ints[k] = v
        if ints["max_draws"] < 1:
            raise ConfigError("execute.generators.benchmark.max_draws must be >= 1")
        area = d["distractor_area"]
        try:
            box = ((float(area["x"][0]), float(area["x"][1])), (float(area["y"][0]), float(area["y"][1])))
        except (TypeError, KeyError, IndexError, ValueError):
            raise ConfigError(f"execute.generators.benchmark.distractor_area must be {{x: [lo, hi], y: [lo, hi]}}, "
                              f"got {area!r}") from None
        return cls(seed=ints["seed"], goals=goals, positives=ints["positives"], negatives=ints["negatives"],
                   max_draws=ints["max_draws"], objects=Objects.from_config(d["objects"]),
                   max_distractors=ints["max_distractors"], distractor_area=box,
                   path_clearance=float(d["path_clearance"]))


def _stream(seed: int, goal: str, kind: int, j: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(zlib.crc32(goal.encode()), kind, j)))


#: Plans every negative is tried with before it is kept: each single action.
PROBES: tuple[tuple[str, ...], ...] = tuple((a,) for a in ACTIONS)


def _scenario(c: Candidate, index: int, witness: tuple[str, ...]) -> dict[str, Any]:
    meta = {"kind": c.kind, "family": c.family, "witness": list(witness), "witness_length": len(witness),
            "distractors": c.distractors}
    return {"name": f"{c.goal}/{c.kind[:3]}-{index:03d}", "goal": c.goal, "expect_plan": c.kind == "positive",
            "scene": c.scene.to_dict(), "meta": {"benchmark": meta}}


def _generate_goal(spec: BenchmarkSpec, goal: str, draw: Draw, verifier: Verifier,
                   log: Any) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    positive, negative = FAMILIES[goal]
    out: list[dict[str, Any]] = []
    stats: dict[str, Any] = {}
    for kind, fn, want in ((0, positive, spec.positives), (1, negative, spec.negatives if negative else 0)):
        if not want:
            continue
        kept = drawn = 0
        reasons: dict[str, int] = {}
        while kept < want:
            if drawn >= spec.max_draws * want:
                raise ConfigError(f"benchmark: only {kept} of {want} {'positive' if kind == 0 else 'negative'} "
                                  f"{goal} scenes verified in {drawn} draws; raise max_draws or check the goal file")
            c = fn(_stream(spec.seed, goal, kind, drawn), draw)  # type: ignore[misc]
            drawn += 1
            verdict = verifier.check_positive(c.scene, (c.witness, *c.alternatives)) if kind == 0 \
                else verifier.check_negative(c.scene, PROBES)
            if not verdict.ok:
                reasons[verdict.reason] = reasons.get(verdict.reason, 0) + 1
                continue
            out.append(_scenario(c, kept, verdict.witness))
            kept += 1
        stats[f"{'positive' if kind == 0 else 'negative'}"] = {"kept": kept, "drawn": drawn, "rejected": reasons}
        print(f"benchmark: {goal} {'positives' if kind == 0 else 'negatives'}: {kept} kept of {drawn} drawn",
              file=log, flush=True)
    return out, stats


def generate_benchmark(params: Mapping[str, Any], simulator_cfg: Any, features_cfg: Any,
                       goals: GoalConfigs | None = None, log: Any = sys.stderr) -> tuple[list[dict[str, Any]], dict]:
    """Draw and verify every scene; returns the scenario dicts and per-goal statistics."""
    spec = BenchmarkSpec.from_config(params)
    goals = goals or GoalConfigs()
    robot = RobotSpec.from_config(_plain((simulator_cfg or {}).get("robot")) or None)
    draw = Draw(robot, spec.objects, spec.max_distractors, spec.distractor_area, spec.path_clearance)
    sim = registry.build("simulator", simulator_cfg)
    sim.reset(Scene(), seed=0)
    extractor = registry.build("features", features_cfg).fit([sim.observe()])  # the scanner's image size
    scenarios: list[dict[str, Any]] = []
    stats: dict[str, Any] = {}
    try:
        for goal in spec.goals:
            cfg = goals.get(goal)
            criteria = SuccessCriteria.from_config(cfg.get("success"), goal)
            if criteria is None:
                raise ConfigError(f"benchmark: goal {goal!r} has no success: criteria to verify witnesses with")
            verifier = Verifier(sim, extractor, Goal.from_config(cfg, extractor.layout_), criteria, robot)
            t0 = time.perf_counter()
            got, stats[goal] = _generate_goal(spec, goal, draw, verifier, log)
            stats[goal]["seconds"] = time.perf_counter() - t0
            scenarios.extend(got)
    finally:
        sim.close()
    return scenarios, stats


def benchmark_key(params: Mapping[str, Any], simulator_cfg: Any, features_cfg: Any, goals: GoalConfigs) -> dict:
    spec = BenchmarkSpec.from_config(params)
    goal_cfgs = {g: goals.get(g) for g in spec.goals}
    return {"version": VERSION, "params": _plain(params), "simulator": _plain(simulator_cfg),
            "features": _plain(features_cfg), "goals": goal_cfgs}


def load_benchmark(params: Mapping[str, Any], simulator_cfg: Any, features_cfg: Any, cache_dir: str | Path,
                   goals: GoalConfigs | None = None) -> list[Scenario]:
    """The benchmark's scenarios, generated once per key and then read from the cache."""
    goals = goals or GoalConfigs()
    d = stage_dir(cache_dir, "benchmark", benchmark_key(params, simulator_cfg, features_cfg, goals))
    path = d / SCENARIO_FILE
    with stage_lock(d):
        if not is_complete(d):
            scenarios, stats = generate_benchmark(params, simulator_cfg, features_cfg, goals)
            atomic_write_text(path, yaml.safe_dump({"scenarios": scenarios}, sort_keys=False))
            atomic_write_text(d / "stats.json", json.dumps(stats, indent=1, sort_keys=True))
            mark_complete(d, {"scenarios": len(scenarios), "file": SCENARIO_FILE})
    return parse_scenarios(yaml.safe_load(path.read_text()), str(path))
