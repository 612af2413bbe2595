"""collect -> learn -> plan -> execute, as the app runs them.

Each stage's output lives in ``<cache_dir>/<stage>/<hash of the config it depends on>``,
so a later job with the same upstream config reuses it (``inputs.dataset`` /
``inputs.model`` name an explicit earlier output instead). This module only wires stages
together; each stage is a plain function in :mod:`affexp.stages`.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from affexp.errors import ConfigError
from affexp.files import without_empty
from affexp.recording import Recorder
from affexp.stages.cache import is_complete, remove_if_unused, stage_dir, stage_lock
from affexp.tracking import Tracker

log = logging.getLogger(__name__)

STAGES = ("collect", "learn", "plan", "execute", "sequences")


def validate_config(cfg: DictConfig) -> None:
    """Range checks the components do not do themselves; one-line ConfigError each."""
    unknown = [s for s in cfg.stages if s not in STAGES]
    if unknown:
        raise ConfigError(f"unknown stage(s) {unknown} in stages; choose from {list(STAGES)}")
    if not _is_int(cfg.seed) or cfg.seed < 0:
        raise ConfigError(f"seed must be a non-negative integer, got {cfg.seed!r}")
    for key in ("n_clusters", "n_components"):
        k = cfg.clusterer.get(key)
        if k is not None and (not _is_int(k) or k < 1):
            raise ConfigError(f"clusterer.{key} must be a positive integer, got {k!r}")
    depth = cfg.planner.get("max_depth")
    if depth is not None and (not _is_int(depth) or depth < 1):
        raise ConfigError(f"planner.max_depth must be an integer >= 1, got {depth!r}")
    budget = cfg.planner.get("max_memory_mb")
    if budget is not None and _is_int(budget) and budget > (ram := _physical_memory_mb()):
        raise ConfigError(f"planner.max_memory_mb={budget} is more than this machine's {ram} MB of memory; "
                          f"a budget must be one the machine can pay")
    inputs = cfg.get("inputs") or {}
    needs_model = any(s in cfg.stages for s in ("learn", "plan", "execute", "sequences"))
    if "collect" in cfg.stages or (needs_model and not inputs.get("model") and not inputs.get("dataset")):
        from affexp.collection.config import CollectConfig

        CollectConfig.from_config(cfg.collect)  # collect.settings=1000000000000 or =true: refused here
    if needs_model and not inputs.get("model"):
        from affexp.learning.settings import LearnSettings

        LearnSettings.from_mapping(_plain(cfg.learn))
    if any(s in cfg.stages for s in ("plan", "execute")):
        _validate_goal_and_scenarios(cfg)


def _physical_memory_mb() -> int:
    return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") // 2**20)


def _is_int(value: Any) -> bool:
    """An integer, and not a boolean (``True`` is an ``int`` to Python, not to a user)."""
    return isinstance(value, int) and not isinstance(value, bool)


def _validate_goal_and_scenarios(cfg: DictConfig) -> None:
    """Check the goal and the scenario list now, not after minutes of collecting and learning.

    The goal is checked against the layout of the configured feature extractor, which is
    known before any data exists (extractors lay their features out from their params).
    """
    from affexp import registry
    from affexp.execution.scenarios import load_scenarios
    from affexp.execution.settings import ExecuteSettings
    from affexp.planning.goals import Goal

    layout = registry.build("features", cfg.features).fit(None).layout_
    Goal.from_config(OmegaConf.to_container(cfg.goal, resolve=True), layout)
    settings = ExecuteSettings.from_config(OmegaConf.to_container(cfg.execute, resolve=True))
    scenarios = load_scenarios(settings.scenarios, settings.generators, scenario_context(cfg))
    if "execute" in cfg.stages:
        # Every scene must be buildable (no object overlapping the robot or outside the world).
        sim = registry.build("simulator", cfg.simulator)
        try:
            for sc in scenarios:
                try:
                    sim.reset(sc.scene, seed=0)
                except ConfigError as exc:
                    raise ConfigError(f"scenario {sc.name!r} in {settings.scenarios}: {exc}") from None
        finally:
            sim.close()


def scenario_context(cfg: DictConfig) -> Any:
    """What scenario generators that run the simulator need (see ``ScenarioContext``)."""
    from affexp.execution.scenarios import ScenarioContext

    return ScenarioContext(simulator=_plain(cfg.simulator), features=_plain(cfg.features), cache_dir=cfg.cache_dir)


def collect_key(cfg: DictConfig) -> dict[str, Any]:
    """Everything the dataset depends on (and nothing it does not - workers, backend, chunk
    size - so sweeps and later runs share it)."""
    from affexp.stages.collect import collect_settings_hash_parts

    return collect_settings_hash_parts(_plain(cfg.collect), _plain(cfg.simulator), _plain(cfg.features), cfg.seed)


def learn_key(cfg: DictConfig, dataset_hash: str) -> dict[str, Any]:
    """Everything the model depends on, and the model file format (so that a new format never
    finds an old file); registering it (``tracking.register_model``) is not among them."""
    from affexp.learning.persistence import VERSION

    # Settings added later count only when set (models learned before them keep their key).
    learn = without_empty(_plain(cfg.learn), ("always_relevant", "action_effect_predictors", "mirror"))
    predictor = without_empty(_plain(cfg.effect_predictor), ("group_weights", "space_features", "target_features"))
    return {"dataset": dataset_hash, "learn": learn, "clusterer": _plain(cfg.clusterer),
            "classifier": _plain(cfg.classifier), "effect_predictor": predictor, "seed": cfg.seed,
            "model_format": VERSION}


def _plain(node: Any, drop: tuple[str, ...] = ()) -> Any:
    d = OmegaConf.to_container(node, resolve=True) if isinstance(node, DictConfig) else node
    if isinstance(d, dict):
        d = {k: v for k, v in d.items() if k not in drop}
    return d


def run_stages(cfg: DictConfig, output_dir: Path, *, tracker: Tracker, recorder: Recorder) -> dict[str, Any]:
    stages = list(cfg.stages)
    out: dict[str, Any] = {"stages": stages}
    need_model = any(s in stages for s in ("learn", "plan", "execute", "sequences"))
    inputs = cfg.get("inputs") or {}
    dataset = model = None
    if "collect" in stages or (need_model and not inputs.get("model")):
        dataset = _collect(cfg, tracker, recorder)
        out["dataset_hash"] = dataset.hash
        out["dataset_dir"] = str(dataset.root)
        _log_dataset(cfg, dataset, tracker, context="training" if need_model and not inputs.get("model") else "collected")
    if need_model:
        model = _learn(cfg, dataset, tracker) if not inputs.get("model") else _load_model(inputs["model"], cfg)
        out["model_hash"] = model.hash
        out["model_summary"] = model.summary()
    if "plan" in stages or "execute" in stages:
        from affexp.stages.evaluate import evaluate

        out.update(evaluate(cfg, model, output_dir, tracker=tracker, recorder=recorder,
                            execute="execute" in stages))
    if "sequences" in stages:  # affordances of action sequences (experiment=macros)
        from affexp.sequences.stage import run_sequences

        out.update(run_sequences(cfg, model, output_dir, tracker=tracker))
    return out


def _collect(cfg: DictConfig, tracker: Tracker, recorder: Recorder) -> Any:
    from affexp.data import Dataset
    from affexp.stages.collect import collect

    explicit = (cfg.get("inputs") or {}).get("dataset")
    if explicit:
        dataset = Dataset.load(Path(explicit))
        check_fingerprint(dataset, cfg, f"inputs.dataset={explicit}")
        return dataset
    d = stage_dir(cfg.cache_dir, "collect", collect_key(cfg))
    log.info("collect: %s %s settings in %s", "loading the" if is_complete(d) else "collecting",
             cfg.collect.settings, d)
    with _cleaned_on_config_error(d), stage_lock(d):
        dataset = collect(cfg.collect, cfg.simulator, cfg.features, cfg.seed, d, tracker=tracker,
                          recorder=recorder, progress=True)
    check_fingerprint(dataset, cfg, f"the dataset in {d}")
    return dataset


#: The parts of a collection's config its data depends on, compared with the job's.
FINGERPRINT = ("simulator", "features", "sampler")


def check_fingerprint(dataset: Any, cfg: DictConfig, what: str) -> None:
    """The dataset was collected with this job's simulator, features and sampler; else one
    line naming the keys that differ (a dataset made with ``features.smooth=1`` is not used
    by a job that says ``features.smooth=5``). Datasets that record no config pass."""
    from affexp.files import plain_config
    from affexp.tracking import flatten

    stored = dataset.manifest.get("config") or {}
    if not stored:
        return
    job = collect_key(cfg)
    differ = []
    for part in FINGERPRINT:
        a, b = (flatten({part: plain_config(side.get(part))}) for side in (stored, job))
        differ += [f"{k}={a.get(k, '(none)')!s} (this job: {b.get(k, '(none)')!s})"
                   for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)]
    if differ:
        differ.sort(key=lambda d: ".name=" not in d)  # another component first, then its settings
        shown = ", ".join(differ[:6]) + (f" and {len(differ) - 6} more" if len(differ) > 6 else "")
        raise ConfigError(f"{what} was collected with {shown}; use this job's config for it (or collect again "
                          f"without inputs.dataset)")


@contextmanager
def _cleaned_on_config_error(d: Path) -> Iterator[None]:
    """A config error found inside a stage leaves no empty cache folder behind."""
    try:
        yield
    except ConfigError:
        remove_if_unused(d)
        raise


def _log_dataset(cfg: DictConfig, dataset: Any, tracker: Tracker, context: str) -> None:
    """The dataset as the run's input (``mlflow.log_input``): its hash, size and the config it came from."""
    explicit = (cfg.get("inputs") or {}).get("dataset")
    source = {"inputs.dataset": str(explicit)} if explicit else collect_key(cfg)
    tracker.log_dataset("relation-instances", dataset.hash, instances=len(dataset), source=source, context=context,
                        profile={"features": int(dataset.layout.n_features)})


