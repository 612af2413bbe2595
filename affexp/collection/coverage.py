"""``collect/sampler=coverage``: interaction settings that cover what planning will ask about.

The thesis' settings hold one object anywhere in a 1.2 x 1.2 m square (6.1), and its 7.7
names the cost: "the majority of the interactions were not interesting ... an object could
actually be lifted in very few interactions", and "the interactions should also include
environments with multiple objects". A planner chains predictions, so what matters is that
the entities it *predicts* - a box under the magnet after a move, a box beside the robot
with a load on the crane - were met as real starting points often enough. This sampler
draws each setting as:

* 0, 1 or 2 objects (``n_objects`` shares), each a box or a sphere (``p_box``);
* each object placed (``placement`` shares) anywhere in the thesis' area, right under the
  magnet, or where one action (a move forward or a turn) would bring it under the magnet -
  at most one object per spot near the robot;
* a box hanging from the crane with ``p_crane_loaded``; with a load, the first object goes
  under the magnet with ``loaded_under_magnet`` (so dropping meets boxes, spheres and the
  floor alike).

``turn_clearance``: an object placed where a bare turn brings it under the magnet stands
outside the circle the body's corners sweep in the turn (:func:`placement.body_radius`),
its nearest point ``TURN_GAP`` beyond it, so the magnet meets it 1-4 cm in from its near
side. Without it the object sits where the magnet is, 10 cm ahead of the front face: at
the start most boxes there overlap the body's front corner, the setting is drawn again,
and a turn brought a box under the magnet in 3-5 of 1 000 settings (seed 0's data). Off
(the default), the draws are those of a sampler without the key.

``sequences`` (sequence behaviours such as ``turn-left+move-forward``,
:mod:`affexp.simulators.behaviours`) are tried in every setting after the atomic actions,
and the ``one_action`` placement then also puts objects where one of them would bring the
object under the magnet (where its moves and turns end: ``move-forward+lift`` places it
where a move forward brings it under the magnet, for the lift to find). With none (the
default) the draws are exactly those of a sampler without the key.

Sizes, masses and the area are the same ranges as ``single_object`` (the world does not
change, only where the robot tries its actions). Like every sampler it is a pure function
of the generator it is given (draws in a fixed order, whatever their outcome).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from affexp.collection.sampler import Area, _range
from affexp.errors import ConfigError
from affexp.simulators import placement
from affexp.simulators.behaviours import atomic, check_sequences
from affexp.simulators.spec import RobotSpec
from affexp.types import Scene, SceneObject

PLACEMENTS: tuple[str, ...] = ("area", "magnet", "one_action")
#: Where "one action" starts from: the nominal pose the action would end in, undone.
_ONE_ACTION = ("move-forward", "turn-left", "turn-right")
#: ``turn_clearance``: how far (m) an object placed for a bare turn keeps from the circle the
#: body's corners sweep. DART attaches a box when the magnet's axis is 2 cm inside its top
#: face (``attach_margin``); with 5 mm the axis is at least 2.5 cm inside for 78 % of the
#: sizes and yaws drawn (1.3 cm at worst), and 45 of 46 such boxes were lifted in DART.
TURN_GAP = 0.005


def _shares(d: Any, keys: tuple[str, ...], what: str) -> np.ndarray:
    if not isinstance(d, Mapping) or set(d) != set(keys):
        raise ConfigError(f"collect.sampler.{what} needs exactly the keys {list(keys)}, got {d!r}")
    p = np.array([float(d[k]) for k in keys])
    if (p < 0).any() or not math.isclose(p.sum(), 1.0, abs_tol=1e-9):
        raise ConfigError(f"collect.sampler.{what} shares must be >= 0 and sum to 1, got {dict(d)}")
    return p


def _flag(d: Mapping[str, Any], key: str) -> bool:
    v = d.get(key, False)
    if not isinstance(v, bool):
        raise ConfigError(f"collect.sampler.{key} must be true or false, got {v!r}")
    return v


def _prob(d: Mapping[str, Any], key: str) -> float:
    p = float(d[key])
    if not 0.0 <= p <= 1.0:
        raise ConfigError(f"collect.sampler.{key} must be in [0, 1], got {p}")
    return p


@dataclass(frozen=True)
class CoverageSampler:
    """The ``coverage`` settings (see the module docstring and ``conf/collect/sampler/coverage.yaml``)."""

    n_objects: tuple[float, float, float]
    p_box: float
    placement: tuple[float, float, float]
    p_crane_loaded: float
    loaded_under_magnet: float
    magnet_yaw_deg: float
    area: Area
    box_size: tuple[tuple[float, float], ...]
    box_mass: tuple[float, float]
    sphere_diameter: tuple[float, float]
    sphere_mass: tuple[float, float]
    load_size: tuple[tuple[float, float], ...]
    load_mass: tuple[float, float]
    max_resample: int
    sequences: tuple[str, ...] = ()
    turn_clearance: bool = False
    robot: RobotSpec = RobotSpec()

    @classmethod
    def from_config(cls, d: Mapping[str, Any]) -> "CoverageSampler":
        d = {k: v for k, v in dict(d).items() if k != "name"}
        known = {"n_objects", "p_box", "placement", "p_crane_loaded", "loaded_under_magnet", "magnet_yaw_deg",
                 "area", "box", "sphere", "crane_load", "max_resample"}
        optional = {"sequences", "turn_clearance"}
        extra, missing = set(d) - known - optional, known - set(d)
        if extra or missing:
            raise ConfigError(f"collect.sampler (coverage): unknown key(s) {sorted(extra)}, missing {sorted(missing)}; "
                              f"see conf/collect/sampler/coverage.yaml")

        def sizes(node: Mapping[str, Any], what: str) -> tuple[tuple[float, float], ...]:
            return tuple(_range(node["size"][k], f"{what}.size.{k}", positive=True) for k in ("x", "y", "z"))

        if int(d["max_resample"]) < 0:
            raise ConfigError(f"collect.sampler.max_resample must be >= 0, got {d['max_resample']}")
        return cls(
            n_objects=tuple(_shares(d["n_objects"], ("none", "one", "two"), "n_objects")),  # type: ignore[arg-type]
            p_box=_prob(d, "p_box"),
            placement=tuple(_shares(d["placement"], PLACEMENTS, "placement")),  # type: ignore[arg-type]
            p_crane_loaded=_prob(d, "p_crane_loaded"),
            loaded_under_magnet=_prob(d, "loaded_under_magnet"),
            magnet_yaw_deg=float(d["magnet_yaw_deg"]),
            area=Area.from_config(d["area"], "area"),
            box_size=sizes(d["box"], "box"),
            box_mass=_range(d["box"]["mass"], "box.mass", positive=True),
            sphere_diameter=_range(d["sphere"]["diameter"], "sphere.diameter", positive=True),
            sphere_mass=_range(d["sphere"]["mass"], "sphere.mass", positive=True),
            load_size=sizes(d["crane_load"], "crane_load"),
            load_mass=_range(d["crane_load"]["mass"], "crane_load.mass", positive=True),
            max_resample=int(d["max_resample"]),
            sequences=check_sequences(d.get("sequences") or (), "collect.sampler.sequences"),
            turn_clearance=_flag(d, "turn_clearance"),
        )

    def to_dict(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name != "robot"}

    # ------------------------------------------------------------ drawing
    def _object(self, rng: np.random.Generator, where: str) -> SceneObject:
        """One object; every draw happens whatever the outcome (fixed order)."""
        u_shape = rng.random()
        size = tuple(float(rng.uniform(*r)) for r in self.box_size)
        box_mass = float(rng.uniform(*self.box_mass))
        diameter = float(rng.uniform(*self.sphere_diameter))
        sphere_mass = float(rng.uniform(*self.sphere_mass))
        x, y, free_yaw = self.area.sample(rng)
        rel_yaw = math.radians(float(rng.uniform(-self.magnet_yaw_deg, self.magnet_yaw_deg)))
        along, lateral = float(rng.uniform(0.0, 0.02)), float(rng.uniform(-0.015, 0.015))
        starts = _ONE_ACTION + self.sequences
        which = starts[int(rng.integers(len(starts)))]
        box = u_shape < self.p_box
        if where == "area":
            return SceneObject("box", size, (x, y), yaw=free_yaw, mass=box_mass) if box \
                else SceneObject("sphere", (diameter,), (x, y), mass=sphere_mass)
        pose = placement.START if where == "magnet" else placement.poses(atomic(which), self.robot)[-1]
        half = placement.half_extent(size[0], size[1], rel_yaw) if box else diameter / 2
        min_centre = 0.0
        if self.turn_clearance and where == "one_action" and which in ("turn-left", "turn-right"):
            radius = placement.body_radius(self.robot) + TURN_GAP
            min_centre = placement.clear_of_circle(radius, size[0] / 2, size[1] / 2, rel_yaw) if box \
                else placement.clear_of_circle(radius, diameter / 2)
            along = 0.0   # already pushed out: the magnet ends 1-4 cm inside the near side
        at = placement.under_magnet(pose, self.robot, half, along, lateral, min_centre=min_centre)
        return SceneObject("box", size, at, yaw=pose[2] + rel_yaw, mass=box_mass) if box \
            else SceneObject("sphere", (diameter,), at, mass=sphere_mass)

    def sample(self, rng: np.random.Generator) -> Scene:
        u_count, u_load, u_first = rng.random(3)
        wheres = [PLACEMENTS[int(rng.choice(len(PLACEMENTS), p=self.placement))] for _ in range(2)]
        load_size = tuple(float(rng.uniform(*r)) for r in self.load_size)
        load_mass = float(rng.uniform(*self.load_mass))
        count = int(np.searchsorted(np.cumsum(self.n_objects), u_count, side="right"))
        loaded = u_load < self.p_crane_loaded
        if loaded and count and u_first < self.loaded_under_magnet:
            wheres[0] = "magnet"
        if count == 2 and wheres[1] != "area" and wheres[1] == wheres[0]:
            wheres[1] = "area"   # one object per spot near the robot
        objects = tuple(self._object(rng, wheres[i]) for i in range(2))[:min(count, 2)]
        load = SceneObject("box", load_size, (0.0, 0.0), mass=load_mass) if loaded else None
        return Scene(objects=objects, crane_load=load)


def coverage(**params: Any) -> CoverageSampler:
    """The registered factory (``collect/sampler=coverage``)."""
    return CoverageSampler.from_config(params)
