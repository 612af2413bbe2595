"""RangeGridExtractor on analytic scans whose features can be computed by hand."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf

from affexp import registry
from affexp.errors import ConfigError, DataError
from affexp.features.range_grid import RangeGridExtractor
from affexp.simulators.kinematic import KinematicSimulator
from affexp.simulators.spec import RobotSpec, ScannerSpec
from affexp.testing.features import check_feature_extractor, synthetic_observation
from affexp.types import Observation, Scene, SceneObject

SPEC = ScannerSpec()
CONF = Path(__file__).resolve().parents[2] / "conf" / "features" / "range_grid.yaml"
#: A box on the floor ahead and a little left: (min_xyz, max_xyz) in the robot frame.
BOX = ((0.9, -0.1, 0.0), (1.3, 0.3, 0.3))


@pytest.fixture(scope="module")
def extractor() -> RangeGridExtractor:
    return RangeGridExtractor().fit(None)


def per_cell(image: np.ndarray, reduce, rows: int = 30, cols: int = 30) -> np.ndarray:
    """The naive reference: a loop over cells."""
    h, w = image.shape[0] // rows, image.shape[1] // cols
    return np.array([[reduce(image[i * h:(i + 1) * h, j * w:(j + 1) * w]) for j in range(cols)]
                     for i in range(rows)])


def features(extractor: RangeGridExtractor, obs: Observation, kind: str) -> np.ndarray:
    return extractor.layout_.grid(kind, extractor.transform([obs])[0])


def wall_ranges(x_wall: float) -> np.ndarray:
    d = SPEC.directions()
    with np.errstate(divide="ignore"):
        r = np.where(d[..., 0] > 0, (x_wall - SPEC.origin[0]) / d[..., 0], np.inf)
    return np.minimum(r, SPEC.max_range)


# ------------------------------------------------------------------ layout
def test_default_layout_matches_the_thesis_size(extractor: RangeGridExtractor) -> None:
    layout = extractor.layout_
    assert extractor.n_features_out_ == layout.n_features == 30 * 30 * (3 + 18 + 18) + 3 == 35103
    assert [b.kind for b in layout.blocks] == ["scan.min", "scan.max", "scan.mean", "scan.phi_hist",
                                               "scan.theta_hist", "encoder.translation", "encoder.rotation",
                                               "crane.tension"]
    assert layout.group_sizes() == {"scanner": 35100, "encoders": 2, "crane": 1}
    assert 1500 / layout.n_features == pytest.approx(0.0427, abs=1e-3)  # the thesis' "~4.2 %"


def test_layout_names_round_trip(extractor: RangeGridExtractor) -> None:
    layout = extractor.layout_
    for name in ("scan.mean[12,15]", "scan.phi_hist[12,15][3]", "scan.theta_hist[29,0][17]",
                 "encoder.translation", "encoder.rotation", "crane.tension"):
        assert layout.name(layout.index(name)) == name
    assert layout.index("scan.mean[12,15]") == 2 * 900 + 12 * 30 + 15
    assert layout.index("scan.phi_hist[12,15][3]") == 3 * 900 + (12 * 30 + 15) * 18 + 3
    assert layout.index("crane.tension") == layout.n_features - 1
    assert list(extractor.get_feature_names_out()) == list(layout.names)


def test_max_changes(extractor: RangeGridExtractor) -> None:
    layout = extractor.layout_
    mc = layout.max_change
    assert np.all(mc[layout.slice("scan.mean")] == SPEC.max_range)
    assert np.all(mc[layout.slice("scan.theta_hist")] == 1.0)
    assert mc[layout.index("encoder.translation")] == 1.6
    assert mc[layout.index("encoder.rotation")] == pytest.approx(math.radians(45))
    assert mc[layout.index("crane.tension")] == 70.0
    custom = RangeGridExtractor(max_change={"tension": 30.0}).fit(None).layout_
    assert custom.max_change[custom.index("crane.tension")] == 30.0
    assert custom.max_change[custom.index("encoder.translation")] == 1.6


def test_fit_reads_image_size_and_max_range() -> None:
    spec = ScannerSpec(rows=60, cols=90, max_range=5.0)
    ex = RangeGridExtractor(grid=(10, 15)).fit([synthetic_observation(spec)])
    assert ex.layout_.block("scan.mean").shape == (10, 15)
    assert ex.layout_.block("scan.mean").max_change == 5.0
    assert ex.transform([synthetic_observation(spec)]).shape == (1, ex.layout_.n_features)


def test_config_file_builds_the_default_extractor() -> None:
    cfg = OmegaConf.load(CONF)
    assert cfg.name == "range_grid"
    built = registry.build("features", cfg)
    assert isinstance(built, RangeGridExtractor)
    assert built.fit(None).layout_ == RangeGridExtractor().fit(None).layout_
    defaults = RangeGridExtractor().get_params()
    params = built.get_params()
    assert {k: v for k, v in params.items() if k not in ("grid", "max_change")} == \
        {k: v for k, v in defaults.items() if k not in ("grid", "max_change")}


# --------------------------------------------------------------- contract
def test_passes_the_conformance_check() -> None:
    check_feature_extractor(RangeGridExtractor())


def test_a_coarser_variant_passes_the_conformance_check() -> None:
    check_feature_extractor(RangeGridExtractor(grid=(15, 10), downscale=2, phi_bins=6, theta_bins=8))


def test_output_is_float32_and_batches_equal_singles(extractor: RangeGridExtractor) -> None:
    obs = [synthetic_observation(wall=2.0 + 0.1 * i, noise_sigma=0.0025, seed=i) for i in range(40)]
    X = extractor.transform(obs)
    assert X.dtype == np.float32
    assert np.array_equal(X[37], extractor.transform([obs[37]])[0])


# --------------------------------------------------------------------- wall
def test_wall_mean_distance_in_every_cell(extractor: RangeGridExtractor) -> None:
    got = features(extractor, synthetic_observation(floor=False, wall=2.0), "scan.mean")
    r = wall_ranges(2.0)
    np.testing.assert_allclose(got, per_cell(r, np.mean), rtol=1e-6)
    np.testing.assert_allclose(features(extractor, synthetic_observation(floor=False, wall=2.0), "scan.min"),
                               per_cell(r, np.min), rtol=1e-6)
    # The cell just left of straight ahead sees the wall's nearest point, 1.8 m from the scanner.
    row = int(np.argmin(np.abs(SPEC.elevation))) // 6
    assert got[row, 14] == pytest.approx(1.8, rel=0.01)


def test_wall_normal_lands_in_the_facing_bins(extractor: RangeGridExtractor) -> None:
    obs = synthetic_observation(floor=False, wall=2.0)
    phi = features(extractor, obs, "scan.phi_hist")[8:17, 10:20]
    theta = features(extractor, obs, "scan.theta_hist")[8:17, 10:20]
    # Vertical (phi = 0, the bin [0, 10) deg) and turned towards the robot (theta = 180, bin 0).
    assert np.all(phi[..., 9] == 1.0) and phi.sum() == phi[..., 9].sum()
    assert np.all(theta[..., 0] == 1.0) and theta.sum() == theta[..., 0].sum()


def test_noisy_wall_normal_stays_near_its_bins(extractor: RangeGridExtractor) -> None:
    obs = synthetic_observation(floor=False, wall=2.0, noise_sigma=0.0025, seed=4)
    phi = features(extractor, obs, "scan.phi_hist")[8:17, 10:20]
    theta = features(extractor, obs, "scan.theta_hist")[8:17, 10:20]
    assert phi[..., 8:10].sum(-1).mean() > 0.95
    assert theta[..., 0].mean() > 0.8


def test_side_wall_longitude() -> None:
    # A wall on the robot's right (y = -1 m, normal +y) seen sideways: theta = +90 deg.
    d = SPEC.directions()
    with np.errstate(divide="ignore"):
        r = np.where(d[..., 1] < 0, -1.0 / d[..., 1], np.inf)
    obs = synthetic_observation(floor=False)
    obs = Observation(np.minimum(r, 8.0), obs.elevation, obs.azimuth, 8.0, 0.0, 0.0, 0.0, SPEC.origin)
    ex = RangeGridExtractor(theta_bins=4).fit(None)  # bins centred on -180, -90, 0, 90
    theta = features(ex, obs, "scan.theta_hist")[12:18, 26]
    assert np.all(theta[:, 3] == 1.0)


# -------------------------------------------------------------------- floor
def test_empty_floor_gives_the_floor_normal_and_no_return_above(extractor: RangeGridExtractor) -> None:
    obs = synthetic_observation()
    phi = features(extractor, obs, "scan.phi_hist")
    theta = features(extractor, obs, "scan.theta_hist")
    # Bottom third: only floor (elevation below -34 deg): all normals point up, in the last phi bin;
    # upward normals have no longitude, so theta is empty.
    assert np.all(phi[20:, :, 17] == 1.0) and phi[20:].sum() == phi[20:, :, 17].sum()
    assert np.all(theta[20:] == 0.0)
    floor_r = np.minimum(SPEC.origin[2] / np.maximum(-SPEC.directions()[..., 2], 1e-12), SPEC.max_range)
    np.testing.assert_allclose(features(extractor, obs, "scan.mean"), per_cell(floor_r, np.mean), rtol=1e-6)
    # Above the horizon (rows with elevation > 0): no return, so max_range and empty histograms.
    for kind in ("scan.min", "scan.max", "scan.mean"):
        assert np.all(features(extractor, obs, kind)[:12] == SPEC.max_range)
    assert np.all(phi[:12] == 0.0) and np.all(theta[:12] == 0.0)


def test_empty_sky_is_defined_and_finite(extractor: RangeGridExtractor) -> None:
    X = extractor.transform([synthetic_observation(floor=False)])[0]
    layout = extractor.layout_
    assert np.all(X[layout.indices("scan.m*")] == SPEC.max_range)
    assert np.all(X[layout.indices("scan.*_hist")] == 0.0)


def test_too_few_normals_give_empty_histograms() -> None:
    obs = synthetic_observation(floor=False, wall=2.0)
    keep = RangeGridExtractor(min_normals=36).fit(None)   # a full wall cell has 6 x 6 normals
    drop = RangeGridExtractor(min_normals=37).fit(None)
    assert features(keep, obs, "scan.phi_hist")[12, 15].sum() == pytest.approx(1.0)
    assert np.all(features(drop, obs, "scan.phi_hist") == 0.0)
    assert np.all(features(drop, obs, "scan.theta_hist") == 0.0)


# ---------------------------------------------------------------------- box
def test_a_box_changes_exactly_the_cells_it_covers(extractor: RangeGridExtractor) -> None:
    empty, boxed = synthetic_observation(), synthetic_observation(box=BOX)
    covered = per_cell(boxed.ranges != empty.ranges, np.any)
    assert 4 <= covered.sum() < 100
    for kind in ("scan.min", "scan.max", "scan.mean"):
        changed = features(extractor, boxed, kind) != features(extractor, empty, kind)
        assert np.all(changed <= covered), kind
    changed_mean = features(extractor, boxed, "scan.mean") != features(extractor, empty, "scan.mean")
    assert np.array_equal(changed_mean, covered)
    # Normals see normal_step pixels around each pixel: histograms may change only next to the box.
    pixels = boxed.ranges != empty.ranges
    step = extractor.normal_step
    near = np.zeros_like(pixels)
    for dr in range(-step, step + 1):
        for dc in range(-step, step + 1):
            near |= np.roll(np.roll(pixels, dr, 0), dc, 1)
    near_cells = per_cell(near, np.any)
    for kind in ("scan.phi_hist", "scan.theta_hist"):
        changed = np.any(features(extractor, boxed, kind) != features(extractor, empty, kind), axis=-1)
        assert changed.any() and np.all(changed <= near_cells), kind


def test_box_front_face_normal(extractor: RangeGridExtractor) -> None:
    obs = synthetic_observation(floor=False, box=((1.0, -1.0, -1.0), (2.0, 1.0, 1.0)))
    theta = features(extractor, obs, "scan.theta_hist")[12, 13:17]
    assert np.all(theta[..., 0] == 1.0)


# ----------------------------------------------------------- scalars & misc
def test_scalars_are_copied_in_their_units(extractor: RangeGridExtractor) -> None:
    before = synthetic_observation(translation=0.2, rotation=0.1, tension=0.0)
    after = synthetic_observation(translation=0.6, rotation=-0.685, tension=9.81)
    X = extractor.transform([before, after])
    layout = extractor.layout_
    delta = X[1] - X[0]
    assert delta[layout.index("encoder.translation")] == pytest.approx(0.4, abs=1e-6)
    assert delta[layout.index("encoder.rotation")] == pytest.approx(-0.785, abs=1e-6)
    assert delta[layout.index("crane.tension")] == pytest.approx(9.81, abs=1e-5)


def test_downscale_ignores_no_return_pixels() -> None:
    obs = synthetic_observation(floor=False)
    ranges = np.full((180, 180), 2.0)
    ranges[::2, ::2] = ranges[1::2, 1::2] = 8.0  # every 2 x 2 block has two returns at 2 m
    checker = Observation(ranges, obs.elevation, obs.azimuth, 8.0, 0.0, 0.0, 0.0, SPEC.origin)
    ex = RangeGridExtractor(downscale=2).fit([checker])
    for kind in ("scan.min", "scan.max", "scan.mean"):
        np.testing.assert_allclose(features(ex, checker, kind), 2.0)


@pytest.mark.parametrize("params, match", [
    ({"grid": (7, 30)}, "grid"),
    ({"downscale": 7}, "downscale"),
    ({"downscale": 4, "grid": (30, 30)}, "down-scaled"),
    ({"grid": (30, 30), "downscale": 3, "phi_bins": 0}, "phi_bins"),
    ({"max_change": {"distance": 8.0}}, "max_change"),
    ({"max_change": {"tension": -1.0}}, "max_change"),
    ({"pole_deg": 90.0}, "pole_deg"),
])
def test_bad_parameters_are_config_errors(params: dict, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        RangeGridExtractor(**params).fit(None)


def test_an_observation_of_another_scanner_is_a_data_error(extractor: RangeGridExtractor) -> None:
    with pytest.raises(DataError, match="fitted on"):
        extractor.transform([synthetic_observation(ScannerSpec(rows=90, cols=90))])
    with pytest.raises(DataError, match="max_range"):
        extractor.transform([synthetic_observation(ScannerSpec(max_range=4.0))])


# ------------------------------------------------- in the kinematic simulator
@pytest.fixture
def sim() -> KinematicSimulator:
    return KinematicSimulator(scanner={"noise_sigma": 0.0})


def test_simulated_box_changes_exactly_the_cells_it_covers(extractor: RangeGridExtractor,
                                                           sim: KinematicSimulator) -> None:
    sim.reset(Scene(), seed=0)
    empty = sim.observe()
    sim.reset(Scene(objects=(SceneObject("box", (0.3, 0.3, 0.3), (1.2, 0.3)),)), seed=0)
    boxed = sim.observe()
    covered = per_cell(boxed.ranges != empty.ranges, np.any)
    assert covered.sum() >= 4
    changed = features(extractor, boxed, "scan.mean") != features(extractor, empty, "scan.mean")
    assert np.array_equal(changed, covered)


def test_move_forward_changes_translation_by_40_cm(extractor: RangeGridExtractor, sim: KinematicSimulator) -> None:
    sim.reset(Scene(), seed=0)
    before = sim.observe()
    sim.act("move-forward")
    delta = extractor.transform([sim.observe()])[0] - extractor.transform([before])[0]
    layout = extractor.layout_
    assert delta[layout.index("encoder.translation")] == pytest.approx(RobotSpec().forward_distance, abs=1e-6)
    assert delta[layout.index("encoder.rotation")] == pytest.approx(0.0, abs=1e-6)


def test_lifting_a_box_raises_the_tension_and_fills_the_upper_cells(extractor: RangeGridExtractor,
                                                                    sim: KinematicSimulator) -> None:
    magnet_x = RobotSpec().magnet_x
    sim.reset(Scene(objects=(SceneObject("box", (0.16, 0.16, 0.16), (magnet_x, 0.0), mass=1.5),)), seed=0)
    before = sim.observe()
    sim.act("lift")
    X = extractor.transform([before, sim.observe()])
    layout = extractor.layout_
    assert X[1, layout.index("crane.tension")] - X[0, layout.index("crane.tension")] == \
        pytest.approx(1.5 * 9.81, rel=1e-5)
    # The load now hangs close above the scanner: the upper-middle cells, empty before, read near.
    upper = layout.grid("scan.mean", X)[:, 0:8, 12:18]
    assert np.all(upper[0] == SPEC.max_range) and np.all(upper[1] < 1.0)


# ------------------------------------------------- the check catches breakage
class _NaNWhereEmpty(RangeGridExtractor):
    def transform(self, observations):
        X = super().transform(observations)
        X[X == SPEC.max_range] = np.nan
        return X


class _BatchDependent(RangeGridExtractor):
    def transform(self, observations):
        X = super().transform(observations)
        return X - X.mean(axis=0)


class _TransformsItsParameter(RangeGridExtractor):
    def __init__(self, grid=(30, 30), downscale=1, phi_bins=18, theta_bins=18, min_normals=3, max_change=None,
                 depth_jump=0.3, pole_deg=10.0, normal_step=2):
        super().__init__(grid, downscale, phi_bins, theta_bins, min_normals, max_change, depth_jump, pole_deg,
                         normal_step)
        self.grid = list(grid) + [0]


@pytest.mark.parametrize("broken, rule", [
    (_NaNWhereEmpty(), "finite"),
    (_BatchDependent(), "stateless"),
    (_TransformsItsParameter(), "clone"),
])
def test_the_conformance_check_names_the_broken_rule(broken: RangeGridExtractor, rule: str) -> None:
    with pytest.raises(AssertionError, match=rule):
        check_feature_extractor(broken)
