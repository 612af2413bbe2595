"""The pyfunc's input and output: one column per feature kind, converted both ways exactly."""

import numpy as np
import pytest

from affexp.errors import ConfigError
from affexp.learning.mlflow_flavor import entities_frame, entities_from, input_example, signature
from affexp.testing.learning import thesis_layout

LAYOUT = thesis_layout(grid=8, bins=3)


def test_frames_and_dicts_of_arrays_round_trip_to_the_feature_matrix():
    e = np.random.default_rng(0).random((4, LAYOUT.n_features))
    frame = entities_frame(LAYOUT, e)
    assert list(frame.columns) == [b.kind for b in LAYOUT.blocks] and len(frame) == 4
    np.testing.assert_array_equal(entities_from(LAYOUT, frame), e)
    arrays = input_example(LAYOUT, e)
    assert arrays["scan.mean"].shape == (4, 8, 8) and arrays["scan.phi_hist"].shape == (4, 8, 8, 3)
    np.testing.assert_array_equal(entities_from(LAYOUT, arrays), e)
    # scan.mean[2,5] is element 2 * 8 + 5 of the kind's cell, as the README says
    i = LAYOUT.index("scan.mean[2,5]")
    assert frame["scan.mean"][1][2 * 8 + 5] == e[1, i] == arrays["scan.mean"][1, 2, 5]


def test_the_signature_lists_the_kinds_with_their_grids():
    sig = signature(LAYOUT)
    shapes = {s.name: s.shape for s in sig.inputs.inputs}
    assert shapes["scan.phi_hist"] == (-1, 8, 8, 3) and shapes["crane.tension"] == (-1,)
    assert sig.outputs.input_names()[:3] == ["action", "entity", "effect_id"]


def test_wrong_inputs_are_one_line_errors():
    frame = entities_frame(LAYOUT, np.zeros((2, LAYOUT.n_features)))
    with pytest.raises(ConfigError, match=r"lack feature kind\(s\) \['crane.tension'\]"):
        entities_from(LAYOUT, frame.drop(columns=["crane.tension"]))
    bad = frame.copy()
    bad["scan.mean"] = [np.zeros(10), np.zeros(10)]
    with pytest.raises(ConfigError, match="scan.mean needs 64 values per entity"):
        entities_from(LAYOUT, bad)
    with pytest.raises(ConfigError, match="one column per feature kind"):
        entities_from(LAYOUT, np.zeros((2, LAYOUT.n_features)))
