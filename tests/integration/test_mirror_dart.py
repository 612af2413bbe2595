"""learn.mirror's premise in the DART world (marked ``dart``): the robot and its physics are
left-right symmetric, so the mirror of what it perceives, and of what turning left does, is
what it perceives, and what turning right does, in the mirrored scene."""

from __future__ import annotations

import numpy as np
import pytest

from affexp import registry
from affexp.features.mirror import mirror
from affexp.types import Scene

from execute_support import compose_cfg

pytestmark = pytest.mark.dart


def scene(side: float, load: bool) -> Scene:
    return Scene.from_dict({
        "objects": [{"shape": "box", "size": [0.15, 0.2, 0.12], "position": [0.55, 0.25 * side], "yaw": 0.3 * side,
                     "mass": 5.0},
                    {"shape": "sphere", "size": [0.12], "position": [0.9, -0.5 * side], "yaw": 0.0, "mass": 0.5}],
        "crane_load": {"shape": "box", "size": [0.12, 0.16, 0.1], "position": [0, 0], "yaw": 0, "mass": 5.0}
        if load else None})


@pytest.mark.parametrize("load", [False, True])
def test_the_dart_worlds_mirror_is_the_mirrored_scene(load: bool) -> None:
    pytest.importorskip("affexp_dart")
    cfg = compose_cfg(["simulator=dart"])
    sim, ext = registry.build("simulator", cfg.simulator), registry.build("features", cfg.features)
    ext.fit(None)
    lay = ext.layout_

    def perceive(side: float, action: str) -> tuple[np.ndarray, np.ndarray]:
        sim.reset(scene(side, load), seed=3)
        before = np.asarray(ext.transform([sim.observe()])[0], dtype=np.float64)
        sim.act(action)
        return before, np.asarray(ext.transform([sim.observe()])[0], dtype=np.float64) - before

    (left, left_turn), (right, right_turn) = perceive(1, "turn-left"), perceive(-1, "turn-right")
    for a, b in ((mirror(left, lay), right), (mirror(left_turn, lay), right_turn)):
        for kind in ("scan.min", "scan.max", "scan.mean"):
            sl = lay.slice(kind)
            # within the scanner's noise (0.25 cm a ray; a cell's minimum is its noisiest)
            assert np.abs(a[sl] - b[sl]).mean() < 0.003 and np.abs(a[sl] - b[sl]).max() < 0.03
    sl = lay.slice("scan.min")
    assert np.abs(left[sl] - right[sl]).mean() > 0.005                  # unmirrored, the views differ
    rotation = lay.index("encoder.rotation")
    assert right_turn[rotation] < -0.7
    assert mirror(left_turn, lay)[rotation] == pytest.approx(right_turn[rotation], abs=0.01)
    assert right_turn[lay.index("crane.tension")] == pytest.approx(0.0, abs=1.0)   # a load stays on the crane