def _learn(cfg: DictConfig, dataset: Any, tracker: Tracker) -> Any:
    from affexp.stages.learn import learn

    tracking = cfg.get("tracking") or {}
    register_as = str(tracking.get("model_name") or "affexp-affordances") if tracking.get("register_model") else None
    d = stage_dir(cfg.cache_dir, "learn", learn_key(cfg, dataset.hash))
    log.info("learn: %s (clusterer=%s, classifier=%s) in %s",
             "loading the model" if is_complete(d) else f"fitting a model to {len(dataset)} instances",
             cfg.clusterer.name, cfg.classifier.name, d)
    with _cleaned_on_config_error(d), stage_lock(d):
        return learn(dataset, cfg.learn, cfg.clusterer, cfg.classifier, cfg.seed, d, tracker=tracker,
                     effect_predictor_cfg=cfg.effect_predictor, register_as=register_as)


def _load_model(ref: str, cfg: DictConfig) -> Any:
    from affexp.stages.model_ref import load_model_ref

    return load_model_ref(str(ref), cfg)


def print_summary(result: dict[str, Any], header: str | None = None) -> None:
    """What the job did and where to look, printed at the end of a run (under ``header``,
    a sweep job's number and overrides, so parallel jobs' outputs can be told apart)."""
    from affexp.output import emit
    from affexp.stages.evaluate import format_results_table

    lines = [f"== {header} =="] if header else []
    if "dataset_hash" in result:
        lines.append(f"dataset  {result['dataset_hash']}  {result['dataset_dir']}")
    if "model_hash" in result:
        lines.append(f"model    {result['model_hash']}")
    if result.get("model_summary"):
        lines.append(result["model_summary"])
    if result.get("results"):
        lines.append(format_results_table(result["results"]))
    from affexp.tracking import ui_hint

    lines.append(ui_hint(result.get("tracking_uri", ""), result.get("experiment_id"), result.get("run_id")))
    rrd = Path(result.get("output_dir", ".")) / "recording.rrd"
    if rrd.exists():
        lines.append(f"rerun recording: rerun {rrd}")
    if result.get("results_file"):
        lines.append(f"results: {result['results_file']}")
    emit("\n".join(lines))
