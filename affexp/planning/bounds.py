"""How much one action can change each feature: the informed search's only prior knowledge.

A learned model predicts one of finitely many effect prototypes per action, so the
elementwise minimum and maximum over all prototypes of all actions bound what any single
step can do. A model that knows its prototypes offers them through an optional method::

    def effect_bounds(self) -> tuple[np.ndarray, np.ndarray]:  # (low (F,), high (F,))

Without it nothing is assumed: a step may change a feature by any amount, the heuristic is
1 for every node that does not satisfy the goal, and best-first expands what bfs expands
(the layout's ``max_change`` is not used: it is a scale for thresholds, and a learned
prototype can exceed it, which would make the heuristic overestimate and lose plans).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from affexp.errors import ConfigError
from affexp.features.layout import FeatureLayout


@dataclass(frozen=True)
class StepBounds:
    """``low <= effect <= high`` feature by feature for every effect one action can have."""

    low: np.ndarray
    high: np.ndarray
    source: str = "given"

    @classmethod
    def unbounded(cls, layout: FeatureLayout) -> "StepBounds":
        """No knowledge: any change in one step."""
        return cls(np.full(layout.n_features, -np.inf), np.full(layout.n_features, np.inf), "none")


def step_bounds(model: Any, layout: FeatureLayout) -> StepBounds:
    """The model's own bounds if it offers ``effect_bounds()``, else :meth:`StepBounds.unbounded`."""
    method = getattr(model, "effect_bounds", None)
    if method is None:
        return StepBounds.unbounded(layout)
    low, high = (np.asarray(a, dtype=np.float64) for a in method())
    if low.shape != (layout.n_features,) or high.shape != (layout.n_features,):
        raise ConfigError(f"model.effect_bounds() returned shapes {low.shape} and {high.shape}; "
                          f"expected ({layout.n_features},) each, as the goal's layout")
    if np.any(low > high) or not (np.all(np.isfinite(low)) and np.all(np.isfinite(high))):
        raise ConfigError("model.effect_bounds() must return finite low <= high")
    return StepBounds(low, high, "model")
