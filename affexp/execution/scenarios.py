"""Scenarios: a scene to start from and a goal to reach, from files or generators.

A scenario file (YAML or JSON) is either a list of scenarios or a mapping with a
``scenarios:`` list; each scenario is::

    name: advance/box-ahead      # shown in tables and figures; default "scenario-<i>"
    goal: advance                # a goal config name (conf/goal/<name>.yaml); default: cfg.goal
    expect_plan: true            # optional: whether a plan should be found (the thesis' "no plan" cases)
    scene: {objects: [...], crane_load: ...}   # affexp.types.Scene, the simulators' format
    meta: {...}                  # optional free-form values copied to the results (e.g. a grid cell)

``execute.scenarios`` names such a file: a file packaged in :mod:`affexp.scenarios`
(``sample_plans``), a path, or a generator of :data:`GENERATORS` whose parameters are
``execute.generators.<name>``: ``robustness_grid`` (thesis figure 7.4) or ``benchmark``
(:mod:`affexp.benchmark`, scenes with verified witness plans; it needs a
:class:`ScenarioContext` to run the simulator in).
"""

from __future__ import annotations

import re
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from affexp.errors import ConfigError
from affexp.types import Scene, SceneObject

_KEYS = {"name", "goal", "expect_plan", "scene", "meta"}


@dataclass(frozen=True)
class Scenario:
    """One start scene and the goal to plan for (None: the command line's ``cfg.goal``)."""

    name: str
    scene: Scene
    goal: str | None = None
    expect_plan: bool | None = None
    meta: Mapping[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"name": self.name, "goal": self.goal, "scene": self.scene.to_dict()}
        if self.expect_plan is not None:
            d["expect_plan"] = self.expect_plan
        if self.meta:
            d["meta"] = dict(self.meta)
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], index: int = 0, where: str = "scenario") -> "Scenario":
        """One scenario of a file, every field type-checked: a :class:`ConfigError` names
        the file (``where``), the scenario and the field."""
        if not isinstance(d, Mapping):
            raise ConfigError(f"{where}: scenario {index} must be a mapping with a 'scene', got {_shown(d)}")
        name = d.get("name")
        label = f"{where}: scenario {index}" + (f" ({name!r})" if isinstance(name, str) else "")
        extra = set(d) - _KEYS
        if extra:
            raise ConfigError(f"{label} has unknown key(s) {sorted(map(str, extra))}; known: {sorted(_KEYS)}")
        if name is not None and (not isinstance(name, str) or not name.strip()):
            raise ConfigError(f"{label}: name must be a non-empty string, got {_shown(name)}")
        expect = d.get("expect_plan")
        if expect is not None and not isinstance(expect, bool):
            raise ConfigError(f"{label}: expect_plan must be true or false, got {_shown(expect)}")
        goal = d.get("goal")
        if goal is not None:
            check_goal_name(goal, f"{label}: goal")
        meta = d.get("meta")
        if meta is not None and not isinstance(meta, Mapping):
            raise ConfigError(f"{label}: meta must be a mapping of values to copy to the results, got {_shown(meta)}")
        scene = d.get("scene")
        try:
            parsed = Scene.from_dict({} if scene is None else scene)
        except ConfigError as exc:
            raise ConfigError(f"{label}: {exc}") from None
        return cls(name=name or f"scenario-{index}", scene=parsed, goal=goal, expect_plan=expect,
                   meta=dict(meta or {}))


#: What a goal name may be: a config name (``conf/goal/<name>.yaml``), never a path.
_GOAL_NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]{0,99}$")


def check_goal_name(goal: Any, where: str = "goal") -> str:
    """``goal`` if it is a goal config name (letters, digits, ``_ . -``; no ``/``, no ``..``)."""
    if not isinstance(goal, str) or not _GOAL_NAME.match(goal) or ".." in goal:
        raise ConfigError(f"{where} must be a goal config name such as 'advance' (conf/goal/<name>.yaml), "
                          f"not a path, got {_shown(goal)}")
    return goal


