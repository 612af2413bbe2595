"""Value types passed between stages and plugins.

Conventions shared by every simulator and every stage:

* World frame: the robot starts at the origin facing +x; +y is to its left; +z is up.
  Lengths are metres, angles radians, masses kilograms, forces newtons.
* A range image has row 0 at the *highest* elevation and column 0 at the *leftmost*
  azimuth (+90 deg), so it reads like a picture taken by the robot: the floor just in front
  of the robot is in the bottom rows, the middle columns are straight ahead, and after a
  ``turn-left`` objects move to the right in the image (as in the thesis' figures 6.3-6.4).
* A ray with no return within ``max_range`` reads exactly ``max_range``.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from affexp.errors import ConfigError

#: The robot's five atomic actions (thesis section 5.5), in the canonical order.
ACTIONS: tuple[str, ...] = ("move-forward", "turn-left", "turn-right", "lift", "drop")

SHAPES: tuple[str, ...] = ("box", "sphere")


@dataclass(frozen=True)
class SceneObject:
    """One rigid object.

    ``size`` is ``(length_x, width_y, height_z)`` for a box and ``(diameter,)`` for a
    sphere. ``position`` is the centre ``(x, y)``; the object rests on the floor unless
    ``z`` is given (then it is the centre height). ``yaw`` rotates a box about +z.
    """

    shape: str
    size: tuple[float, ...]
    position: tuple[float, float]
    yaw: float = 0.0
    mass: float = 1.0
    z: float | None = None

    def __post_init__(self) -> None:
        if self.shape not in SHAPES:
            raise ConfigError(f"unknown object shape {self.shape!r}; choose one of {', '.join(SHAPES)}")
        want = 3 if self.shape == "box" else 1
        if len(self.size) != want:
            raise ConfigError(f"a {self.shape} needs {want} size value(s), got {list(self.size)}")
        if any(not math.isfinite(s) or s <= 0 for s in self.size):
            raise ConfigError(f"object sizes must be positive, got {list(self.size)} for a {self.shape}")
        if self.mass <= 0 or not math.isfinite(self.mass):
            raise ConfigError(f"object mass must be positive, got {self.mass}")
        if len(self.position) != 2:
            raise ConfigError(f"object position is (x, y), got {list(self.position)}")
        if not all(math.isfinite(v) for v in (*self.position, self.yaw, *(() if self.z is None else (self.z,)))):
            raise ConfigError(f"object position, yaw and z must be finite numbers, got position "
                              f"{list(self.position)}, yaw {self.yaw}, z {self.z}")
        object.__setattr__(self, "size", tuple(float(s) for s in self.size))
        object.__setattr__(self, "position", tuple(float(p) for p in self.position))

    @property
    def height(self) -> float:
        return self.size[2] if self.shape == "box" else self.size[0]

    @property
    def footprint_radius(self) -> float:
        """Radius of a circle on the floor that contains the object's footprint."""
        if self.shape == "sphere":
            return self.size[0] / 2
        return 0.5 * math.hypot(self.size[0], self.size[1])

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["size"] = list(self.size)
        d["position"] = list(self.position)
        if d["z"] is None:
            del d["z"]
        return d

    @classmethod
    def from_dict(cls, d: Any, where: str = "object") -> "SceneObject":
        """From plain data, every field type-checked: a :class:`ConfigError` names the field
        (``where.size``) and what it must be."""
        if not isinstance(d, dict):
            raise ConfigError(f"{where} must be a mapping with shape, size and position, got {_shown(d)}")
        known = {"shape", "size", "position", "yaw", "mass", "z"}
        extra = set(d) - known
        if extra:
            raise ConfigError(f"{where} has unknown object key(s) {sorted(map(str, extra))}; known: {sorted(known)}")
        missing = [k for k in ("shape", "size", "position") if k not in d]
        if missing:
            raise ConfigError(f"{where} is missing {', '.join(missing)} (an object needs shape, size and position)")
        if not isinstance(d["shape"], str):
            raise ConfigError(f"{where}.shape must be one of {', '.join(SHAPES)}, got {_shown(d['shape'])}")
        try:
            return cls(shape=d["shape"], size=_numbers(d["size"], f"{where}.size"),
                       position=_numbers(d["position"], f"{where}.position"),
                       yaw=_number(d.get("yaw", 0.0), f"{where}.yaw"), mass=_number(d.get("mass", 1.0), f"{where}.mass"),
                       z=None if d.get("z") is None else _number(d["z"], f"{where}.z"))
        except ConfigError as exc:
            text = str(exc)
            raise ConfigError(text if text.startswith(where) else f"{where}: {text}") from None


