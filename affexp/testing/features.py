"""Conformance check for feature extractors, and analytic scans to feed it.

``check_feature_extractor(MyExtractor())`` tests the estimator contract and the layout
contract every stage relies on. The scans are ray-cast analytically (a floor, a wall, an
axis-aligned box) with the default :class:`~affexp.simulators.spec.ScannerSpec`, so a
test can compute what each pixel must read without running a simulator.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from affexp.features.layout import FeatureLayout
from affexp.simulators.spec import ScannerSpec
from affexp.types import Observation


def _box_hit(origin: np.ndarray, directions: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Range to an axis-aligned box along each ray (slab method), ``inf`` on a miss."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (lo - origin) / directions
        t2 = (hi - origin) / directions
    t_near = np.nanmax(np.minimum(t1, t2), axis=-1)
    t_far = np.nanmin(np.maximum(t1, t2), axis=-1)
    hit = (t_far >= t_near) & (t_near > 0)
    return np.where(hit, t_near, np.inf)


def synthetic_observation(spec: ScannerSpec | None = None, *, floor: bool = True, wall: float | None = None,
                          box: tuple[Sequence[float], Sequence[float]] | None = None, translation: float = 0.0,
                          rotation: float = 0.0, tension: float = 0.0, noise_sigma: float = 0.0,
                          seed: int = 0) -> Observation:
    """An analytically ray-cast scan in the robot frame.

    ``floor`` adds the plane z = 0, ``wall`` a plane x = ``wall`` (metres, robot frame)
    facing the robot, ``box`` an axis-aligned box given by its ``(min_xyz, max_xyz)``
    corners. No hit within ``spec.max_range`` reads ``max_range``. Gaussian range noise
    of ``noise_sigma`` is drawn from ``seed``.
    """
    spec = spec or ScannerSpec()
    d = spec.directions()
    o = np.asarray(spec.origin)
    r = np.full(d.shape[:2], np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        if floor:
            r = np.where(d[..., 2] < 0, np.minimum(r, -o[2] / d[..., 2]), r)
        if wall is not None:
            r = np.where(d[..., 0] > 0, np.minimum(r, (wall - o[0]) / d[..., 0]), r)
    if box is not None:
        r = np.minimum(r, _box_hit(o, d, np.asarray(box[0], float), np.asarray(box[1], float)))
    if noise_sigma > 0:
        r = r + np.random.default_rng(seed).normal(0.0, noise_sigma, r.shape)
    r = np.where((r > 0) & (r < spec.max_range), r, spec.max_range)
    return Observation(ranges=r, elevation=spec.elevation, azimuth=spec.azimuth, max_range=spec.max_range,
                       translation=translation, rotation=rotation, tension=tension, scanner_origin=spec.origin)


def default_observations() -> list[Observation]:
    """A floor, a wall 2 m ahead, an empty sky (no return anywhere), a box, and a noisy mix."""
    return [
        synthetic_observation(),
        synthetic_observation(wall=2.0, translation=0.4),
        synthetic_observation(floor=False, rotation=-0.785),
        synthetic_observation(box=((0.8, -0.2, 0.0), (1.2, 0.2, 0.3)), tension=9.8),
        synthetic_observation(wall=3.0, box=((0.6, 0.1, 0.0), (0.9, 0.5, 0.2)), noise_sigma=0.0025, seed=1),
    ]


def _fail(rule: str) -> AssertionError:
    return AssertionError(f"feature extractor breaks the contract: {rule}")


def check_feature_extractor(extractor: Any, observations: Sequence[Observation] | None = None) -> None:
    """Raise ``AssertionError`` naming the first rule ``extractor`` (unfitted) breaks.

    Rules: the constructor stores its parameters (``clone`` and ``get_params`` round-trip);
    ``fit`` returns ``self`` and sets ``layout_``, a :class:`FeatureLayout` as wide as the
    output; the output is finite (also on scans with no-return areas), deterministic and
    stateless (a batch equals its rows transformed one by one); feature names are unique
    and ``layout_.index(name)`` returns each name's column.
    """
    from sklearn.base import clone

    obs = list(observations) if observations is not None else default_observations()
    if len(obs) < 2:
        raise ValueError("check_feature_extractor needs at least two observations")

    params = extractor.get_params()
    try:
        twin = clone(extractor)
    except RuntimeError as exc:  # sklearn's way of saying __init__ changed a parameter
        raise _fail(f"clone() must work, i.e. __init__ stores its parameters unchanged ({exc})") from None
    if twin.get_params() != params:
        raise _fail("clone() must give an estimator with the same get_params()")
    if twin.set_params(**params).get_params() != params:
        raise _fail("set_params(**get_params()) must round-trip")

    fitted = extractor.fit(obs)
    if fitted is not extractor:
        raise _fail("fit() must return self")
    layout = getattr(extractor, "layout_", None)
    if not isinstance(layout, FeatureLayout):
        raise _fail(f"fit() must set layout_ to a FeatureLayout, got {type(layout).__name__}")
    if extractor.get_params() != params:
        raise _fail("fit() must not change the constructor parameters")

    X = np.asarray(extractor.transform(obs))
    if X.shape != (len(obs), layout.n_features):
        raise _fail(f"transform() gave shape {X.shape}, expected ({len(obs)}, layout_.n_features="
                    f"{layout.n_features})")
    if not np.all(np.isfinite(X)):
        bad = sorted({layout.name(int(j)) for j in np.argwhere(~np.isfinite(X))[:, 1][:5]})
        raise _fail(f"transform() output must be finite; non-finite features include {bad}")
    if not np.array_equal(X, np.asarray(extractor.transform(obs))):
        raise _fail("transform() must be deterministic")
    rows = np.concatenate([np.asarray(extractor.transform([o])) for o in obs])
    if not np.array_equal(X, rows):
        raise _fail("transform() must be stateless: a batch must equal its observations transformed one by one")
    if not np.array_equal(np.asarray(clone(extractor).fit(obs).transform(obs)), X):
        raise _fail("a clone fitted on the same data must give the same features")

    names = list(layout.names)
    if len(set(names)) != len(names) or len(names) != layout.n_features:
        raise _fail("feature names must be unique, one per column")
    for j, name in enumerate(names):
        if layout.index(name) != j or layout.name(j) != name:
            raise _fail(f"layout_.index({name!r}) must be {j}")
    if len(layout.max_change) != layout.n_features or not np.all(layout.max_change > 0):
        raise _fail("layout_.max_change must be positive for every feature")
    if FeatureLayout.from_dict(layout.to_dict()) != layout:
        raise _fail("layout_ must survive to_dict()/from_dict()")
    get_names = getattr(extractor, "get_feature_names_out", None)
    if get_names is not None and list(get_names()) != names:
        raise _fail("get_feature_names_out() must equal layout_.names")