def _shown(value: Any, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def parse_scenarios(data: Any, where: str = "scenarios") -> list[Scenario]:
    """Scenarios from the parsed content of a scenario file."""
    if isinstance(data, Mapping):
        if "scenarios" not in data:
            raise ConfigError(f"{where}: a scenario file needs a top-level 'scenarios:' list")
        data = data["scenarios"]
    if not isinstance(data, list) or not data:
        raise ConfigError(f"{where}: expected a non-empty list of scenarios, got {_shown(data)}")
    out = [Scenario.from_dict(d, i, where) for i, d in enumerate(data)]
    dupes = sorted(n for n, k in Counter(s.name for s in out).items() if k > 1)
    if dupes:
        raise ConfigError(f"{where}: scenario names must be unique; repeated: {dupes[:5]}")
    return out


def read_scenario_file(path: str | Path) -> list[Scenario]:
    """Scenarios from a ``.yaml``/``.yml``/``.json`` file (at most
    :data:`affexp.userfiles.MAX_BYTES`, no YAML aliases: see :mod:`affexp.userfiles`)."""
    from affexp.userfiles import read_data_file

    return parse_scenarios(read_data_file(path, "scenario file"), f"scenario file {path}")


def packaged_scenario_files() -> dict[str, Any]:
    """Name -> resource of every scenario file shipped in :mod:`affexp.scenarios`."""
    root = resources.files("affexp.scenarios")
    return {p.name.rsplit(".", 1)[0]: p for p in root.iterdir()
            if p.name.endswith((".yaml", ".yml", ".json"))}


# ------------------------------------------------------------------ generators
def robustness_grid(size: float = 0.15, mass: float = 1.0, spacing: float = 0.10,
                    x: Sequence[float] = (0.40, 1.20), y: Sequence[float] = (-0.40, 0.40),
                    goal: str = "advance") -> list[Scenario]:
    """The thesis' figure 7.4: one cube on every node of a grid in front of the robot.

    ``x`` and ``y`` are the inclusive ranges of the cube's centre (robot frame at the start,
    metres), sampled every ``spacing``. Each scenario's ``meta`` holds its cell
    (``x``, ``y``, ``row``, ``col``) so that the report can draw the grid map.
    """
    if not spacing > 0:
        raise ConfigError(f"robustness_grid.spacing must be positive, got {spacing}")
    if len(x) != 2 or len(y) != 2 or x[1] < x[0] or y[1] < y[0]:
        raise ConfigError(f"robustness_grid.x and .y are [min, max] ranges, got x={list(x)} y={list(y)}")
    xs = _steps(float(x[0]), float(x[1]), float(spacing))
    ys = _steps(float(y[0]), float(y[1]), float(spacing))
    out = []
    for r, cx in enumerate(xs):
        for c, cy in enumerate(ys[::-1]):  # column 0 is the leftmost (+y), as in the range image
            cube = SceneObject("box", (size, size, size), (cx, cy), mass=mass)
            out.append(Scenario(name=f"grid/x{cx:+.2f}/y{cy:+.2f}", scene=Scene((cube,)), goal=goal,
                                meta={"x": cx, "y": cy, "row": r, "col": c}))
    return out


def _steps(lo: float, hi: float, step: float) -> list[float]:
    n = int(np.floor((hi - lo) / step + 1e-9)) + 1
    return [round(lo + i * step, 6) for i in range(n)]


@dataclass(frozen=True)
class ScenarioContext:
    """What generators that build scenes in the simulator need (the benchmark does):
    the job's simulator and feature configs and its stage cache directory."""

    simulator: Any
    features: Any
    cache_dir: str | Path


def _benchmark(params: Mapping[str, Any], context: ScenarioContext | None) -> list[Scenario]:
    if context is None:
        raise ConfigError("execute.scenarios=benchmark needs the job's simulator and cache_dir; run it through "
                          "the execute stage (affexp experiment=benchmark)")
    from affexp.benchmark.generate import load_benchmark

    return load_benchmark(params, context.simulator, context.features, context.cache_dir)


def _grid(params: Mapping[str, Any], context: ScenarioContext | None) -> list[Scenario]:
    try:
        return robustness_grid(**params)
    except TypeError as exc:
        raise ConfigError(f"execute.generators.robustness_grid: {exc}; fix the keys in conf/execute/") from None


#: Scenario generators by name; ``execute.generators.<name>`` holds their parameters.
GENERATORS: dict[str, Callable[[Mapping[str, Any], ScenarioContext | None], list[Scenario]]] = {
    "robustness_grid": _grid, "benchmark": _benchmark}


def load_scenarios(spec: str, generators: Mapping[str, Mapping[str, Any]] | None = None,
                   context: ScenarioContext | None = None) -> list[Scenario]:
    """Resolve ``execute.scenarios``: a generator name, a path, or a packaged file name."""
    spec = str(spec)
    if spec in GENERATORS:
        return GENERATORS[spec](dict((generators or {}).get(spec) or {}), context)
    path = Path(spec).expanduser()
    if path.is_file():
        return read_scenario_file(path)
    packaged = packaged_scenario_files()
    if spec in packaged:
        res = packaged[spec]
        with resources.as_file(res) as p:
            return read_scenario_file(p)
    raise ConfigError(f"execute.scenarios={spec!r} is no scenario file and no generator; use a path, one of "
                      f"the packaged files {sorted(packaged)} or a generator {sorted(GENERATORS)}")
