"""The thesis' perception (section 5.4, figure 5.4) as a feature extractor: ``features=range_grid``.

Range image -> optional down-scaling -> a uniform ``rows x cols`` grid. Per cell:

* ``scan.min``, ``scan.max``, ``scan.mean`` - closest, furthest and mean range (metres).
  A pixel with no return counts as ``max_range``: an empty cell reads ``max_range`` in
  all three, which is also what "nothing there" means to the learner (an object
  appearing lowers the distance, one disappearing raises it back).
* ``scan.phi_hist``, ``scan.theta_hist`` - histograms of the latitude and longitude of
  the cell's surface normals (:mod:`affexp.features.normals`), as the fraction of the
  cell's valid normals in each bin. ``phi_bins`` bins are centred on
  ``-90 + k * 180 / phi_bins`` (vertical faces mid-bin, the floor in the last bin; see
  :func:`~affexp.features.normals.phi_bin`); ``theta_bins`` equal bins are centred on
  ``-180 + k * 360 / theta_bins``, so bin 0 holds faces turned straight towards the
  robot (see :func:`~affexp.features.normals.theta_bin`). Longitude is undefined at the poles, so a normal
  within ``pole_deg`` of straight up or down (the floor, a box top, a hanging load's
  underside) counts in ``phi_hist`` only: a floor cell's ``theta_hist`` is all zero,
  and in general it sums to the fraction of non-polar normals. A cell with fewer than
  ``min_normals`` valid normals (no return, a silhouette, too few pixels) has all-zero
  histograms. No feature is ever NaN.

Then ``encoder.translation`` (m), ``encoder.rotation`` (rad) and ``crane.tension`` (N),
copied from the observation. With the defaults (30 x 30 cells, 18 + 18 bins) that is
30 * 30 * 39 + 3 = 35 103 features, as in the thesis (its 1500 features ~ 4.2 %).

Output is float32: the dataset stores float32, and its 7 significant digits are far
finer than the sensor noise (0.25 cm over 8 m).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import Any

import numpy as np
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.utils.validation import check_is_fitted

from affexp.errors import ConfigError, DataError
from affexp.features import grid as gridops
from affexp.features.layout import Block, FeatureLayout
from affexp.features.normals import normal_angles, phi_bin, smooth_ranges, surface_normals, theta_bin
from affexp.simulators.spec import ScannerSpec
from affexp.types import Observation

#: Maximum possible change of the scalar features. The thesis' 5 % goal tolerance was
#: ~8 cm of translation and 2.25 deg of rotation, i.e. 1.6 m and 45 deg; the tension
#: maximum is the weight of the heaviest liftable box of the default scene sampler
#: (7 kg boxes, heavy enough to block the robot in DART -> 70 N) and should be kept in
#: step with the sampler's box masses.
DEFAULT_MAX_CHANGE: Mapping[str, float] = MappingProxyType(
    {"translation": 1.6, "rotation": math.pi / 4, "tension": 70.0})

#: Observations transformed at once. The code is vectorised over a batch axis too, but
#: measured on 180 x 180 scans one scan per chunk is fastest (3.0 ms/scan against 4.4 ms
#: at 4 and 5.6 ms at 8): one scan's temporaries (~0.26 MB each) stay in the CPU cache.
_CHUNK = 1


class RangeGridExtractor(TransformerMixin, BaseEstimator):
    """Grid distance and normal-histogram features of a range image, plus encoders and crane.

    Parameters
    ----------
    grid : (rows, cols) of the uniform grid; must divide the down-scaled image.
    downscale : block size of the range averaging before everything else (1 = none).
    phi_bins, theta_bins : bins of the latitude and longitude histograms.
    min_normals : fewest valid normals a cell needs for its histograms to be non-zero.
    max_change : ``{translation, rotation, tension}`` overrides of :data:`DEFAULT_MAX_CHANGE`.
    depth_jump : relative range jump between neighbouring pixels taken as a silhouette.
    pole_deg : normals within this angle of vertical have no longitude.
    normal_step : pixel distance of the neighbours a normal is differenced over. The
        default 2 halves the tilt that 0.25 cm range noise gives a floor normal in the
        bottom third of the image, where neighbouring points are only millimetres apart
        (median 15.4 deg at 1, 7.9 deg at 2).
    smooth : window of the edge-aware range averaging before normals are formed
        (:func:`~affexp.features.normals.smooth_ranges`; 1 = none). The thesis down-scales
        its range images to reduce noise; 5 keeps noise-only scan differences below the 2 %
        relevance threshold (see the README's figures).

    ``fit`` reads the image size and ``max_range`` from the first observation, or takes
    :class:`~affexp.simulators.spec.ScannerSpec`'s defaults (180 x 180, 8 m) when given
    none, so that the layout is known before any data is collected.
    """

    def __init__(self, grid: Sequence[int] = (30, 30), downscale: int = 1, phi_bins: int = 18,
                 theta_bins: int = 18, min_normals: int = 3, max_change: Mapping[str, float] | None = None,
                 depth_jump: float = 0.3, pole_deg: float = 10.0, normal_step: int = 2, smooth: int = 5):
        self.grid = grid
        self.downscale = downscale
        self.phi_bins = phi_bins
        self.theta_bins = theta_bins
        self.min_normals = min_normals
        self.max_change = max_change
        self.depth_jump = depth_jump
        self.pole_deg = pole_deg
        self.normal_step = normal_step
        self.smooth = smooth

    # ------------------------------------------------------------------ fit
    def fit(self, observations: Sequence[Observation] | None = None, y: Any = None) -> "RangeGridExtractor":
        if observations is not None and len(observations) > 0:
            first = observations[0]
            height, width = np.shape(first.ranges)
            max_range = float(first.max_range)
        else:
            spec = ScannerSpec()
            height, width, max_range = spec.rows, spec.cols, spec.max_range
        rows, cols = self._checked_params(height, width)
        scalar_max = self._scalar_max_change()
        bins = (int(self.phi_bins), int(self.theta_bins))
        self.image_shape_ = (int(height), int(width))
        self.max_range_ = max_range
        self.layout_ = FeatureLayout([
            Block("scan.min", "scanner", (rows, cols), max_range),
            Block("scan.max", "scanner", (rows, cols), max_range),
            Block("scan.mean", "scanner", (rows, cols), max_range),
            Block("scan.phi_hist", "scanner", (rows, cols, bins[0]), 1.0),
            Block("scan.theta_hist", "scanner", (rows, cols, bins[1]), 1.0),
            Block("encoder.translation", "encoders", (), scalar_max["translation"]),
            Block("encoder.rotation", "encoders", (), scalar_max["rotation"]),
            Block("crane.tension", "crane", (), scalar_max["tension"]),
        ])
        self.n_features_out_ = self.layout_.n_features
        return self

    def _checked_params(self, height: int, width: int) -> tuple[int, int]:
        try:
            rows, cols = (int(v) for v in self.grid)
        except (TypeError, ValueError):
            raise ConfigError(f"features.grid must be [rows, cols], got {self.grid!r}") from None
        k = self.downscale
        if not isinstance(k, (int, np.integer)) or k < 1:
            raise ConfigError(f"features.downscale must be a positive integer, got {k!r}")
        if height % k or width % k:
            raise ConfigError(f"features.downscale={k} does not divide the {height} x {width} range image; "
                              f"choose a divisor of both")
        h, w = height // k, width // k
        if rows < 1 or cols < 1 or h % rows or w % cols:
            raise ConfigError(f"features.grid={[rows, cols]} does not divide the {h} x {w} (down-scaled) range "
                              f"image; choose rows dividing {h} and cols dividing {w}")
        for key in ("phi_bins", "theta_bins", "min_normals", "normal_step", "smooth"):
            v = getattr(self, key)
            if not isinstance(v, (int, np.integer)) or v < 1:
                raise ConfigError(f"features.{key} must be a positive integer, got {v!r}")
        if not self.depth_jump > 0:
            raise ConfigError(f"features.depth_jump must be positive, got {self.depth_jump!r}")
        if not 0 <= self.pole_deg < 90:
            raise ConfigError(f"features.pole_deg must be in [0, 90), got {self.pole_deg!r}")
        return rows, cols

    def _scalar_max_change(self) -> dict[str, float]:
        given = dict(self.max_change or {})
        extra = set(given) - set(DEFAULT_MAX_CHANGE)
        if extra:
            raise ConfigError(f"unknown features.max_change key(s) {sorted(extra)}; "
                              f"known: {sorted(DEFAULT_MAX_CHANGE)}")
        out = {**DEFAULT_MAX_CHANGE, **{k: float(v) for k, v in given.items()}}
        bad = {k: v for k, v in out.items() if not (math.isfinite(v) and v > 0)}
        if bad:
            raise ConfigError(f"features.max_change values must be positive, got {bad}")
        return out

    # ------------------------------------------------------------ transform
    def transform(self, observations: Sequence[Observation]) -> np.ndarray:
        """``N x n_features_out_`` float32 features of ``observations``, in layout order."""
        check_is_fitted(self, "layout_")
        observations = list(observations)
        for i, obs in enumerate(observations):
            self._check_observation(i, obs)
        out = np.empty((len(observations), self.n_features_out_), dtype=np.float32)
        for start in range(0, len(observations), _CHUNK):
            chunk = observations[start:start + _CHUNK]
            out[start:start + len(chunk)] = self._transform_chunk(chunk)
        return out

    def get_feature_names_out(self, input_features: Any = None) -> np.ndarray:
        """The layout's feature names, in column order."""
        check_is_fitted(self, "layout_")
        return np.asarray(self.layout_.names, dtype=object)

    def _check_observation(self, i: int, obs: Observation) -> None:
        shape = tuple(np.shape(obs.ranges))
        if shape != self.image_shape_:
            raise DataError(f"observation {i} has a {shape} range image but the extractor was fitted on "
                            f"{self.image_shape_}; fit it on observations of this scanner")
        if float(obs.max_range) != self.max_range_:
            raise DataError(f"observation {i} has max_range {obs.max_range} but the extractor was fitted on "
                            f"{self.max_range_}; fit it on observations of this scanner")

    def _transform_chunk(self, observations: list[Observation]) -> np.ndarray:
        rows, cols = (int(v) for v in self.grid)
        max_range = self.max_range_
        ranges = np.stack([np.asarray(o.ranges, dtype=np.float64) for o in observations])
        valid = np.isfinite(ranges) & (ranges > 0) & (ranges < max_range)
        ranges = np.where(valid, ranges, max_range)
        elevation = np.stack([np.asarray(o.elevation, dtype=np.float64) for o in observations])
        azimuth = np.stack([np.asarray(o.azimuth, dtype=np.float64) for o in observations])
        ranges, valid, elevation, azimuth = gridops.downscale(
            ranges, valid, elevation, azimuth, int(self.downscale), max_range)

        d_min, d_max, d_mean = gridops.cell_distances(ranges, rows, cols)
        phi_hist, theta_hist = self._histograms(ranges, valid, elevation, azimuth, rows, cols)
        scalars = np.array([[o.translation, o.rotation, o.tension] for o in observations], dtype=np.float64)
        n = len(observations)
        return np.concatenate([d_min.reshape(n, -1), d_max.reshape(n, -1), d_mean.reshape(n, -1),
                               phi_hist.reshape(n, -1), theta_hist.reshape(n, -1), scalars], axis=1)

    def _histograms(self, ranges: np.ndarray, valid: np.ndarray, elevation: np.ndarray, azimuth: np.ndarray,
                    rows: int, cols: int) -> tuple[np.ndarray, np.ndarray]:
        smoothed = smooth_ranges(ranges, valid, int(self.smooth), float(self.depth_jump))
        normals, ok = surface_normals(smoothed, elevation, azimuth, valid, float(self.depth_jump),
                                     int(self.normal_step))
        phi, theta = normal_angles(normals)
        cells = gridops.cell_index(ranges.shape[1], ranges.shape[2], rows, cols)
        n_cells = rows * cols
        n_valid = gridops.cell_counts(ok, cells, n_cells)
        polar = np.abs(phi) > 90.0 - float(self.pole_deg)
        phi_counts = gridops.cell_histograms(phi_bin(phi, int(self.phi_bins)), ok, cells, n_cells,
                                             int(self.phi_bins))
        theta_counts = gridops.cell_histograms(theta_bin(theta, int(self.theta_bins)), ok & ~polar, cells,
                                               n_cells, int(self.theta_bins))
        enough = n_valid >= int(self.min_normals)
        scale = np.where(enough, 1.0 / np.maximum(n_valid, 1), 0.0)[..., None]
        return phi_counts * scale, theta_counts * scale
