"""Robot and scanner geometry shared by every simulator.

Both the DART plugin and the built-in kinematic simulator take these as plain config
dicts (``scanner: {...}``, ``robot: {...}``), so that a feature computed in one world
means the same in the other. The defaults are chosen as follows (the thesis fixes the
robot's size and mass and the scanner's 180 deg horizontal field and 8 m range; the rest
is ours):

* The scanner sits at the front top of the body, 0.40 m above the floor, 0.20 m ahead of
  the body centre. Its vertical sweep runs from +60 deg (row 0) down to -80 deg: at -80 deg
  the rays reach the floor 7 cm ahead of the scanner, so a box under the magnet is seen in
  the lower-middle rows; +60 deg sees the load hanging from the raised magnet in the
  upper-middle rows (thesis 6.2.2, "a very close object appears in the upper grids").
  The empty world gives the floor in the bottom rows and no return (8 m) in the top rows.
* 180 x 180 rays (1 deg x 0.78 deg) instead of the thesis' 0.25 deg: six by six rays per
  grid cell is enough for 18-bin normal histograms, and 32 k rays per scan keep the
  5 000-instance collection within minutes.
* sigma = 0.25 cm Gaussian range noise, as MACSim adds (thesis 5.2).
* The magnet hangs 10 cm in front of the body's front face (thesis 5.2); raised, its
  underside is 0.60 m above the floor, so a lifted box hangs above scanner height.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np

from affexp.errors import ConfigError


def _from_mapping(cls: type, values: dict[str, Any] | None, what: str) -> Any:
    values = dict(values or {})
    known = {f.name for f in fields(cls)}
    extra = set(values) - known
    if extra:
        raise ConfigError(f"unknown {what} key(s) {sorted(extra)}; known: {sorted(known)}")
    return cls(**values)


#: The most rays a scan may have (1000 x 1000; the thesis' scanner has 180 x 180).
MAX_RAYS = 1_000_000


@dataclass(frozen=True)
class ScannerSpec:
    rows: int = 180
    cols: int = 180
    elevation_top_deg: float = 60.0
    elevation_bottom_deg: float = -80.0
    azimuth_left_deg: float = 90.0
    azimuth_right_deg: float = -90.0
    max_range: float = 8.0
    noise_sigma: float = 0.0025
    origin: tuple[float, float, float] = (0.20, 0.0, 0.40)

    def __post_init__(self) -> None:
        if any(isinstance(v, bool) or not isinstance(v, int) for v in (self.rows, self.cols)):
            raise ConfigError(f"scanner.rows and .cols must be integers, got {self.rows!r} x {self.cols!r}")
        if self.rows < 2 or self.cols < 2:
            raise ConfigError(f"scanner needs at least 2 x 2 rays, got {self.rows} x {self.cols}")
        if self.rows * self.cols > MAX_RAYS:  # every scan, stored twice per instance, is this big
            raise ConfigError(f"scanner has {self.rows} x {self.cols} rays, more than {MAX_RAYS}; the thesis' "
                              f"scanner has 180 x 180")
        if not self.max_range > 0:
            raise ConfigError(f"scanner.max_range must be positive, got {self.max_range}")
        if self.noise_sigma < 0:
            raise ConfigError(f"scanner.noise_sigma must be >= 0, got {self.noise_sigma}")
        object.__setattr__(self, "origin", tuple(float(v) for v in self.origin))

    @classmethod
    def from_config(cls, values: dict[str, Any] | None) -> "ScannerSpec":
        return _from_mapping(cls, values, "scanner")

    @classmethod
    def geometry_of(cls, values: Mapping[str, Any] | None) -> "ScannerSpec":
        """The geometry in a simulator's ``scanner`` config, ignoring the simulator's own keys
        (the DART plugin's ``backend``, ...): for readers of a job's config, not simulators."""
        known = {f.name for f in fields(cls)}
        return cls.from_config({k: v for k, v in (values or {}).items() if k in known} or None)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["origin"] = list(self.origin)
        return d

    @property
    def elevation(self) -> np.ndarray:
        """Row angles in radians, decreasing (row 0 is the highest)."""
        return np.deg2rad(np.linspace(self.elevation_top_deg, self.elevation_bottom_deg, self.rows))

    @property
    def azimuth(self) -> np.ndarray:
        """Column angles in radians, decreasing (column 0 is the leftmost)."""
        return np.deg2rad(np.linspace(self.azimuth_left_deg, self.azimuth_right_deg, self.cols))

    def directions(self) -> np.ndarray:
        """Unit ray directions in the robot frame, ``rows x cols x 3``."""
        el = self.elevation[:, None]
        az = self.azimuth[None, :]
        return np.stack(np.broadcast_arrays(np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)), axis=-1)


@dataclass(frozen=True)
class RobotSpec:
    """KURT3D's body (thesis 5.1) and the crane (thesis 5.2)."""

    length: float = 0.45
    width: float = 0.33
    height: float = 0.47
    mass: float = 22.6
    magnet_ahead: float = 0.10      # from the body's front face to the magnet's axis
    magnet_raised_z: float = 0.60   # underside of the magnet when the rope is up
    forward_distance: float = 0.40  # move-forward, thesis 5.5
    turn_angle_deg: float = 45.0    # turn-left / turn-right, thesis 5.5

    @classmethod
    def from_config(cls, values: dict[str, Any] | None) -> "RobotSpec":
        return _from_mapping(cls, values, "robot")

    @property
    def magnet_x(self) -> float:
        """Magnet axis in the robot frame (x forward from the body centre)."""
        return self.length / 2 + self.magnet_ahead

    @property
    def turn_angle(self) -> float:
        return math.radians(self.turn_angle_deg)
