"""FeatureLayout: names <-> indices, patterns, groups, grids and persistence."""

from __future__ import annotations

import numpy as np
import pytest

from affexp.errors import ConfigError
from affexp.features.layout import Block, FeatureLayout


@pytest.fixture
def layout() -> FeatureLayout:
    return FeatureLayout([
        Block("scan.mean", "scanner", (3, 4), 8.0),
        Block("scan.phi_hist", "scanner", (3, 4, 2), 1.0),
        Block("encoder.translation", "encoders", (), 1.6),
        Block("crane.tension", "crane", (), 20.0),
    ])


def test_sizes_and_offsets(layout: FeatureLayout) -> None:
    assert layout.n_features == 12 + 24 + 1 + 1
    assert layout.slice("scan.mean") == slice(0, 12)
    assert layout.slice("scan.phi_hist") == slice(12, 36)
    assert layout.slice("crane.tension") == slice(37, 38)


def test_names_follow_row_major_order(layout: FeatureLayout) -> None:
    names = layout.names
    assert names[0] == "scan.mean[0,0]"
    assert names[1] == "scan.mean[0,1]"
    assert names[4] == "scan.mean[1,0]"
    # Bins vary fastest: cell (0,0) bin 0, bin 1, then cell (0,1).
    assert names[12:15] == ("scan.phi_hist[0,0][0]", "scan.phi_hist[0,0][1]", "scan.phi_hist[0,1][0]")
    assert names[-2:] == ("encoder.translation", "crane.tension")


def test_every_name_round_trips(layout: FeatureLayout) -> None:
    assert len(set(layout.names)) == layout.n_features
    for i, name in enumerate(layout.names):
        assert layout.index(name) == i
        assert layout.name(i) == name


def test_cell_index_arithmetic(layout: FeatureLayout) -> None:
    assert layout.index("scan.mean[2,3]") == 2 * 4 + 3
    assert layout.index("scan.phi_hist[1,2][1]") == 12 + (1 * 4 + 2) * 2 + 1


def test_unknown_name_lists_the_kinds(layout: FeatureLayout) -> None:
    with pytest.raises(ConfigError, match="scan.mean\\[3, 4\\]"):
        layout.index("scan.median[0,0]")
    with pytest.raises(ConfigError):
        layout.index("scan.mean[3,0]")


def test_range_pattern_selects_the_block_of_cells(layout: FeatureLayout) -> None:
    idx = layout.indices("scan.mean[1:3,2:4]")
    assert idx.tolist() == [1 * 4 + 2, 1 * 4 + 3, 2 * 4 + 2, 2 * 4 + 3]


def test_every_bin_of_one_cell(layout: FeatureLayout) -> None:
    want = [layout.index("scan.phi_hist[2,1][0]"), layout.index("scan.phi_hist[2,1][1]")]
    assert layout.indices("scan.phi_hist[2,1][*]").tolist() == want
    assert layout.indices("scan.phi_hist[2,1]").tolist() == want


def test_glob_over_kinds(layout: FeatureLayout) -> None:
    assert layout.indices("scan.*").tolist() == list(range(36))
    assert layout.indices("encoder.*").tolist() == [36]
    assert layout.indices("crane.tension").tolist() == [37]


@pytest.mark.parametrize("pattern", ["scan.mean[5,0]", "scan.mean[0,0,0]", "nothing.*", "scan.mean[a,0]",
                                     "scan.mean[0:x]", "scan.mean[3:3]"])
def test_bad_patterns_are_config_errors(layout: FeatureLayout, pattern: str) -> None:
    with pytest.raises(ConfigError):
        layout.indices(pattern)


def test_groups(layout: FeatureLayout) -> None:
    assert layout.group_sizes() == {"scanner": 36, "encoders": 1, "crane": 1}
    assert layout.group_of(0) == "scanner"
    assert layout.group_of(36) == "encoders"
    assert layout.group_mask("crane").nonzero()[0].tolist() == [37]
    with pytest.raises(ConfigError):
        layout.group_mask("lidar")


def test_max_change_per_feature(layout: FeatureLayout) -> None:
    mc = layout.max_change
    assert mc.shape == (38,)
    assert np.all(mc[:12] == 8.0) and np.all(mc[12:36] == 1.0)
    assert mc[36] == 1.6 and mc[37] == 20.0


def test_grid_view_of_one_and_many_vectors(layout: FeatureLayout) -> None:
    x = np.arange(layout.n_features, dtype=float)
    g = layout.grid("scan.mean", x)
    assert g.shape == (3, 4)
    assert g[1, 2] == x[layout.index("scan.mean[1,2]")]
    h = layout.grid("scan.phi_hist", np.stack([x, -x]))
    assert h.shape == (2, 3, 4, 2)
    assert h[1, 2, 3, 1] == -x[layout.index("scan.phi_hist[2,3][1]")]
    assert layout.grid("crane.tension", x).shape == (1,)


def test_persistence_and_fingerprint(layout: FeatureLayout) -> None:
    again = FeatureLayout.from_dict(layout.to_dict())
    assert again == layout
    assert again.fingerprint == layout.fingerprint
    assert hash(again) == hash(layout)
    other = FeatureLayout([Block("scan.mean", "scanner", (3, 4), 7.0)])
    assert other != layout and other.fingerprint != layout.fingerprint


@pytest.mark.parametrize("blocks", [
    [Block("a", "scanner", (), 1.0), Block("a", "crane", (), 1.0)],
    [Block("a", "lidar", (), 1.0)],
    [Block("a", "scanner", (), 0.0)],
    [Block("a", "scanner", (), float("nan"))],
])
def test_invalid_layouts_are_config_errors(blocks: list[Block]) -> None:
    with pytest.raises(ConfigError):
        FeatureLayout(blocks)
