"""What one setting of the interaction phase produces, in the exact form it is stored.

Two definitions live here and nowhere else, because every reader of a dataset relies on
them being the same as at collection time:

* :func:`stored_observation` - the raw sensor data as stored: ranges in whole millimetres
  (read back as float32 metres), encoders and tension in float64. Features are always
  computed from this form, so re-extracting features from the stored raw data with the
  same extractor reproduces the stored features bit for bit.

Why millimetres: the thesis' SICK LMS 200 reports integer millimetres in its 8 m mode, and
the simulated scanner's noise (sigma 2.5 mm) is 2.5 times the step, so rounding adds an
error of 0.29 mm (rms) to a noise of 2.5 mm. In exchange a range image compresses 4x
better than float32 (mostly noise in the low mantissa bits): 9 KB instead of 36 KB per
180 x 180 scan with blosc/zstd, which is what keeps a thesis-size dataset below 300 MB.
* :func:`effect_of` - ``effect = after - before``, computed on float32 feature vectors in
  float32 arithmetic.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from affexp.types import Observation, Scene

FEATURE_DTYPE = np.float32
RANGE_DTYPE = np.float32
#: Metres per stored range unit (1 mm), and the largest code of each storage dtype.
RANGE_STEP = 0.001
_RANGE_SCALE = np.float32(RANGE_STEP)


def range_code_dtype(max_range: float) -> np.dtype:
    """The unsigned integer dtype that holds ranges up to ``max_range`` metres in mm."""
    return np.dtype(np.uint16) if max_range / RANGE_STEP <= np.iinfo(np.uint16).max else np.dtype(np.uint32)


def range_codes(ranges: np.ndarray, dtype: np.dtype | type = np.uint32) -> np.ndarray:
    """Ranges (metres) as whole millimetres, clipped to ``dtype``'s range (no return = max)."""
    dtype = np.dtype(dtype)
    info = np.iinfo(dtype)
    r = np.asarray(ranges)
    # float32 arithmetic is exact enough below 2^16 mm (error < 0.01 mm before rounding)
    # and twice as fast; longer ranges need float64.
    work = np.float32 if dtype.itemsize <= 2 and r.dtype == np.float32 else np.float64
    mm = np.rint(np.multiply(r, work(1.0 / RANGE_STEP), dtype=work))
    if not np.isfinite(mm).all():
        mm = np.nan_to_num(mm, nan=info.max, posinf=info.max, neginf=0)
    return np.clip(mm, 0, info.max).astype(dtype)


def ranges_from_codes(codes: np.ndarray) -> np.ndarray:
    """Stored millimetre codes back to float32 metres (the one definition both ways use)."""
    return np.asarray(codes).astype(RANGE_DTYPE) * _RANGE_SCALE


def stored_observation(obs: Observation) -> Observation:
    """``obs`` as it is stored: ranges rounded to mm (float32 metres), float64 angles,
    plain-float readings. Idempotent: a stored observation stores unchanged."""
    return Observation(
        ranges=np.ascontiguousarray(ranges_from_codes(range_codes(obs.ranges, range_code_dtype(obs.max_range)))),
        elevation=np.ascontiguousarray(obs.elevation, dtype=np.float64),
        azimuth=np.ascontiguousarray(obs.azimuth, dtype=np.float64),
        max_range=float(obs.max_range),
        translation=float(obs.translation),
        rotation=float(obs.rotation),
        tension=float(obs.tension),
        scanner_origin=tuple(float(v) for v in obs.scanner_origin),
    )


def as_features(x: Any) -> np.ndarray:
    """Feature vectors in their stored dtype (float32)."""
    return np.asarray(x, dtype=FEATURE_DTYPE)


def effect_of(before: np.ndarray, after: np.ndarray) -> np.ndarray:
    """``after - before`` of float32 feature vectors, in float32 (thesis figure 6.1)."""
    return np.subtract(as_features(after), as_features(before), dtype=FEATURE_DTYPE)


@dataclass(frozen=True)
class InstanceRecord:
    """One relation instance: the action, what it did to the features, and the truth."""

    action: str
    effect: np.ndarray          # F, float32
    after: Observation          # stored form
    outcome: dict[str, Any]     # GroundTruth.to_dict() after the action


@dataclass(frozen=True)
class SettingRecord:
    """One setting: the scene, the shared "before" perception and one instance per action
    that stayed physically stable. ``dropped`` lists ``{"action", "reason"}`` of the others;
    ``resamples`` counts scenes the simulator rejected before this one was accepted."""

    index: int
    sim_seed: int
    scene: Scene
    resamples: int
    before: Observation         # stored form
    entity: np.ndarray          # F, float32
    instances: tuple[InstanceRecord, ...]
    dropped: tuple[dict[str, str], ...] = ()
