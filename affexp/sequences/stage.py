"""The ``sequences`` stage: affordances of action sequences, end to end (thesis 4.3, 7.6).

For every scenario of ``cfg.execute.scenarios`` (the robustness grid in
``experiment=macros``):

1. **plans** - plan with the learned model for the scenario's goal; besides the best plan,
   up to ``sequences.alternatives - 1`` other plans of the same scene come from a full
   breadth-first tree (bfs ``mode: all``), keeping only *minimal* plans (no other plan is
   left when actions are deleted from them, so "advance, drop, advance" - an idle drop -
   does not pose as another way to advance);
2. **runs** - execute each of these plans from the scene (:func:`~.runs.run_sequence`) and
   judge it on the simulator's ground truth; every run is one *sequence instance*, written
   as a dataset (``<output>/sequences``, the atomic format);
3. **equivalence** - entity, behaviour and affordance classes of the runs (table, counts and
   figure in MLflow under ``sequences/``);
4. **macros** - the frequent sequences learned like atomic actions (``macros.affexp``);
5. **comparison** - plan every scenario again with ``cfg.planner`` with and without the
   macros, execute both best plans and compare nodes expanded, planning time, plan depth,
   plans found and ground-truth success (``sequences/compare/...``).

Plans are executed open loop, as the execute stage does without replanning (there the
monitor only reports, it does not change what is executed), so success rates compare.
"""

from __future__ import annotations

import json
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from affexp import registry
from affexp.errors import ConfigError
from affexp.execution.goal_files import GoalConfigs
from affexp.execution.outcomes import SuccessCriteria
from affexp.execution.scenarios import load_scenarios
from affexp.execution.settings import ExecuteSettings
from affexp.sequences.compare import compare_rows, comparison_figure, comparison_metrics
from affexp.sequences.equivalence import REACHED, Trial
from affexp.sequences.instances import SequenceInstance, write_sequence_dataset
from affexp.sequences.macros import MacroPredictor, MacroSettings, learn_macros
from affexp.sequences.naming import behaviour_name, is_macro
from affexp.sequences.report import log_equivalence
from affexp.sequences.runs import SequenceRun, as_instance, judged, run_sequence
from affexp.simulators.spec import RobotSpec
from affexp.stages.evaluate import scenario_seed
from affexp.files import atomic_write_text
from affexp.stages.plan import plan as plan_stage
from affexp.tracking import Tracker
from affexp.types import Plan


@dataclass(frozen=True)
class SequenceSettings:
    """``cfg.sequences`` (see ``conf/experiment/macros.yaml``)."""

    reached: str = "executed"
    alternatives: int = 3
    alternatives_depth: int | None = None
    macros: MacroSettings = field(default_factory=MacroSettings)

    @classmethod
    def from_config(cls, node: Any) -> "SequenceSettings":
        d = OmegaConf.to_container(node, resolve=True) if isinstance(node, DictConfig) else dict(node or {})
        known = set(cls.__dataclass_fields__)
        extra = sorted(set(d) - known)
        if extra:
            raise ConfigError(f"unknown sequences key(s) {extra}; known: {sorted(known)}")
        s = cls(reached=str(d.get("reached", "executed")), alternatives=d.get("alternatives", 3),
                alternatives_depth=d.get("alternatives_depth"), macros=MacroSettings.from_mapping(d.get("macros")))
        if s.reached not in REACHED:
            raise ConfigError(f"sequences.reached must be one of {list(REACHED)}, got {s.reached!r}")
        if isinstance(s.alternatives, bool) or not isinstance(s.alternatives, int) or s.alternatives < 1:
            raise ConfigError(f"sequences.alternatives must be an integer >= 1, got {s.alternatives!r}")
        depth = s.alternatives_depth
        if depth is not None and (isinstance(depth, bool) or not isinstance(depth, int) or depth < 1):
            raise ConfigError(f"sequences.alternatives_depth must be null or an integer >= 1, got {depth!r}")
        return s


def _is_subsequence(short: tuple[str, ...], long: tuple[str, ...]) -> bool:
    it = iter(long)
    return all(a in it for a in short)


