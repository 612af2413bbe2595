"""Components by name, from Python entry points.

Built-in components are registered in affexp's own ``pyproject.toml`` through the very
same entry-point groups a third-party plugin uses, so there is one path for both. A plugin
is imported only when a config selects it. An unknown name fails with a one-line error
listing the names that are available; a broken plugin that nobody selected is ignored
until asked for (``affexp plugins`` shows it as broken).
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import metadata
from typing import Any

from affexp.errors import ConfigError, UnknownComponentError

#: Hydra config group -> entry-point group.
GROUPS: dict[str, str] = {
    "simulator": "affexp.simulators",
    "features": "affexp.feature_extractors",
    "clusterer": "affexp.clusterers",
    "classifier": "affexp.classifiers",
    "planner": "affexp.search_strategies",
    "effect_predictor": "affexp.effect_predictors",
    "sampler": "affexp.samplers",
}

#: Hydra config folder of a group whose options live below another group's folder
#: (``collect/sampler=coverage``); every other group's folder is its own name.
CONFIG_DIRS: dict[str, str] = {"sampler": "collect/sampler"}

#: Entry points whose value is a package holding Hydra config files (``pkg://`` path).
CONFIG_GROUP = "affexp.hydra_conf"

#: Options that come with an optional install: (Hydra group, option name prefix) -> what to run.
INSTALL_HINTS: dict[tuple[str, str], str] = {
    ("simulator", "dart"): "the DART simulator is a plugin: pip install 'affexp[dart]'",
    ("hydra/launcher", "joblib"): "launchers are optional extras: pip install 'affexp[joblib]'",
    ("hydra/launcher", "submitit"): "launchers are optional extras: pip install 'affexp[submitit]'",
    ("hydra/launcher", "ray"): "affexp's Ray launcher is hydra/launcher=ray_cluster (pip install 'affexp[ray]')",
    ("hydra/sweeper", "optuna"): "the Optuna sweeper is an optional extra: pip install 'affexp[tune]'",
}


def install_hint(group: str, name: str) -> str:
    """What to install for a known optional option (``simulator=dart``), else ''."""
    return next((hint for (g, prefix), hint in INSTALL_HINTS.items() if g == group and name.startswith(prefix)), "")


@dataclass(frozen=True)
class PluginInfo:
    group: str
    name: str
    value: str
    distribution: str
    version: str


def _entry_points(ep_group: str) -> dict[str, metadata.EntryPoint]:
    found: dict[str, metadata.EntryPoint] = {}
    for ep in metadata.entry_points(group=ep_group):
        if ep.name in found and found[ep.name].value != ep.value:
            warnings.warn(
                f"two plugins register {ep_group} name {ep.name!r} ({found[ep.name].value} and {ep.value}); "
                f"using the first", stacklevel=2,
            )
            continue
        found.setdefault(ep.name, ep)
    return found


def _ep_group(group: str) -> str:
    if group in GROUPS:
        return GROUPS[group]
    if group in GROUPS.values():
        return group
    raise ConfigError(f"unknown component group {group!r}; groups are: {', '.join(GROUPS)}")


def available(group: str) -> list[str]:
    """Sorted names registered in ``group`` (a Hydra group name such as ``clusterer``)."""
    return sorted(_entry_points(_ep_group(group)))


def load(group: str, name: str) -> Any:
    """The class or factory registered as ``name`` in ``group``, imported now."""
    eps = _entry_points(_ep_group(group))
    if name not in eps:
        hint = install_hint(group, name)
        raise UnknownComponentError(
            f"unknown {group} {name!r}; available: {', '.join(sorted(eps)) or '(none installed)'}"
            + (f"; {hint}" if hint else "")
        )
    try:
        return eps[name].load()
    except Exception as exc:  # a plugin's own import error, reported as the user's next step
        raise UnknownComponentError(
            f"{group} {name!r} is registered as {eps[name].value} but cannot be imported "
            f"({type(exc).__name__}: {exc}); reinstall the plugin that provides it"
        ) from exc


def params_of(cfg: Mapping[str, Any] | Any) -> tuple[str, dict[str, Any]]:
    """Split a component config node into its name and its keyword arguments."""
    try:
        from omegaconf import DictConfig, OmegaConf

        if isinstance(cfg, DictConfig):
            cfg = OmegaConf.to_container(cfg, resolve=True)
    except ImportError:  # pragma: no cover - omegaconf comes with hydra-core
        pass
    if isinstance(cfg, str):
        return cfg, {}
    if not isinstance(cfg, Mapping) or "name" not in cfg:
        raise ConfigError(f"a component config needs a 'name' key, got {cfg!r}")
    if "_target_" in cfg:
        raise ConfigError("components are selected by registered 'name', not by '_target_' import paths")
    params = {k: v for k, v in cfg.items() if k != "name"}
    return str(cfg["name"]), params


def build(group: str, cfg: Mapping[str, Any] | str, **runtime: Any) -> Any:
    """Build the component a config node selects: ``registered(**params, **runtime)``.

    A keyword the component does not take is a one-line config error naming the key.
    """
    name, params = params_of(cfg)
    factory = load(group, name)
    try:
        return factory(**params, **runtime)
    except TypeError as exc:
        msg = str(exc)
        if "unexpected keyword argument" in msg or "got an unexpected" in msg:
            key = msg.split("argument")[-1].strip(" '\"")
            raise ConfigError(f"{group} {name!r} has no parameter {key!r}; remove it from {group}/{name}.yaml or the overrides") from None
        raise


def describe() -> list[PluginInfo]:
    """Every registered component with the distribution that provides it."""
    rows = []
    for group, ep_group in {**GROUPS, "conf": CONFIG_GROUP}.items():
        for name, ep in sorted(_entry_points(ep_group).items()):
            dist = getattr(ep, "dist", None)
            rows.append(PluginInfo(group, name, ep.value, dist.name if dist else "?", dist.version if dist else "?"))
    return rows


def check_importable(info: PluginInfo) -> str:
    """'' if the entry point imports, else a short reason."""
    ep_group = CONFIG_GROUP if info.group == "conf" else GROUPS[info.group]
    ep = _entry_points(ep_group)[info.name]
    try:
        if info.group == "conf":
            __import__(ep.value.split(":")[0])
        else:
            ep.load()
    except Exception as exc:  # noqa: BLE001 - reported, never raised
        return f"{type(exc).__name__}: {exc}"
    return ""


def config_file(group: str, name: str) -> str | None:
    """``<package>/<group>/<name>.yaml`` of the first ``affexp.hydra_conf`` package holding it.

    A component is selectable (``clusterer=halfsplit``) only if some config package ships
    its option file: the entry point alone is not enough.
    """
    from importlib import resources

    folder = CONFIG_DIRS.get(group, group)
    for ep in sorted(_entry_points(CONFIG_GROUP).values(), key=lambda e: (e.value != "affexp.conf", e.name)):
        try:
            if resources.files(ep.value).joinpath(*folder.split("/"), f"{name}.yaml").is_file():
                return f"{ep.value}/{folder}/{name}.yaml"
        except (ModuleNotFoundError, TypeError, OSError):
            continue
    return None


def missing_config_message(group: str, name: str) -> str | None:
    """The error for a component that is registered but has no option file, else None."""
    if group not in GROUPS or name not in _entry_points(GROUPS[group]):
        return None
    ep = _entry_points(GROUPS[group])[name]
    dist = getattr(ep, "dist", None)
    who = f"{dist.name} {dist.version}" if dist else ep.value
    return (f"{group} {name!r} is registered (by {who}) but has no config file {CONFIG_DIRS.get(group, group)}/"
            f"{name}.yaml in Hydra's "
            f"search path; its distribution must ship that file as package data in a package it registers "
            f"under the {CONFIG_GROUP!r} entry points (see the README's plugin section)")


def check_component(info: PluginInfo) -> str:
    """'' if the component imports and (for a component group) has its config file, else why not."""
    problem = check_importable(info)
    if not problem and info.group in GROUPS and config_file(info.group, info.name) is None:
        problem = f"no config file {info.group}/{info.name}.yaml in any {CONFIG_GROUP} package"
    return problem
