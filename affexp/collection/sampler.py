"""Random interaction settings (thesis 6.1), and how a sampler is chosen.

A sampler is a component of the ``affexp.samplers`` entry-point group, selected by the
``collect.sampler`` node's ``name`` (Hydra group ``collect/sampler``), with a
``sample(rng) -> Scene`` method and a ``max_resample`` attribute. ``single_object`` (here)
puts one object in front of the robot, or none, as the thesis does; ``coverage``
(:mod:`affexp.collection.coverage`) also places objects where the robot's actions meet
them. Every choice and range comes from the config node (see ``conf/collect/sampler/``
for why each value was chosen); the randomness comes from a generator the caller seeds
per setting (:func:`setting_streams`), so a setting is a pure function of ``(seed,
setting index)`` and no amount of parallelism or resuming can change it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from affexp.errors import ConfigError
from affexp.simulators.behaviours import check_sequences
from affexp.types import Scene, SceneObject


def _range(value: Any, what: str, positive: bool = False) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ConfigError(f"collect.sampler.{what} must be a [low, high] pair, got {value!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
        raise ConfigError(f"collect.sampler.{what} must be a finite [low, high] with low <= high, got {value!r}")
    if positive and lo <= 0:
        raise ConfigError(f"collect.sampler.{what} must be positive, got {value!r}")
    return lo, hi


@dataclass(frozen=True)
class Area:
    """A rectangle of object centres in the robot frame (x forward, y left), metres."""

    x: tuple[float, float]
    y: tuple[float, float]
    yaw_deg: tuple[float, float]

    @classmethod
    def from_config(cls, d: Mapping[str, Any], what: str) -> "Area":
        extra, missing = set(d) - {"x", "y", "yaw_deg"}, {"x", "y", "yaw_deg"} - set(d)
        if extra or missing:
            raise ConfigError(f"collect.sampler.{what} needs exactly the keys x, y, yaw_deg; "
                              f"got {sorted(d)}")
        return cls(_range(d["x"], f"{what}.x"), _range(d["y"], f"{what}.y"), _range(d["yaw_deg"], f"{what}.yaw_deg"))

    def sample(self, rng: np.random.Generator) -> tuple[float, float, float]:
        """``(x, y, yaw)``, yaw in radians."""
        return (float(rng.uniform(*self.x)), float(rng.uniform(*self.y)),
                math.radians(float(rng.uniform(*self.yaw_deg))))


@dataclass(frozen=True)
class SamplerConfig:
    """The ``collect.sampler`` node, checked. Probabilities of box/sphere/empty sum to 1."""

    p_box: float
    p_sphere: float
    p_empty: float
    p_under_magnet: float
    p_crane_loaded: float
    area: Area
    magnet_zone: Area
    box_size: tuple[tuple[float, float], tuple[float, float], tuple[float, float]]
    box_mass: tuple[float, float]
    sphere_diameter: tuple[float, float]
    sphere_mass: tuple[float, float]
    load_size: tuple[tuple[float, float], tuple[float, float], tuple[float, float]]
    load_mass: tuple[float, float]
    max_resample: int
    #: Sequence behaviours tried in every setting after the atomic actions (affexp.simulators.behaviours).
    sequences: tuple[str, ...] = ()

    @classmethod
    def from_config(cls, d: Mapping[str, Any]) -> "SamplerConfig":
        d = {k: v for k, v in dict(d).items() if k != "name"}
        known = {"p_box", "p_sphere", "p_empty", "p_under_magnet", "p_crane_loaded", "area", "magnet_zone",
                 "box", "sphere", "crane_load", "max_resample"}
        optional = {"sequences"}
        missing, extra = known - set(d), set(d) - known - optional
        if extra:
            raise ConfigError(f"unknown key(s) {sorted(extra)} in collect.sampler; known: {sorted(known | optional)}")
        if missing:
            raise ConfigError(f"collect.sampler is missing {sorted(missing)}; see conf/collect/default.yaml")
        probs = {k: float(d[k]) for k in ("p_box", "p_sphere", "p_empty", "p_under_magnet", "p_crane_loaded")}
        for k, p in probs.items():
            if not 0.0 <= p <= 1.0:
                raise ConfigError(f"collect.sampler.{k} must be in [0, 1], got {p}")
        total = probs["p_box"] + probs["p_sphere"] + probs["p_empty"]
        if abs(total - 1.0) > 1e-9:
            raise ConfigError(f"collect.sampler.p_box + p_sphere + p_empty must be 1, got {total:g}")
        if int(d["max_resample"]) < 0:
            raise ConfigError(f"collect.sampler.max_resample must be >= 0, got {d['max_resample']}")

        def sizes(node: Mapping[str, Any], what: str) -> tuple[tuple[float, float], ...]:
            return tuple(_range(node["size"][k], f"{what}.size.{k}", positive=True) for k in ("x", "y", "z"))

        return cls(
            **probs,
            area=Area.from_config(d["area"], "area"),
            magnet_zone=Area.from_config(d["magnet_zone"], "magnet_zone"),
            box_size=sizes(d["box"], "box"),  # type: ignore[arg-type]
            box_mass=_range(d["box"]["mass"], "box.mass", positive=True),
            sphere_diameter=_range(d["sphere"]["diameter"], "sphere.diameter", positive=True),
            sphere_mass=_range(d["sphere"]["mass"], "sphere.mass", positive=True),
            load_size=sizes(d["crane_load"], "crane_load"),  # type: ignore[arg-type]
            load_mass=_range(d["crane_load"]["mass"], "crane_load.mass", positive=True),
            max_resample=int(d["max_resample"]),
            sequences=check_sequences(d.get("sequences") or (), "collect.sampler.sequences"),
        )

    def to_dict(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def sample(self, rng: np.random.Generator) -> Scene:
        return _single_object(rng, self)


def single_object(**params: Any) -> SamplerConfig:
    """The registered factory (``collect/sampler=single_object``)."""
    return SamplerConfig.from_config(params)


def build_sampler(node: Mapping[str, Any] | Any) -> Any:
    """The sampler a ``collect.sampler`` node selects by ``name`` (``single_object`` when it has none)."""
    from affexp import registry

    d = dict(node)
    return registry.build("sampler", {"name": "single_object", **d})


def sample_scene(rng: np.random.Generator, sampler: Any) -> Scene:
    """One setting from ``sampler`` (any sampler component)."""
    return sampler.sample(rng)


def _single_object(rng: np.random.Generator, cfg: SamplerConfig) -> Scene:
    """One setting. The draws happen in a fixed order, whatever their outcome, so the
    ``k``-th scene from a generator depends only on the generator's state."""
    u_shape, u_zone, u_load = rng.random(3)
    free = cfg.area.sample(rng)
    zone = cfg.magnet_zone.sample(rng)
    box = tuple(float(rng.uniform(*r)) for r in cfg.box_size)
    box_mass = float(rng.uniform(*cfg.box_mass))
    diameter = float(rng.uniform(*cfg.sphere_diameter))
    sphere_mass = float(rng.uniform(*cfg.sphere_mass))
    load = tuple(float(rng.uniform(*r)) for r in cfg.load_size)
    load_mass = float(rng.uniform(*cfg.load_mass))

    objects: tuple[SceneObject, ...] = ()
    if u_shape < cfg.p_box:
        x, y, yaw = zone if u_zone < cfg.p_under_magnet else free
        objects = (SceneObject("box", box, (x, y), yaw=yaw, mass=box_mass),)
    elif u_shape < cfg.p_box + cfg.p_sphere:
        objects = (SceneObject("sphere", (diameter,), free[:2], mass=sphere_mass),)
    crane_load = None
    if u_load < cfg.p_crane_loaded:
        # The magnet holds the load by its top face, square to the arm (position ignored).
        crane_load = SceneObject("box", load, (0.0, 0.0), yaw=0.0, mass=load_mass)
    return Scene(objects=objects, crane_load=crane_load)


def setting_streams(seed: int, index: int) -> tuple[np.random.Generator, int]:
    """The scene generator and the simulator seed of setting ``index``.

    Both derive from ``SeedSequence(seed, spawn_key=(index, ...))``: independent streams
    per setting, fixed by ``(seed, index)`` alone. The simulator seed is kept below 2**31
    because physics engines often take a signed 32-bit seed.
    """
    scene_rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(index, 0)))
    sim_seed = int(np.random.SeedSequence(seed, spawn_key=(index, 1)).generate_state(1, np.uint32)[0]) & 0x7FFFFFFF
    return scene_rng, sim_seed
