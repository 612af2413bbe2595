"""The plugin passes affexp's shared Simulator conformance check, with either scanner."""

from __future__ import annotations

import pytest

from affexp.testing import check_simulator
from affexp_dart.simulator import DartSimulator

pytestmark = pytest.mark.dart


@pytest.mark.parametrize("backend", ["dart", "analytic"])
def test_check_simulator(backend):
    check_simulator(DartSimulator(scanner={"rows": 30, "cols": 30, "backend": backend}))
