"""learn.mirror's premise in the DART world (marked ``dart``): the robot and its physics are
left-right symmetric, so the mirror of what it perceives, and of what turning left does, is
what it perceives, and what turning right does, in the mirrored scene."""

from __future__ import annotations

import numpy as np
import pytest

from affexp import registry
from affexp.features.mirror import mirror
from affexp.testing.mirror import mirrored_scene, perceive

from execute_support import compose_cfg

pytestmark = pytest.mark.dart


@pytest.mark.parametrize("load", [False, True])
def test_the_dart_worlds_mirror_is_the_mirrored_scene(load: bool) -> None:
    pytest.importorskip("affexp_dart")
    cfg = compose_cfg(["simulator=dart"])
    sim, ext = registry.build("simulator", cfg.simulator), registry.build("features", cfg.features)
    ext.fit(None)
    lay = ext.layout_

    left, right = (perceive(sim, ext, mirrored_scene(side, load), seed=3) for side in (1, -1))
    left_turn = perceive(sim, ext, mirrored_scene(1, load), "turn-left", seed=3)
    right_turn = perceive(sim, ext, mirrored_scene(-1, load), "turn-right", seed=3)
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