def minimal_plans(plans: Sequence[Sequence[str]]) -> list[tuple[str, ...]]:
    """``plans`` (best first) without repeats and without any plan from which another plan
    of the list is obtained by deleting actions: "forward, forward, drop, forward" is no
    other way to advance when "forward, forward, forward" is a plan too (the drop is idle)."""
    unique = list(dict.fromkeys(tuple(p) for p in plans))
    return [p for p in unique if not any(len(q) < len(p) and _is_subsequence(q, p) for q in unique)]


def _plain(node: Any) -> dict[str, Any]:
    if isinstance(node, DictConfig):
        return OmegaConf.to_container(node, resolve=True)  # type: ignore[return-value]
    return dict(node)


@dataclass
class _World:
    """The simulator, extractor and goals shared by every run of the stage."""

    sim: Any
    extractor: Any
    robot: RobotSpec
    goals: GoalConfigs
    criteria: dict[str, SuccessCriteria | None]
    seeds: list[int]
    runs: dict[tuple[int, tuple[str, ...]], SequenceRun] = field(default_factory=dict)

    def run(self, index: int, scene: Any, actions: Sequence[str]) -> SequenceRun:
        """``actions`` run from scenario ``index``'s scene with its seed (each distinct run is
        made once: the simulator is deterministic, so a second run would repeat the first)."""
        key = (index, tuple(actions))
        if key not in self.runs:
            self.runs[key] = run_sequence(self.sim, self.extractor, scene, self.seeds[index], actions)
        return self.runs[key]


def _alternatives(model: Any, entity: np.ndarray, goal_cfg: Mapping[str, Any], best: Plan,
                  planner_cfg: Mapping[str, Any], settings: SequenceSettings) -> list[tuple[str, ...]]:
    plans = [tuple(best.actions)] if best.found else []
    if settings.alternatives > 1:
        depth = settings.alternatives_depth or int(planner_cfg.get("max_depth", 5))
        full = plan_stage(model, entity, goal_cfg, {"name": "bfs", "mode": "all", "max_depth": depth})
        plans += [tuple(p["actions"]) for p in full.stats.get("plans", [])]
    return minimal_plans(plans)[: settings.alternatives]


def run_sequences(cfg: Any, model: Any, output_dir: str | Path, *, tracker: Tracker | None = None) -> dict[str, Any]:
    """The stage described in the module docstring; returns its metrics and file paths."""
    tracker = tracker or Tracker.disabled()
    settings = SequenceSettings.from_config(cfg.get("sequences"))
    execute = ExecuteSettings.from_config(cfg.get("execute"))
    scenarios = load_scenarios(execute.scenarios, execute.generators)
    planner_cfg = _plain(cfg.planner)
    goals = GoalConfigs(cfg.get("goal"))
    names = [goals.name_of(s.goal) for s in scenarios]
    criteria = {n: SuccessCriteria.from_config(goals.get(s.goal).get("success"), n) for n, s in zip(names, scenarios)}
    base_seed = int(cfg.get("seed", 0))
    world = _World(registry.build("simulator", cfg.simulator), registry.build("features", cfg.features),
                   RobotSpec.from_config(_plain(cfg.simulator.get("robot") or {}) or None), goals, criteria,
                   seeds=[scenario_seed(base_seed, i) for i in range(len(scenarios))])
    output_dir = Path(output_dir)
    try:
        trials, instances, entities = [], [], []
        for i, (scenario, goal) in enumerate(zip(scenarios, names)):
            seed = world.seeds[i]
            entity = world.run(i, scenario.scene, ()).entity
            entities.append(entity)
            goal_cfg = goals.get(scenario.goal)
            best = plan_stage(model, entity, goal_cfg, planner_cfg)
            for rank, actions in enumerate(_alternatives(model, entity, goal_cfg, best, planner_cfg, settings)):
                run = world.run(i, scenario.scene, actions)
                ok = judged(run, criteria[goal], world.robot)
                reached = ok if settings.reached == "executed" and ok is not None else True
                trials.append(Trial(scenario.name, goal, behaviour_name(actions), bool(reached)))
                instances.append(as_instance(run, scenario=scenario.name, goal=goal, scene=scenario.scene, seed=seed,
                                             success=ok, info={"source": "plan", "rank": rank}))
        out = _learn_and_compare(cfg, model, settings, scenarios, names, entities, trials, instances, world,
                                 planner_cfg, output_dir, tracker)
    finally:
        world.sim.close()
    return out


