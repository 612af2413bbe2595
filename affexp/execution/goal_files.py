"""Goal configs by name, for scenario files that name their goals.

A scenario names a goal by its config name (``conf/goal/<name>.yaml``). The file is read
from the installed config packages - affexp's own (``affexp.conf``) and every package a
plugin registers under the ``affexp.hydra_conf`` entry-point group - so a plugin's goal
works in scenario files just as it does on the command line. The goal selected on the
command line (``cfg.goal``, with its overrides) stands for its own name and for scenarios
that name no goal.
"""

from __future__ import annotations

from collections.abc import Mapping
from importlib import metadata, resources
from typing import Any

from omegaconf import DictConfig, OmegaConf

from affexp.errors import ConfigError
from affexp.registry import CONFIG_GROUP


def _config_packages() -> list[str]:
    pkgs = ["affexp.conf"]
    for ep in sorted(metadata.entry_points(group=CONFIG_GROUP), key=lambda e: e.name):
        if ep.value not in pkgs:
            pkgs.append(ep.value)
    return pkgs


def _goal_file(package: str, name: str) -> Any | None:
    try:
        f = resources.files(package) / "goal" / f"{name}.yaml"
    except (ModuleNotFoundError, TypeError):
        return None
    return f if f.is_file() else None


def available_goals() -> list[str]:
    names: set[str] = set()
    for pkg in _config_packages():
        try:
            d = resources.files(pkg) / "goal"
        except (ModuleNotFoundError, TypeError):
            continue
        if d.is_dir():
            names.update(p.name[:-5] for p in d.iterdir() if p.name.endswith(".yaml"))
    return sorted(names)


def _plain(node: Any) -> dict[str, Any]:
    if isinstance(node, DictConfig):
        return OmegaConf.to_container(node, resolve=True)  # type: ignore[return-value]
    return dict(node)


class GoalConfigs:
    """Resolves goal names to plain goal config mappings, reading each file once."""

    def __init__(self, selected: Mapping[str, Any] | None = None):
        self.selected = None if selected is None else _plain(selected)
        self._cache: dict[str, dict[str, Any]] = {}

    def name_of(self, goal: str | None) -> str:
        if goal is not None:
            return goal
        if self.selected is None:
            raise ConfigError("a scenario names no goal and no goal is selected; add goal: <name> to it or set goal=")
        return str(self.selected.get("name", "goal"))

    def get(self, goal: str | None) -> dict[str, Any]:
        """The config of ``goal`` (None: the selected one)."""
        name = self.name_of(goal)  # raises when neither the scenario nor the command line names one
        if self.selected is not None and (goal is None or self.selected.get("name") == name):
            return dict(self.selected)
        if name not in self._cache:
            self._cache[name] = self._load(name)
        return dict(self._cache[name])

    def _load(self, name: str) -> dict[str, Any]:
        from affexp.execution.scenarios import check_goal_name
        from affexp.userfiles import read_data_file

        check_goal_name(name, "a scenario's goal")  # a config name: never a path out of conf/goal
        for pkg in _config_packages():
            f = _goal_file(pkg, name)
            if f is not None:
                with resources.as_file(f) as path:
                    data = read_data_file(path, "goal file")  # size limit, no YAML aliases
                if not isinstance(data, dict):
                    raise ConfigError(f"goal file {pkg}/goal/{name}.yaml is not a mapping")
                d = OmegaConf.to_container(OmegaConf.create(data), resolve=True)
                d.setdefault("name", name)
                return d
        raise ConfigError(f"unknown goal {name!r} in a scenario; available goals: {', '.join(available_goals())}")
