"""Hydra config of the DART simulator (``simulator=dart``), shipped as package data.

affexp adds every ``affexp.hydra_conf`` entry point to Hydra's search path, so the file
``simulator/dart.yaml`` here is found as soon as the plugin is installed. The same file
is the single source of the simulator's default parameters: :func:`default_config`
reads it, so ``DartSimulator()`` built from Python and ``simulator=dart`` built from
Hydra start from identical numbers.
"""

from __future__ import annotations

from importlib import resources
from typing import Any

import yaml


def default_config() -> dict[str, Any]:
    """The packaged ``simulator/dart.yaml`` as a plain dict, without its ``name`` key."""
    text = resources.files(__name__).joinpath("simulator", "dart.yaml").read_text()
    cfg = yaml.safe_load(text)
    cfg.pop("name", None)
    return cfg