def _learn_and_compare(cfg: Any, model: Any, settings: SequenceSettings, scenarios: list[Any], names: list[str],
                       entities: list[np.ndarray], trials: list[Trial], instances: list[SequenceInstance],
                       world: _World, planner_cfg: Mapping[str, Any], output_dir: Path,
                       tracker: Tracker) -> dict[str, Any]:
    out: dict[str, Any] = {}
    figures = output_dir / "figures"
    planned = {t.scene for t in trials}
    unplanned = {s.name: g for s, g in zip(scenarios, names) if s.name not in planned}
    report = log_equivalence(tracker, trials, {s.name: s.scene for s in scenarios}, figure_dir=figures,
                             unplanned=unplanned)
    out.update({f"sequences/{k}": v for k, v in report["metrics"].items()})
    if not instances:
        return out
    dataset = write_sequence_dataset(output_dir / "sequences", instances, model.layout,
                                     extra={"seed": int(cfg.get("seed", 0)), "model": str(getattr(model, "hash", ""))})
    out["sequences_dir"] = str(dataset.root)
    macros = learn_macros(dataset.entities, dataset.effects, dataset.actions, model.layout,
                          clusterer=_plain(cfg.clusterer), classifier=_plain(cfg.classifier), learn=_plain(cfg.learn),
                          macro_settings=settings.macros, seed=int(cfg.get("seed", 0)))
    tracker.log_metrics(macros.metrics(), prefix="sequences/macros/")
    out["macros"] = list(macros.names)
    if not len(macros):
        return out
    path = macros.save(output_dir / "macros.affexp")
    tracker.log_artifact(path, "sequences")
    out["macros_file"] = str(path)
    rows = _compare(model, MacroPredictor(model, macros), scenarios, names, entities, world, planner_cfg)
    metrics = comparison_metrics(rows)
    tracker.log_metrics(metrics, prefix="sequences/compare/")
    tracker.log_table(compare_rows(rows), "sequences/compare.json")
    atomic_write_text(output_dir / "sequences_compare.json", json.dumps(rows, indent=1))
    fig = comparison_figure(rows)
    fig.savefig(figures / "sequences_compare.png", dpi=120)
    tracker.log_figure(fig, "sequences/compare.png")
    out.update({f"sequences/compare/{k}": v for k, v in metrics.items()})
    out["comparison"] = rows
    return out


def _compare(model: Any, with_macros: MacroPredictor, scenarios: list[Any], names: list[str],
             entities: list[np.ndarray], world: _World, planner_cfg: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Per scenario and variant (``atomic``, ``macros``): the plan's figures and its verdict."""
    rows = []
    for i, (scenario, goal) in enumerate(zip(scenarios, names)):
        goal_cfg = world.goals.get(scenario.goal)
        for variant, predictor in (("atomic", model), ("macros", with_macros)):
            t0 = time.perf_counter()
            plan = plan_stage(predictor, entities[i], goal_cfg, planner_cfg)
            seconds = time.perf_counter() - t0
            actions = with_macros.expand(plan.actions) if plan.found else []
            ok = None
            if plan.found:
                ok = judged(world.run(i, scenario.scene, actions), world.criteria[goal], world.robot)
            rows.append({"scenario": scenario.name, "goal": goal, "variant": variant, "found": bool(plan.found),
                         "plan": list(plan.actions), "depth": len(plan.steps), "actions": len(actions),
                         "nodes_expanded": int(plan.nodes_expanded), "plan_seconds": float(seconds),
                         "uses_macro": any(is_macro(a) for a in plan.actions), "success": ok})
    return rows
