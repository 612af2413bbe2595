"""Shared fixtures: small, noise-free scanners keep every test on the real DART world fast.

Without the plugin (and dartpy) installed, these tests are not collected at all, so a core
checkout without the DART extra still runs its own suite.
"""

from __future__ import annotations

import importlib.util

import pytest

if importlib.util.find_spec("dartpy") is None or importlib.util.find_spec("affexp_dart") is None:
    collect_ignore_glob = ["test_*.py"]
else:
    from affexp_dart.simulator import DartSimulator

    @pytest.fixture
    def sim() -> DartSimulator:
        """Noise-free, 30 x 30 rays, analytic scanner (scans are not what these tests measure)."""
        s = DartSimulator(scanner={"rows": 30, "cols": 30, "noise_sigma": 0.0, "backend": "analytic"})
        yield s
        s.close()
