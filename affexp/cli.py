"""The ``affexp`` command.

``affexp [overrides]`` runs the Hydra app (``affexp -m ...`` a sweep, ``affexp --info
searchpath`` shows where configs come from); ``affexp plugins`` lists every registered
component. Config mistakes are caught before Hydra starts and printed as one line::

    affexp: error: unknown clusterer 'kmeens'; available: agglomerative, gaussian_mixture, kmeans, ...
"""

from __future__ import annotations

import re
import sys
from collections.abc import Sequence
from typing import Any

from affexp.errors import AffexpError, ConfigError

# Hydra flags after which we let Hydra handle everything itself.
_PASS_THROUGH = {"-h", "--help", "--hydra-help", "--info", "-i", "-c", "--cfg", "--shell-completion", "-sc",
                 "--version"}
_WITH_VALUE = {"-cn", "--config-name", "-cp", "--config-path", "-cd", "--config-dir", "-p", "--package",
               "--experimental-rerun"}


def main(argv: Sequence[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if args and args[0] == "plugins":
        from affexp.plugins_table import print_plugins

        return print_plugins()
    cfg = None
    try:
        if not any(a in _PASS_THROUGH or a.split("=")[0] in _PASS_THROUGH for a in args):
            cfg = validate_overrides(args)
    except AffexpError as exc:
        print(f"affexp: error: {exc}", file=sys.stderr)
        return 2
    from affexp.app import hydra_entry

    sys.argv = [sys.argv[0], *args]
    if cfg is None or not ({"-m", "--multirun"} & set(args)):
        hydra_entry()
        return 0
    from affexp.sweeps import finish_parent, start_parent

    parent = start_parent(cfg.tracking, [a for a in args if not a.startswith("-")])
    try:
        hydra_entry()
    except SystemExit as exc:
        finish_parent(parent)
        raise exc
    status = finish_parent(parent)
    return 0 if status == "FINISHED" else 1


def validate_overrides(args: Sequence[str]) -> Any:
    """Compose the config for every value of every override; raise ConfigError on the first problem.

    Returns the config composed from the non-sweep overrides (unresolved).
    """
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.override_parser.overrides_parser import OverridesParser

    overrides, skip = [], False
    for a in args:
        if skip:
            skip = False
            continue
        if a in _WITH_VALUE:
            skip = True
            continue
        if a.startswith("-"):
            continue
        overrides.append(a)
    try:
        parsed = OverridesParser.create().parse_overrides(overrides)
    except Exception as exc:  # noqa: BLE001 - Hydra's grammar errors, reported on one line
        raise ConfigError(f"cannot parse overrides: {_first_line(exc)}") from None
    variants: list[list[str]] = [[]]
    base = [o.input_line for o in parsed if not o.is_sweep_override()]
    variants = [base]
    for o in parsed:
        if o.is_sweep_override():
            key = o.get_key_element()
            values = [str(v) for v in o.sweep_string_iterator()]
            variants += [base + [f"{key}={v}"] for v in values]
    GlobalHydra.instance().clear()
    first = None
    try:
        with initialize_config_module("affexp.conf", version_base="1.3"):
            for ovs in variants:
                try:
                    composed = compose("config", overrides=ovs)
                except Exception as exc:  # noqa: BLE001
                    raise ConfigError(explain_compose_error(exc)) from None
                first = composed if first is None else first
    finally:
        GlobalHydra.instance().clear()
    return first


def explain_compose_error(exc: BaseException) -> str:
    """Hydra's multi-line compose errors, condensed to the line a user needs."""
    msg = str(exc)
    m = re.search(r"Could not find '(.+)/([^/']+)'", msg)
    if m:
        group, option = m.group(1).lstrip("/"), m.group(2)
        avail = re.search(r"Available options in '[^']+':(.*?)(?:\n\s*\n|Config search path|$)", msg, re.S)
        options = ", ".join(x.strip() for x in avail.group(1).split()) if avail else "(none)"
        hint = ""
        if group == "hydra/launcher":
            extra = "submitit" if option.startswith("submitit") else "ray-launcher" if option.startswith("ray") \
                else "joblib"
            hint = f"; launchers are optional extras: pip install 'affexp[{extra}]'"
        return f"unknown {group} {option!r}; available: {options}{hint}"
    m = re.search(r"Could not override '([^']+)'", msg)
    if m:
        return f"unknown config key {m.group(1)!r}; check the spelling (or add a new key with +{m.group(1)}=...)"
    m = re.search(r"Key '([^']+)' is not in struct", msg)
    if m:
        return f"unknown config key {m.group(1)!r}; check the spelling"
    return _first_line(exc)


def _first_line(exc: BaseException) -> str:
    lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
    return lines[0] if lines else type(exc).__name__


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