@dataclass(frozen=True)
class Scene:
    """A setting the simulator can build and reset to exactly.

    ``crane_load`` is a box already hanging from the magnet at the start (so that ``drop``
    has something to do); its ``position`` is ignored.
    """

    objects: tuple[SceneObject, ...] = ()
    crane_load: SceneObject | None = None

    def to_dict(self) -> dict[str, Any]:
        return {
            "objects": [o.to_dict() for o in self.objects],
            "crane_load": None if self.crane_load is None else self.crane_load.to_dict(),
        }

    @classmethod
    def from_dict(cls, d: Any, where: str = "scene") -> "Scene":
        if not isinstance(d, dict):
            raise ConfigError(f"{where} must be a mapping with objects (and crane_load), got {_shown(d)}")
        extra = set(d) - {"objects", "crane_load"}
        if extra:
            raise ConfigError(f"{where} has unknown scene key(s) {sorted(map(str, extra))}; "
                              f"known: ['crane_load', 'objects']")
        objects, load = d.get("objects") or [], d.get("crane_load")
        if not isinstance(objects, list):
            raise ConfigError(f"{where}.objects must be a list of objects, got {_shown(objects)}")
        return cls(
            objects=tuple(SceneObject.from_dict(o, f"{where}.objects[{i}]") for i, o in enumerate(objects)),
            crane_load=None if load is None else SceneObject.from_dict(load, f"{where}.crane_load"),
        )

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), sort_keys=True)

    @classmethod
    def load(cls, path: str | Path) -> "Scene":
        import yaml

        return cls.from_dict(yaml.safe_load(Path(path).read_text()))


def _shown(value: Any, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _number(value: Any, where: str) -> float:
    """A finite number (not a boolean, not text): YAML's ``.nan``, ``true`` or ``"1"`` are refused."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{where} must be a number, got {_shown(value)}")
    try:
        number = float(value)
    except OverflowError:
        raise ConfigError(f"{where} must be a finite number, got {_shown(value)}") from None
    if not math.isfinite(number):
        raise ConfigError(f"{where} must be a finite number, got {value}")
    return number


def _numbers(value: Any, where: str) -> tuple[float, ...]:
    if not isinstance(value, (list, tuple)):
        raise ConfigError(f"{where} must be a list of numbers, got {_shown(value)}")
    return tuple(_number(v, f"{where}[{i}]") for i, v in enumerate(value))


@dataclass(frozen=True)
class Observation:
    """Raw sensor data at one instant.

    ``ranges`` is the range image (``H x W``, metres, ``max_range`` for no return), taken
    along the ray directions given by ``elevation`` (``H``, radians, decreasing: row 0 is
    the highest) and ``azimuth`` (``W``, radians, decreasing: column 0 is the leftmost).
    ``scanner_origin`` is the scanner's position in the robot frame, so a pixel's point in
    the robot frame is ``origin + r * (cos el cos az, cos el sin az, sin el)``.
    ``translation`` and ``rotation`` are the encoder readings accumulated since the scene
    was built: the mean wheel travel (metres) and the heading change implied by the
    wheel difference (radians, positive = left). ``tension`` is the rope load (newtons).
    """

    ranges: np.ndarray
    elevation: np.ndarray
    azimuth: np.ndarray
    max_range: float
    translation: float
    rotation: float
    tension: float
    scanner_origin: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def ray_directions(self) -> np.ndarray:
        """Unit ray directions in the robot frame, shape ``H x W x 3``."""
        el = self.elevation[:, None]
        az = self.azimuth[None, :]
        return np.stack(
            np.broadcast_arrays(np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)),
            axis=-1,
        )

    def points(self) -> np.ndarray:
        """Scanned points in the robot frame, shape ``H x W x 3``."""
        return np.asarray(self.scanner_origin) + self.ranges[..., None] * self.ray_directions()


@dataclass(frozen=True)
class ObjectState:
    """Ground-truth pose of one object; ``quaternion`` is ``(w, x, y, z)``."""

    shape: str
    size: tuple[float, ...]
    position: tuple[float, float, float]
    quaternion: tuple[float, float, float, float]

    @property
    def yaw(self) -> float:
        w, x, y, z = self.quaternion
        return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


@dataclass(frozen=True)
class GroundTruth:
    """What really happened, read from the simulator rather than from the sensors.

    ``held`` is the index into ``objects`` of the object the magnet holds, or None.
    ``touched`` says whether the robot body touched an object during the last action.
    ``unstable`` flags a physics blow-up (NaN, exploding velocity, object left the world);
    ``unstable_reason`` says which. An unstable outcome is never a normal result.
    """

    robot_pose: tuple[float, float, float]
    objects: tuple[ObjectState, ...]
    held: int | None = None
    touched: bool = False
    unstable: bool = False
    unstable_reason: str = ""
    sim_time: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return {
            "robot": {"x": self.robot_pose[0], "y": self.robot_pose[1], "yaw": self.robot_pose[2]},
            "objects": [
                {"shape": o.shape, "size": list(o.size), "position": list(o.position),
                 "quaternion": list(o.quaternion), "yaw": o.yaw}
                for o in self.objects
            ],
            "held": self.held,
            "touched": self.touched,
            "unstable": self.unstable,
            "unstable_reason": self.unstable_reason,
        }


@dataclass(frozen=True)
class PlanStep:
    """One planned action with what the model predicted for it."""

    action: str
    effect_id: int
    predicted_entity: np.ndarray
    predicted_effect: np.ndarray


@dataclass(frozen=True)
class Plan:
    """A search result. ``steps`` is empty (and ``found`` False) when no plan was found."""

    found: bool
    steps: tuple[PlanStep, ...] = ()
    total_effect: np.ndarray | None = None
    goal_distance: float = math.inf
    nodes_expanded: int = 0
    seconds: float = 0.0
    stats: dict[str, Any] = field(default_factory=dict)

    @property
    def actions(self) -> list[str]:
        return [s.action for s in self.steps]

    @property
    def effect_ids(self) -> list[int]:
        return [s.effect_id for s in self.steps]
