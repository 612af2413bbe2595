"""The plugin's Hydra config: found through affexp's search path, composable, buildable."""

from __future__ import annotations

import pytest
from hydra import compose, initialize_config_module
from hydra.core.config_search_path import ConfigSearchPath
from omegaconf import OmegaConf

from affexp import registry
from affexp.errors import ConfigError
from affexp.simulators.spec import RobotSpec, ScannerSpec
from affexp.types import Scene
from affexp_dart.conf import default_config
from affexp_dart.simulator import DartSimulator

pytestmark = pytest.mark.dart


def test_affexp_search_path_plugin_adds_the_dart_conf():
    from hydra.core.plugins import Plugins
    from hydra.plugins.search_path_plugin import SearchPathPlugin

    from hydra._internal.config_search_path_impl import ConfigSearchPathImpl

    search_path: ConfigSearchPath = ConfigSearchPathImpl()
    search_path.append("main", "pkg://affexp.conf")
    plugins = [p for p in Plugins.instance().discover(SearchPathPlugin) if p.__module__.startswith("hydra_plugins.affexp")]
    if not plugins:   # editable installs can hide the hydra_plugins namespace from Hydra's scan
        from hydra_plugins.affexp_searchpath.affexp_searchpath import AffexpSearchPathPlugin
        plugins = [AffexpSearchPathPlugin]
    for plugin in plugins:
        plugin().manipulate_search_path(search_path)
    assert "pkg://affexp_dart.conf" in [e.path for e in search_path.get_path()]


def test_packaged_yaml_composes_and_overrides_like_any_hydra_config():
    with initialize_config_module(config_module="affexp_dart.conf", version_base=None):
        cfg = compose(config_name="simulator/dart", overrides=[
            "simulator.scanner.backend=analytic", "simulator.scanner.rows=12", "simulator.scanner.cols=16",
            "simulator.physics.drive.wheel_torque=0.4",
        ])
    node = OmegaConf.to_container(cfg.simulator, resolve=True)
    assert node["name"] == "dart"
    sim = registry.build("simulator", node)
    assert isinstance(sim, DartSimulator)
    assert sim.physics_params.drive.wheel_torque == 0.4
    sim.reset(Scene())
    assert sim.observe().ranges.shape == (12, 16)


def test_every_default_is_in_the_yaml_and_nothing_else():
    cfg = default_config()
    assert set(cfg) == {"scanner", "robot", "physics"}
    sim = DartSimulator(**cfg)   # the packaged values, passed explicitly, are accepted as they are
    assert sim.physics_params == DartSimulator().physics_params
    broken = {**cfg, "physics": {k: v for k, v in cfg["physics"].items() if k != "drive"}}
    merged = DartSimulator(physics=broken["physics"])   # a partial node is merged over the defaults
    assert merged.physics_params.drive == sim.physics_params.drive
    with pytest.raises(ConfigError, match="positive"):
        DartSimulator(physics={"time_step": -0.001}).physics_params


def test_shared_geometry_in_the_yaml_equals_spec_defaults():
    cfg = default_config()
    scanner = {k: v for k, v in cfg["scanner"].items() if k not in ("backend", "ray_detector")}
    assert ScannerSpec.from_config(scanner) == ScannerSpec()
    assert RobotSpec.from_config(cfg["robot"]) == RobotSpec()
