"""Fixtures the integration tests share."""

from __future__ import annotations

import pytest

from execute_support import KINEMATIC, compose_cfg, learned_model


@pytest.fixture(scope="session")
def kinematic(tmp_path_factory):
    """A model learned by the real collect and learn stages in the kinematic world (small)."""
    cfg = compose_cfg(KINEMATIC)
    return cfg, learned_model(cfg, tmp_path_factory.mktemp("kinematic-model"))
