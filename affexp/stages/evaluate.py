"""The plan and execute stages: every scenario planned, executed, monitored and judged.

Per scenario: reset the simulator to its scene (seed derived from ``cfg.seed`` and the
scenario's index), perceive, plan with the learned model for the scenario's goal, then -
when executing - run the plan with monitoring (and replanning if ``execute.replan``) and
judge the outcome from the simulator's ground truth with the goal's ``success:``
criteria. Writes ``results.jsonl`` (see ``docs/results_format.md``) into the job's output
directory, logs per-goal summary metrics (``execute/<goal>/...``, or ``plan/...`` when
only planning), per-scenario values as steps (``execute/scenario/success`` at step = the
scenario's index) and the nodes expanded per search depth (steps = depths), the results
table and a figure to MLflow, and the executions to rerun.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from affexp import registry
from affexp.benchmark.summary import benchmark_metrics, is_benchmark
from affexp.errors import ConfigError
from affexp.execution.executor import ExecutionResult, Executor
from affexp.execution.goal_files import GoalConfigs, available_goals
from affexp.execution.looking import look_around, replay_looks
from affexp.execution.outcomes import Outcome, SuccessCriteria, judge
from affexp.execution.recording import ExecutionRecorder
from affexp.execution.replanning import LookGoal, ProgressGoal, make_replanner
from affexp.execution.report import (format_results_table, grid_figure, is_grid, results_table,
                                     scenarios_figure, step_metrics, summary_metrics)
from affexp.execution.results import build_result, write_results
from affexp.execution.scenarios import Scenario, load_scenarios
from affexp.execution.settings import ExecuteSettings, selected
from affexp.planning.goals import Goal
from affexp.progress import Progress
from affexp.recording import Recorder
from affexp.simulators.spec import RobotSpec, ScannerSpec
from affexp.tracking import Tracker
from affexp.types import GroundTruth

__all__ = ["evaluate", "format_results_table", "scenario_seed"]

RESULTS_FILE = "results.jsonl"


def scenario_seed(seed: int, index: int) -> int:
    """The simulator seed of scenario ``index``: independent streams per scenario, reproducible,
    below 2**31 (physics engines often take a signed 32-bit seed)."""
    return int(np.random.SeedSequence([int(seed), int(index)]).generate_state(1, np.uint32)[0]) & 0x7FFFFFFF


def _node(cfg: Any, key: str) -> Any:
    value = cfg.get(key) if cfg is not None else None
    if value is None:
        raise ConfigError(f"the config has no {key!r} node; select one (e.g. {key}=...) or check conf/config.yaml")
    return value


def _plain(node: Any) -> Any:
    return OmegaConf.to_container(node, resolve=True) if isinstance(node, DictConfig) else node


def _context(cfg: Any) -> Any:
    from omegaconf.errors import InterpolationResolutionError

    from affexp.execution.scenarios import ScenarioContext

    try:   # a config composed outside a Hydra run (tests, notebooks) cannot resolve ${hydra:...}
        cache = cfg.get("cache_dir") or "runs/cache"
    except InterpolationResolutionError:
        cache = str(Path.cwd() / "runs" / "cache")
    return ScenarioContext(simulator=_plain(cfg.get("simulator")), features=_plain(cfg.get("features")), cache_dir=cache)


class _Goals:
    """Goal configs and success criteria of the scenarios, resolved (and checked) up front."""

    def __init__(self, cfg: Any, scenarios: list[Scenario]):
        self.files = GoalConfigs(cfg.get("goal"))
        self.names = [self.files.name_of(s.goal) for s in scenarios]
        self.configs = {n: self.files.get(s.goal) for n, s in zip(self.names, scenarios)}
        self.criteria = {n: SuccessCriteria.from_config(c.get("success"), n) for n, c in self.configs.items()}


def evaluate(cfg: Any, model: Any, output_dir: str | Path, *, tracker: Tracker | None = None,
             recorder: Recorder | None = None, execute: bool = True) -> dict[str, Any]:
    """Plan (and execute) every scenario of ``cfg.execute.scenarios``; see the module docstring.

    Returns ``{"results": [...], "results_file": str, "<stage>/<goal>/<metric>": float, ...}``.
    """
    tracker = tracker or Tracker.disabled()
    settings = ExecuteSettings.from_config(_node(cfg, "execute"))
    scenarios = load_scenarios(settings.scenarios, settings.generators, _context(cfg))
    # execute.select keeps a scenario's index, so its simulator seed and results are those
    # of a run over the whole set
    chosen = selected([s.name for s in scenarios], settings.select)
    scenarios = [scenarios[i] for i in chosen]
    goals = _Goals(cfg, scenarios)
    settings.check_goal_names([*available_goals(), *goals.names])
    sim_cfg = _node(cfg, "simulator")
    robot = RobotSpec.from_config(_plain(sim_cfg.get("robot")) or None)
    stage = "execute" if execute else "plan"
    progress = Progress(stage, len(scenarios), "scenarios", interval=5.0)
    rec = ExecutionRecorder((recorder or Recorder.disabled()) if settings.record else Recorder.disabled(),
                            model.layout, on_step=progress.note)
    sim = registry.build("simulator", sim_cfg)
    try:
        run = _Run(cfg, model, sim, settings, goals, robot, rec, execute)
        results = []
        with progress:
            for i, s, g in zip(chosen, scenarios, goals.names):
                progress.note(f"scenario {i} {s.name}: planning")
                results.append(run.scenario(i, s, g))
                progress.update(1, f"scenario {i} {s.name}: {_verdict_text(results[-1])}")
    finally:
        sim.set_recorder(None)
        sim.close()

    output_dir = Path(output_dir)
    path = write_results(output_dir / RESULTS_FILE, results)
    metrics = summary_metrics(results)
    if is_benchmark(results):
        scanner = ScannerSpec.geometry_of(_plain(sim_cfg.get("scanner")))
        metrics.update({f"benchmark/{k}": v for k, v in benchmark_metrics(results, scanner).items()})
    _log(tracker, stage, results, metrics, path, output_dir, robot)
    return {"results": results, "results_file": str(path), **{f"{stage}/{k}": v for k, v in metrics.items()}}


class _Run:
    """One evaluation: the simulator, extractor and executor reused over its scenarios."""

    def __init__(self, cfg: Any, model: Any, sim: Any, settings: ExecuteSettings, goals: _Goals,
                 robot: RobotSpec, rec: ExecutionRecorder, execute: bool):
        self.model, self.sim, self.settings, self.goals, self.robot, self.rec = model, sim, settings, goals, robot, rec
        self.execute = execute
        self.may_move = settings.may_move(model.layout)   # a layout without the tension fails here, not mid-run
        self.planner_cfg = _node(cfg, "planner")
        self.base_seed = int(cfg.get("seed", 0))
        self.extractor = registry.build("features", _node(cfg, "features"))
        self.executor = Executor(sim, self.extractor, model, settings.monitor, settings.max_replans, rec,
                                 monitor_slack=settings.monitor_slack)

    def _reset(self, i: int, scenario: Scenario, seed: int, label: str) -> GroundTruth:
        self.sim.set_recorder(self.rec.start_scenario(i, label) if self.rec.enabled else None)
        try:
            return self.sim.reset(scenario.scene, seed=seed)
        except ConfigError as exc:
            raise ConfigError(f"scenario {i} ({scenario.name!r}): {exc}") from None

    def scenario(self, i: int, scenario: Scenario, goal: str) -> dict[str, Any]:
        """Reset, perceive, plan, execute and judge scenario ``i``: its results line."""
        from affexp.stages.plan import plan as plan_stage

        t0 = time.perf_counter()
        seed = scenario_seed(self.base_seed, i)
        start = self._reset(i, scenario, seed, scenario.name)
        obs = self.sim.observe()
        self.extractor.fit([obs])
        if hasattr(self.model, "check_layout"):
            self.model.check_layout(self.extractor.layout_)
        entity = np.asarray(self.extractor.transform([obs])[0])
        t1 = time.perf_counter()
        goal_cfg, criteria = self.goals.configs[goal], self.goals.criteria[goal]
        plan = plan_stage(self.model, entity, goal_cfg, self.planner_cfg,
                          recorder=self.rec.base if self.rec.enabled else None)
        target = Goal.from_config(goal_cfg, self.model.layout)
        # What is run: the plan from where the robot stands, or after looking around for one.
        run_plan, run_entity, run_goal, looked, shown = plan, entity, target, None, plan
        looks = self.settings.looks_for(goal)
        if self.execute and not plan.found and looks:
            search = make_replanner(self.model, goal_cfg, self.planner_cfg, progress=LookGoal)
            looked, perceived = look_around(self.executor, search, entity, looks,
                                            max_actions=self.settings.look_max_actions,
                                            skip_undo=self.settings.look_skip_undo,
                                            may_move=self.may_move)
            if looked.steps:   # none when the first look moves and the crane is loaded
                shown = looked.plan(plan, perceived)
                run_plan, run_entity, run_goal = looked.search, looked.entity, looked.goal(target)
            else:
                looked = None
        t2 = time.perf_counter()
        execution = outcome = None
        baseline: tuple[ExecutionResult, Outcome | None] | None = None
        if self.execute and run_plan.found:
            done = () if looked is None else looked.steps
            execution, outcome = _execute(self.executor, run_plan, run_entity, start, criteria, self.robot, i,
                                          goal=run_goal, done=done)
            if self.settings.replan:
                baseline = (execution, outcome)
                if execution.detections:  # otherwise replanning would change nothing
                    start = self._reset(i, scenario, seed, f"{scenario.name} (replanning)")
                    # after looks, a replan searches as the looks' searches did (LookGoal)
                    replanner = make_replanner(self.model, goal_cfg, self.planner_cfg,
                                               progress=ProgressGoal if looked is None else LookGoal)
                    again = run_entity
                    if looked is not None:   # the same looks again (the simulator is deterministic)
                        again = replay_looks(self.executor, looked)
                        replanner = looked.replanner(replanner)
                    execution, outcome = _execute(self.executor, run_plan, again, start, criteria, self.robot,
                                                  i, replanner=replanner, goal=run_goal, done=done)
            self.rec.log_text(f"scenario {i} {scenario.name}: success {None if outcome is None else outcome.success}")
        t3 = time.perf_counter()
        timings = {"perceive_s": t1 - t0, "plan_s": t2 - t1, "execute_s": t3 - t2, "total_s": t3 - t0,
                   "replan_s": 0.0 if execution is None else sum(execution.replan_seconds)}
        return build_result(i, scenario, goal, seed, shown, start, execution, outcome, timings,
                            without_replan=baseline, max_change=self.model.layout.max_change,
                            looks=None if looked is None else looked.to_dict())


def _verdict_text(result: Mapping[str, Any]) -> str:
    if not result["plan_found"]:
        return "no plan"
    plan = " ".join(result["plan"]) or "(empty plan)"
    return plan if result.get("success") is None else f"{plan}, goal {'reached' if result['success'] else 'missed'}"


def _execute(executor: Executor, plan: Any, entity: np.ndarray, start: GroundTruth,
             criteria: SuccessCriteria | None, robot: RobotSpec, index: int,
             replanner: Any = None, goal: Any = None, done: Any = ()) -> tuple[ExecutionResult, Outcome | None]:
    result = executor.run(plan, entity, start, scenario=index, replanner=replanner, goal=goal, done=done)
    outcome = None if criteria is None else judge(criteria, result.execution, robot)
    return result, outcome


def _log(tracker: Tracker, stage: str, results: list[dict[str, Any]], metrics: Mapping[str, float], path: Path,
         output_dir: Path, robot: RobotSpec) -> None:
    """Metrics, table, figure(s) and the results file to MLflow; the figures also next to the results."""
    tracker.log_metrics(metrics, prefix=f"{stage}/")
    tracker.log_steps(step_metrics(results), prefix=f"{stage}/")
    tracker.log_table(results_table(results), f"{stage}/results_table.json")
    tracker.log_artifact(path, stage)
    figures = {"scenarios": scenarios_figure(results, (robot.length, robot.width), magnet_x=robot.magnet_x)}
    if is_grid(results):
        figures["robustness_grid"] = grid_figure(results, (robot.length, robot.width))
    fig_dir = output_dir / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    for name, fig in figures.items():
        fig.savefig(fig_dir / f"{stage}_{name}.png", dpi=120)
        tracker.log_figure(fig, f"{stage}/{name}.png")
