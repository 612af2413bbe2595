"""Hydra multirun sweeps as one MLflow parent run with a child run per job.

``affexp -m ...`` creates the experiment and the parent run *before* Hydra launches any
job (so parallel jobs never race to create them on the SQLite store) and hands the
parent's id and the swept keys to every job through ``AFFEXP_PARENT_RUN_ID`` and
``AFFEXP_SWEEP_KEYS`` (inherited by the joblib launcher's worker processes).

* The parent is named ``sweep <the swept overrides>`` and carries the sweep definition as
  params: one per override or ``hydra.sweeper.params`` entry (``clusterer.n_clusters`` =
  ``10,20,30``), the same names as the children's flattened config where they coincide.
* A child is named by its swept overrides (``clusterer.n_clusters=10 classifier=svm``) and
  tagged with their values (``affexp.sweep_values``).
* When the sweep returns, the parent ends FINISHED if every child finished and FAILED
  otherwise; if exactly one swept key has integer values (``k`` in ``clusterer.n_clusters=5,10,20``)
  the parent also gets every finished child's metrics *as steps* ``k``, so its charts plot
  each metric against ``k`` (prefixed by the other swept values, ``svm/learn/...``, if any).

The functions take plain values so that a Hydra callback (``on_multirun_start``/``end``)
can call them as well as the command line.
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Mapping, Sequence
from typing import Any

from affexp.tracking import Tracker, default_tracking_uri, source_tags

PARENT_ENV = "AFFEXP_PARENT_RUN_ID"
KEYS_ENV = "AFFEXP_SWEEP_KEYS"
_MAX_NAME = 200


# ------------------------------------------------------------- definitions
def _parse(overrides: Sequence[str]) -> list[Any]:
    from hydra.core.override_parser.overrides_parser import OverridesParser

    return OverridesParser.create().parse_overrides([o for o in overrides if not o.startswith("-")])


def _key(override: Any) -> str:
    key = override.key_or_group
    return f"{key}@{override.package}" if override.package else key


def _param_key(key: str) -> str:
    """An override key as an MLflow param name (which allows letters, digits, ``_-./`` and spaces)."""
    return re.sub(r"[^\w\-./ ]", "_", key)


def sweep_definition(overrides: Sequence[str], sweeper_params: Mapping[str, Any] | None = None
                     ) -> tuple[dict[str, str], list[str]]:
    """``(params, swept keys)`` of a sweep from its command-line overrides and
    ``hydra.sweeper.params``: a param per key (its value as written), and the keys that vary."""
    params: dict[str, str] = {}
    swept: list[str] = []
    lines = [f"{k}={v}" for k, v in (sweeper_params or {}).items()] + list(overrides)
    for o in _parse(lines):
        key = _key(o)
        params[_param_key(key)] = o.input_line.split("=", 1)[1] if "=" in o.input_line else "(deleted)"
        if o.is_sweep_override() and key not in swept:
            swept.append(key)
    return params, swept


def _sweeper_params(overrides: Sequence[str]) -> dict[str, Any]:
    """``hydra.sweeper.params`` of the config the (non-sweep) overrides compose, e.g. from an experiment file."""
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    fixed = [o.input_line for o in _parse(overrides) if not o.is_sweep_override()]
    GlobalHydra.instance().clear()
    try:
        with initialize_config_module("affexp.conf", version_base="1.3"):
            cfg = compose("config", overrides=fixed, return_hydra_config=True)
            params = cfg.hydra.sweeper.get("params") or {}
            return {str(k): str(v) for k, v in params.items()}
    except Exception:  # noqa: BLE001 - the jobs themselves report a config that does not compose
        return {}
    finally:
        GlobalHydra.instance().clear()


# ------------------------------------------------------------------ naming
def job_run_name(overrides: Sequence[str], swept: Sequence[str] | None = None) -> str:
    """A job's run name: its swept overrides in a sweep, else all its overrides (or ``defaults``)."""
    chosen = list(overrides)
    if swept:
        keys = set(swept)
        chosen = [o.input_line for o in _parse(overrides) if _key(o) in keys] or chosen
    name = " ".join(chosen) or "defaults"
    return name if len(name) <= _MAX_NAME else name[: _MAX_NAME - 3] + "..."


