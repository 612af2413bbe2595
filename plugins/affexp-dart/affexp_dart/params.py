"""The ``physics`` node of ``simulator/dart.yaml`` as typed, validated values.

Fields have no defaults on purpose: the packaged YAML is the one place the numbers live
(:func:`affexp_dart.conf.default_config`), and a user's config is merged over it key by
key, so a typo is an error rather than a silently ignored key.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, fields
from typing import Any

from affexp.errors import ConfigError


def _build(cls: type, values: dict[str, Any], where: str) -> Any:
    known = {f.name for f in fields(cls)}
    given = set(values)
    if given - known:
        raise ConfigError(f"unknown key(s) {sorted(given - known)} in {where}; known: {sorted(known)}")
    if known - given:
        raise ConfigError(f"missing key(s) {sorted(known - given)} in {where}; see affexp_dart/conf/simulator/dart.yaml")
    return cls(**values)


def merge(base: dict[str, Any], override: dict[str, Any] | None, where: str = "simulator") -> dict[str, Any]:
    """``base`` updated by ``override`` recursively; a key unknown to ``base`` is an error."""
    out = copy.deepcopy(base)
    for key, value in (override or {}).items():
        if key not in out:
            raise ConfigError(f"unknown key {key!r} in {where}; known: {sorted(out)}")
        if isinstance(out[key], dict) and isinstance(value, dict) and out[key]:
            out[key] = merge(out[key], value, f"{where}.{key}")
        else:
            out[key] = copy.deepcopy(value)
    return out


@dataclass(frozen=True)
class Friction:
    floor: float
    wheel: float
    caster: float
    body: float
    object: float
    magnet: float


@dataclass(frozen=True)
class Drive:
    wheel_radius: float
    wheel_mass: float
    track: float
    clearance: float
    caster_radius: float
    caster_mass: float
    caster_x: float
    wheel_torque: float
    speed: float
    turn_wheel_speed: float
    accel: float
    heading_gain: float
    slow_down: float
    min_speed: float
    move_time_limit: float
    turn_time_limit: float
    stall_time: float
    stall_distance: float
    stop_tolerance: float


@dataclass(frozen=True)
class Crane:
    magnet_size: tuple[float, float, float]
    magnet_mass: float
    lower_speed: float
    raise_speed: float
    accel: float
    stop_tolerance: float
    lift_force: float
    push_force: float
    touch_ratio: float
    slack: float
    attach_margin: float
    attach_tilt_deg: float
    attach_gap: float
    time_limit: float
    hold_gain: float


@dataclass(frozen=True)
class Stability:
    max_linear_speed: float
    max_angular_speed: float
    max_tilt_deg: float
    check_every: int


@dataclass(frozen=True)
class Physics:
    time_step: float
    gravity: float
    detector: str
    settle_time: float
    reset_settle_time: float
    world_half_extent: float
    rolling_time: float
    friction: Friction
    drive: Drive
    crane: Crane
    stability: Stability

    @classmethod
    def from_config(cls, values: dict[str, Any]) -> "Physics":
        values = dict(values)
        subs = {"friction": Friction, "drive": Drive, "crane": Crane, "stability": Stability}
        for key, sub in subs.items():
            if not isinstance(values.get(key), dict):
                raise ConfigError(f"physics.{key} must be a mapping; see affexp_dart/conf/simulator/dart.yaml")
            values[key] = _build(sub, values[key], f"physics.{key}")
        crane = values["crane"]
        if len(crane.magnet_size) != 3:
            raise ConfigError(f"physics.crane.magnet_size is (x, y, z), got {list(crane.magnet_size)}")
        values["crane"] = Crane(**{**crane.__dict__, "magnet_size": tuple(float(v) for v in crane.magnet_size)})
        physics = _build(cls, values, "physics")
        physics._check()
        return physics

    def _check(self) -> None:
        if self.detector not in ("ode", "dart", "bullet", "fcl"):
            raise ConfigError(f"physics.detector must be ode, dart, bullet or fcl, got {self.detector!r}")
        positive = {
            "physics.time_step": self.time_step,
            "physics.world_half_extent": self.world_half_extent,
            "physics.rolling_time": self.rolling_time,
            "physics.drive.wheel_radius": self.drive.wheel_radius,
            "physics.drive.wheel_torque": self.drive.wheel_torque,
            "physics.drive.speed": self.drive.speed,
            "physics.drive.turn_wheel_speed": self.drive.turn_wheel_speed,
            "physics.drive.accel": self.drive.accel,
            "physics.crane.magnet_mass": self.crane.magnet_mass,
            "physics.crane.lift_force": self.crane.lift_force,
            "physics.crane.lower_speed": self.crane.lower_speed,
            "physics.crane.raise_speed": self.crane.raise_speed,
            "physics.stability.check_every": self.stability.check_every,
        }
        for name, value in positive.items():
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ConfigError(f"{name} must be a positive number, got {value!r}")
        if not 0 < self.crane.touch_ratio < 1:
            raise ConfigError(f"physics.crane.touch_ratio must be in (0, 1), got {self.crane.touch_ratio}")
        # Easing the rope down at a lowers the hanging tension to (1 - a/g) of the weight;
        # it must stay above touch_ratio or lowering would stop at once.
        if not 0 < self.crane.accel < (1 - self.crane.touch_ratio) * self.gravity:
            raise ConfigError(f"physics.crane.accel must be in (0, (1 - touch_ratio) * gravity) = "
                              f"(0, {(1 - self.crane.touch_ratio) * self.gravity:.3g}), got {self.crane.accel}")

    def steps(self, seconds: float) -> int:
        """Whole physics steps covering ``seconds``."""
        return max(1, int(math.ceil(seconds / self.time_step - 1e-9)))
