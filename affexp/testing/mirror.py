"""Scenes and their left-right mirrors, for checking ``learn.mirror``'s premise on a simulator:
the mirror of what it perceives (:func:`affexp.features.mirror.mirror`) is what it perceives
in the mirrored scene, and the mirror of a left turn's effect is a right turn's there."""

from __future__ import annotations

import numpy as np

from affexp.protocols import FeatureExtractor, Simulator
from affexp.types import Scene


def mirrored_scene(side: float, load: bool = False) -> Scene:
    """A box ahead on the left (``side=1``) or, mirrored, on the right (``side=-1``), a sphere
    on the other side; ``load``: a box hanging from the magnet too."""
    return Scene.from_dict({
        "objects": [{"shape": "box", "size": [0.15, 0.2, 0.12], "position": [0.55, 0.25 * side], "yaw": 0.3 * side,
                     "mass": 5.0},
                    {"shape": "sphere", "size": [0.12], "position": [0.9, -0.5 * side], "yaw": 0.0, "mass": 0.5}],
        "crane_load": {"shape": "box", "size": [0.12, 0.16, 0.1], "position": [0, 0], "yaw": 0, "mass": 5.0}
        if load else None})


def perceive(sim: Simulator, extractor: FeatureExtractor, scene: Scene, action: str | None = None, seed: int = 0) -> np.ndarray:
    """The features of ``scene`` at reset, or (``action`` given) the effect of that action there."""
    sim.reset(scene, seed=seed)
    before = np.asarray(extractor.transform([sim.observe()])[0], dtype=np.float64)
    if action is None:
        return before
    sim.act(action)
    return np.asarray(extractor.transform([sim.observe()])[0], dtype=np.float64) - before
