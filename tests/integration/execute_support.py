"""What the execution tests share: configs composed as the app does, a model learned by the
real collect and learn stages, scenario files and two scenes."""

from __future__ import annotations

import json
from pathlib import Path

from hydra import compose, initialize_config_module

from affexp.recording import Recorder
from affexp.stages.collect import collect
from affexp.stages.learn import learn
from affexp.tracking import Tracker

SMALL_SCAN = ["simulator.scanner.rows=90", "simulator.scanner.cols=90"]
#: The kinematic world's small model (tests/integration/conftest.py's ``kinematic``).
KINEMATIC = ["simulator=kinematic", *SMALL_SCAN, "collect.settings=150", "collect.workers=1", "collect.chunk_size=50",
             "collect.record_interactions=0", "planner.max_depth=3"]


def compose_cfg(overrides: list[str]):
    # The DART plugin's configs are added explicitly: the search-path plugin that adds them
    # for the app is found by scanning hydra_plugins, which editable installs may hide.
    with initialize_config_module("affexp.conf", version_base="1.3"):
        return compose("config", overrides=["hydra.searchpath=[pkg://affexp_dart.conf]", *overrides])


def collected(cfg, root: Path):
    """The collect stage's dataset for ``cfg`` (in ``root/collect``)."""
    return collect(cfg.collect, cfg.simulator, cfg.features, cfg.seed, root / "collect", tracker=Tracker.disabled(),
                   recorder=Recorder.disabled(), progress=False)


def fitted(cfg, dataset, root: Path):
    """The learn stage's model of ``dataset`` with ``cfg``'s learning settings (in ``root/learn``)."""
    return learn(dataset, cfg.learn, cfg.clusterer, cfg.classifier, cfg.seed, root / "learn",
                 tracker=Tracker.disabled(), effect_predictor_cfg=cfg.effect_predictor)


def learned_model(cfg, root: Path):
    return fitted(cfg, collected(cfg, root), root)


def scenario_file(tmp_path: Path, scenarios: list[dict]) -> str:
    p = tmp_path / "scenarios.json"
    p.write_text(json.dumps({"scenarios": scenarios}))
    return str(p)


CLEAR = {"objects": []}
CENTRED_BOX = {"objects": [{"shape": "box", "size": [0.15, 0.15, 0.15], "position": [0.34, 0.0], "mass": 6.0}]}