def swept_values(overrides: Sequence[str], swept: Sequence[str]) -> dict[str, str]:
    """``{swept key: this job's value}``."""
    keys = set(swept)
    return {_key(o): o.input_line.split("=", 1)[1] for o in _parse(overrides) if _key(o) in keys and "=" in o.input_line}


def parent_run_id() -> str | None:
    return os.environ.get(PARENT_ENV) or None


def swept_keys() -> list[str] | None:
    raw = os.environ.get(KEYS_ENV)
    return list(json.loads(raw)) if raw else None


# ------------------------------------------------------------ parent run
def start_parent(tracking: Any, overrides: list[str], sweeper_params: Mapping[str, Any] | None = None) -> Tracker:
    """Create the sweep's parent run (params: the sweep definition) and tell the jobs about it."""
    uri = tracking.get("uri") or default_tracking_uri()
    if sweeper_params is None:
        sweeper_params = _sweeper_params(overrides)
    params, swept = sweep_definition(overrides, sweeper_params)
    shown = [f"{k}={v}" for k, v in params.items() if k in {_param_key(s) for s in swept}]
    name = "sweep " + (" ".join(shown) or " ".join(overrides))
    parent = Tracker.start(uri, tracking.get("experiment", "affexp"),
                           run_name=name if len(name) <= _MAX_NAME else name[: _MAX_NAME - 3] + "...",
                           tags={**source_tags(), "sweep": "parent", "overrides": " ".join(overrides),
                                 "sweep.keys": json.dumps(swept)})
    parent.log_params(params)
    os.environ[PARENT_ENV] = parent.run_id or ""
    os.environ[KEYS_ENV] = json.dumps(swept)
    return parent


def finish_parent(parent: Tracker) -> str:
    """End the parent run; FAILED if any child did not finish. Returns the status."""
    os.environ.pop(PARENT_ENV, None)
    os.environ.pop(KEYS_ENV, None)
    if not parent.enabled:
        return "FINISHED"
    run = parent.client.get_run(parent.run_id)
    children = parent.client.search_runs(
        [run.info.experiment_id], filter_string=f"tags.mlflow.parentRunId = '{parent.run_id}'", max_results=50000)
    ok = children and all(c.info.status == "FINISHED" for c in children)
    status = "FINISHED" if ok else "FAILED"
    parent.log_metrics({"children": len(children),
                        "children_failed": sum(c.info.status != "FINISHED" for c in children)}, prefix="sweep/")
    swept = json.loads(run.data.tags.get("sweep.keys", "[]"))
    step_key, series = metrics_by_step(swept, [c for c in children if c.info.status == "FINISHED"])
    if step_key:
        parent.log_steps(series)
        parent.set_tags({"sweep.step": step_key})
    parent.end(status)
    return status


def metrics_by_step(swept: Sequence[str], children: Sequence[Any]) -> tuple[str | None, dict[str, dict[int, float]]]:
    """``(k, {metric: {k value: child's value}})`` when exactly one swept key ``k`` has integer values."""
    values = [json.loads(c.data.tags.get("affexp.sweep_values", "{}")) for c in children]

    def integral(key: str) -> bool:
        return bool(values) and all(re.fullmatch(r"-?\d+", str(v.get(key, ""))) for v in values)

    ints = [k for k in swept if integral(k)]
    if len(ints) != 1:
        return None, {}
    k, others = ints[0], [s for s in swept if s != ints[0]]
    series: dict[str, dict[int, float]] = {}
    for child, v in zip(children, values):
        group = "-".join(re.sub(r"[^\w\-.]", "_", str(v.get(o, ""))) for o in others)
        for name, value in child.data.metrics.items():
            if not name.startswith("sweep/"):
                series.setdefault(f"{group}/{name}" if group else name, {})[int(v[k])] = value
    return k, series
