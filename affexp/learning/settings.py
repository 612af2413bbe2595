"""The learning phase's settings (``cfg.learn``), checked once with one-line errors.

Every stage function receives plain mappings from Hydra; this module turns ``cfg.learn``
into a frozen :class:`LearnSettings` so that a typo or an out-of-range value fails before
minutes of fitting, naming the key to fix.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

from affexp.errors import ConfigError
from affexp.files import plain_config
from affexp.features.layout import GROUPS

PROTOTYPES: tuple[str, ...] = ("mean", "medoid")


@dataclass(frozen=True)
class ReliefSettings:
    """ReliefF over the entity features (thesis 6.2.3)."""

    samples_per_class: int = 20
    n_neighbors: int = 10
    n_features: int = 1500


@dataclass(frozen=True)
class LearnSettings:
    """See ``conf/learn/default.yaml`` for what each value means and why it is the default."""

    change_threshold: float = 0.02
    instance_fraction: float = 0.02
    group_weights: Mapping[str, float] = field(default_factory=lambda: {g: 1.0 for g in GROUPS})
    kind_weights: Mapping[str, float] = field(default_factory=dict)
    relevance_max_change: Mapping[str, float] = field(default_factory=dict)
    null_effect: float | None = None
    min_class_size: int = 0
    instances_per_class: int | None = None
    prototype: str = "mean"
    class_weight: str | None = None
    action_classifiers: Mapping[str, Any] = field(default_factory=dict)
    always_relevant: tuple[str, ...] | Mapping[str, tuple[str, ...]] = ()
    action_effect_predictors: Mapping[str, Any] = field(default_factory=dict)
    #: Learn from instances' left-right mirrors too (:mod:`affexp.learning.mirror`): false,
    #: true (every action's instances) or the actions whose instances are mirrored.
    mirror: bool | tuple[str, ...] = False
    relieff: ReliefSettings = field(default_factory=ReliefSettings)
    holdout: float = 0.25
    cv_folds: int = 0

    @classmethod
    def from_mapping(cls, cfg: Mapping[str, Any] | None) -> "LearnSettings":
        """Parse ``cfg.learn``; unknown keys and bad values raise :class:`ConfigError`."""
        d = plain_config(cfg or {})
        if isinstance(d, LearnSettings):
            return d
        if not isinstance(d, Mapping):
            raise ConfigError(f"learn settings must be a mapping, got {d!r}")
        known = {f for f in cls.__dataclass_fields__}
        extra = sorted(set(d) - known)
        if set(extra) & {"register_model", "model_name"}:
            raise ConfigError("learn.register_model and learn.model_name are now tracking.register_model and "
                              "tracking.model_name (registering is a flag of the job, not of the model)")
        if extra:
            raise ConfigError(f"unknown learn setting(s) {extra}; known: {sorted(known)}")
        rel = d.get("relieff") or {}
        rel_known = set(ReliefSettings.__dataclass_fields__)
        if not isinstance(rel, Mapping) or set(rel) - rel_known:
            raise ConfigError(f"learn.relieff takes only {sorted(rel_known)}, got {rel!r}")
        weights = {g: 1.0 for g in GROUPS}
        given = d.get("group_weights") or {}
        bad = sorted(set(given) - set(GROUPS))
        if bad:
            raise ConfigError(f"learn.group_weights has unknown sensor group(s) {bad}; groups are {list(GROUPS)}")
        weights.update({g: float(w) for g, w in given.items()})
        kinds = d.get("kind_weights") or {}
        if not isinstance(kinds, Mapping):
            raise ConfigError(f"learn.kind_weights must map feature kinds (scan.phi_hist, ...) to weights, got {kinds!r}")
        rmc = d.get("relevance_max_change") or {}
        if not isinstance(rmc, Mapping) or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                   for v in rmc.values()):
            raise ConfigError(f"learn.relevance_max_change must map feature kinds (scan.min, ...) to numbers in the "
                              f"feature's unit (metres for distances), got {rmc!r}")
        per_action = d.get("action_classifiers") or {}
        if not isinstance(per_action, Mapping) or not all(
                isinstance(v, str) or (isinstance(v, Mapping) and "name" in v) for v in per_action.values()):
            raise ConfigError(f"learn.action_classifiers must map action names to a classifier name or a mapping "
                              f"with a name (e.g. {{lift: knn}}), got {per_action!r}")
        always = d.get("always_relevant") or ()
        per_group = always.values() if isinstance(always, Mapping) else [always]
        if not all(_is_groups(v) for v in per_group):
            raise ConfigError(f"learn.always_relevant is a list of sensor groups ({', '.join(GROUPS)}), or a "
                              f"mapping of action names to such lists, got {always!r}")
        predictors = d.get("action_effect_predictors") or {}
        if not isinstance(predictors, Mapping) or not all(isinstance(v, (str, Mapping)) for v in predictors.values()):
            raise ConfigError(f"learn.action_effect_predictors must map action names to an effect predictor name, "
                              f"a config with a name, or keys laid over effect_predictor's (e.g. "
                              f"{{lift: {{group_weights: {{crane: 100}}}}}}), got {predictors!r}")
        null = d.get("null_effect")
        out = cls(
            change_threshold=float(d.get("change_threshold", 0.02)),
            instance_fraction=float(d.get("instance_fraction", 0.02)),
            group_weights=weights,
            kind_weights={str(k): float(w) for k, w in kinds.items()},
            relevance_max_change={str(k): float(v) for k, v in rmc.items()},
            null_effect=None if null is None else float(null),
            min_class_size=int(d.get("min_class_size", 0)),
            instances_per_class=None if d.get("instances_per_class") is None else int(d["instances_per_class"]),
            prototype=str(d.get("prototype", "mean")),
            class_weight=None if d.get("class_weight") is None else str(d["class_weight"]),
            action_classifiers={str(a): (v if isinstance(v, str) else dict(v)) for a, v in per_action.items()},
            always_relevant=({str(a): _groups(v) for a, v in always.items()} if isinstance(always, Mapping)
                             else _groups(always)),
            action_effect_predictors={str(a): (v if isinstance(v, str) else dict(v)) for a, v in predictors.items()},
            mirror=_mirror(d.get("mirror")),
            relieff=ReliefSettings(**{k: int(v) for k, v in rel.items()}),
            holdout=float(d.get("holdout", 0.25)),
            cv_folds=int(d.get("cv_folds", 0)),
        )
        out.validate()
        return out

    def validate(self) -> None:
        if not 0 <= self.change_threshold < 1:
            raise ConfigError(f"learn.change_threshold is a fraction of max_change in [0, 1), got {self.change_threshold}")
        if not 0 <= self.instance_fraction <= 1:
            raise ConfigError(f"learn.instance_fraction is a fraction in [0, 1], got {self.instance_fraction}")
        if any(w < 0 for w in self.group_weights.values()) or not any(w > 0 for w in self.group_weights.values()):
            raise ConfigError(f"learn.group_weights must be >= 0 with at least one > 0, got {dict(self.group_weights)}")
        if any(w < 0 for w in self.kind_weights.values()):
            raise ConfigError(f"learn.kind_weights must be >= 0, got {dict(self.kind_weights)}")
        if any(not v > 0 for v in self.relevance_max_change.values()):
            raise ConfigError(f"learn.relevance_max_change values must be > 0, got {dict(self.relevance_max_change)}")
        if self.null_effect is not None and not 0 <= self.null_effect < 1:
            raise ConfigError(f"learn.null_effect is null or a fraction in [0, 1), got {self.null_effect}")
        if self.instances_per_class is not None and self.instances_per_class < 1:
            raise ConfigError(f"learn.instances_per_class is null or an integer >= 1, got {self.instances_per_class}")
        if self.min_class_size < 0:
            raise ConfigError(f"learn.min_class_size must be >= 0, got {self.min_class_size}")
        if self.class_weight not in (None, "balanced"):
            raise ConfigError(f"learn.class_weight must be null or balanced, got {self.class_weight!r}")
        if self.prototype not in PROTOTYPES:
            raise ConfigError(f"learn.prototype must be one of {list(PROTOTYPES)}, got {self.prototype!r}")
        r = self.relieff
        if r.samples_per_class < 1 or r.n_neighbors < 1 or r.n_features < 1:
            raise ConfigError(f"learn.relieff values must be positive integers, got {asdict(r)}")
        if not 0 <= self.holdout < 1:
            raise ConfigError(f"learn.holdout is the held-out fraction in [0, 1), got {self.holdout}")
        if self.cv_folds < 0 or self.cv_folds == 1:
            raise ConfigError(f"learn.cv_folds must be 0 (use holdout) or >= 2, got {self.cv_folds}")

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["group_weights"] = dict(self.group_weights)
        d["kind_weights"] = dict(self.kind_weights)
        d["relevance_max_change"] = dict(self.relevance_max_change)
        d["action_classifiers"] = dict(self.action_classifiers)
        d["always_relevant"] = ({a: list(g) for a, g in self.always_relevant.items()}
                                if isinstance(self.always_relevant, Mapping) else list(self.always_relevant))
        d["action_effect_predictors"] = dict(self.action_effect_predictors)
        d["mirror"] = self.mirror if isinstance(self.mirror, bool) else list(self.mirror)
        return d

    def classifier_for(self, action: str, default: Mapping[str, Any] | str) -> Mapping[str, Any] | str:
        """The classifier config of ``action``: its ``action_classifiers`` entry, else ``default``."""
        return self.action_classifiers.get(action, default)

    def always_relevant_for(self, action: str) -> tuple[str, ...]:
        """The sensor groups always among ``action``'s relevant entity features."""
        if isinstance(self.always_relevant, Mapping):
            return tuple(self.always_relevant.get(action, ()))
        return tuple(self.always_relevant)

    def effect_predictor_for(self, action: str, default: Mapping[str, Any] | str) -> Mapping[str, Any] | str:
        """The effect predictor config of ``action``: its ``action_effect_predictors`` entry (a
        name, a config with a name, or keys laid over ``default``), else ``default``."""
        own = self.action_effect_predictors.get(action)
        if own is None:
            return default
        if isinstance(own, str) or "name" in own:
            return own
        base = {"name": default} if isinstance(default, str) else dict(plain_config(default))
        return {**base, **own}

    def named_actions(self) -> set[str]:
        """The actions the per-action settings name (each must be one of the dataset's)."""
        always = set(self.always_relevant) if isinstance(self.always_relevant, Mapping) else set()
        # not learn.mirror's actions: those the dataset lacks are skipped (method=affexp names the
        # turn-then-move sequences, which a collection without sequence behaviours has not)
        return set(self.action_classifiers) | set(self.action_effect_predictors) | always


def _mirror(value: Any) -> bool | tuple[str, ...]:
    """``learn.mirror`` checked: a bool, or the names of the actions whose instances are mirrored."""
    from affexp.learning.mirror import mirror_action

    if value is None or isinstance(value, bool):
        return bool(value)
    if isinstance(value, str) or not isinstance(value, Sequence) or not all(isinstance(a, str) for a in value):
        raise ConfigError(f"learn.mirror must be true, false or a list of actions whose instances are mirrored "
                          f"(e.g. [turn-left, turn-right]), got {value!r}")
    for a in value:
        mirror_action(a)   # an action without a known mirror fails here, naming it
    return tuple(value)


def _is_groups(value: Any) -> bool:
    return (not isinstance(value, (str, Mapping)) and all(isinstance(g, str) for g in value)
            and not set(value) - set(GROUPS))


def _groups(value: Any) -> tuple[str, ...]:
    """Sensor groups in the layout's order (so that the order they are given in does not count)."""
    return tuple(g for g in GROUPS if g in set(value))
