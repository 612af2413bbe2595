"""Effect predictors and effect classes on data whose answer is known."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.base import clone

from affexp import registry
from affexp.errors import ConfigError
from affexp.features.layout import Block, FeatureLayout
from affexp.learning.effect_classes import effect_classes, merge_small, null_mask
from affexp.learning.effect_predictors import NeighborEffects, PrototypeEffects


def data() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Two classes; an instance's effect is its first entity feature times (1, -1)."""
    X = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [10.0, 0.0], [11.0, 0.0]])
    effects = np.stack([X[:, 0], -X[:, 0]], axis=1)
    labels = np.array([0, 0, 0, 1, 1])
    return X, effects, labels


def test_one_neighbour_returns_the_real_effect_of_the_nearest_instance_of_the_class() -> None:
    X, effects, labels = data()
    p = NeighborEffects(n_neighbors=1).fit(X, effects, labels)
    got = p.predict(np.array([[1.2, 0.0], [1.2, 0.0], [10.9, 0.0]]), np.array([0, 1, 1]))
    # class 0's nearest is row 1; forced to class 1, the nearest member is row 3 (10), then row 4 (11)
    np.testing.assert_allclose(got, [[1.0, -1.0], [10.0, -10.0], [11.0, -11.0]])


def test_more_neighbours_average_and_small_classes_are_padded() -> None:
    X, effects, labels = data()
    p = NeighborEffects(n_neighbors=3).fit(X, effects, labels)
    np.testing.assert_allclose(p.predict(np.array([[0.1, 0.0]]), np.array([0])), [[1.0, -1.0]])   # rows 0, 1, 2
    np.testing.assert_allclose(p.predict(np.array([[0.1, 0.0]]), np.array([1])), [[10.5, -10.5]])  # only 2 members
    everywhere = NeighborEffects(n_neighbors=1, within_class=False).fit(X, effects, labels)
    np.testing.assert_allclose(everywhere.predict(np.array([[9.0, 0.0]]), np.array([0])), [[10.0, -10.0]])


def test_distance_weights_favour_the_nearer_instance() -> None:
    X, effects, labels = data()
    p = NeighborEffects(n_neighbors=2, weights="distance").fit(X, effects, labels)
    got = p.predict(np.array([[0.25, 0.0]]), np.array([0]))[0, 0]
    assert 0.0 < got < 0.5     # 0.75 * 0 + 0.25 * 1 (inverse distances 4 and 4/3)


def test_predictors_follow_the_estimator_contract_and_report_their_bounds() -> None:
    X, effects, labels = data()
    for est in (NeighborEffects(n_neighbors=2), PrototypeEffects()):
        assert clone(est).get_params() == est.get_params()
    p = NeighborEffects().fit(X, effects, labels)
    np.testing.assert_allclose(p.bounds_[0], [0.0, -11.0])
    np.testing.assert_allclose(p.bounds_[1], [11.0, 0.0])
    proto = PrototypeEffects().fit(X, effects, labels, np.array([[1.0, -1.0], [10.5, -10.5]]))
    np.testing.assert_allclose(proto.predict(X[:2], np.array([1, 0])), [[10.5, -10.5], [1.0, -1.0]])
    assert registry.build("effect_predictor", {"name": "neighbors", "n_neighbors": 3}).n_neighbors == 3
    with pytest.raises(ConfigError, match="n_neighbors"):
        NeighborEffects(n_neighbors=0).fit(X, effects, labels)


def layout() -> FeatureLayout:
    return FeatureLayout([Block("scan.mean", "scanner", (2, 5), 8.0), Block("encoder.translation", "encoders", (), 1.6)])


def test_null_effects_are_those_with_no_encoder_and_almost_no_scanner_change() -> None:
    lay = layout()
    feats = np.arange(11)
    v = np.zeros((4, 11))
    v[1, 10] = 0.4           # a free move: the encoder changed
    v[2, 0] = 1.0            # one scanner feature of ten changed (10 %)
    v[3, :3] = 0.01          # below 2 % of 8 m
    assert null_mask(v, feats, lay, 0.02, 0.05).tolist() == [True, False, False, True]
    assert null_mask(v, feats, lay, 0.02, 0.10).tolist() == [True, False, True, True]


def test_small_classes_merge_into_the_nearest_and_the_null_class_stays() -> None:
    scaled = np.array([[0.0], [0.0], [5.0], [5.1], [5.2], [9.0]])
    merged = merge_small(scaled, np.array([0, 0, 1, 1, 1, 2]), min_size=2, keep=0)
    assert merged.tolist() == [0, 0, 1, 1, 1, 1]
    assert merge_small(scaled, np.array([0, 1, 1, 1, 1, 1]), min_size=2, keep=0).tolist() == [0, 1, 1, 1, 1, 1]


def test_effect_classes_put_nothing_changed_in_class_zero_before_clustering() -> None:
    lay = layout()
    feats = np.arange(11)
    v = np.zeros((6, 11))
    v[3:, 10] = 0.4
    v[5, 10] = 0.05
    seen = []

    def cluster(x: np.ndarray) -> np.ndarray:
        seen.append(len(x))
        return (x[:, -1] > 0.1).astype(int)

    labels = effect_classes(v, v, feats, lay, cluster=cluster, change_threshold=0.02, null_effect=0.0,
                            min_class_size=0)
    assert seen == [3] and labels.tolist() == [0, 0, 0, 2, 2, 1]
    thesis = effect_classes(v, v, feats, lay, cluster=cluster, change_threshold=0.02, null_effect=None,
                            min_class_size=0)
    assert seen[-1] == 6 and thesis.tolist() == [0, 0, 0, 1, 1, 0]


def grid_layout() -> FeatureLayout:
    return FeatureLayout([Block("scan.mean", "scanner", (1, 3), 8.0), Block("scan.phi_hist", "scanner", (1, 3, 2), 1.0),
                          Block("crane.tension", "crane", (), 70.0)])


def test_effect_space_reads_where_things_are_in_the_changed_region_and_target_mode_copies_the_result() -> None:
    lay = grid_layout()          # features: 0-2 scan.mean, 3-8 phi_hist, 9 tension
    rel_entity, rel_effect = np.array([3, 4]), np.array([1, 2, 5, 9])
    p = NeighborEffects(space="effect", mode="target")
    inputs = p.input_features(rel_entity, rel_effect, lay)
    assert inputs.tolist() == [1, 2, 5, 9]      # distances and the crane of the changed region; target adds bin 5
    X = np.array([[1.0, 5.0, 0.2, 0.0], [4.0, 5.0, 0.7, 60.0]])        # two training entities on `inputs`
    effects = np.array([[-0.5, 0.0, 0.1, 0.0], [0.0, -1.0, 0.0, -60.0]])
    p.fit(X, effects, np.array([0, 0]), None, relevant_entity=rel_entity, relevant_effect=rel_effect, layout=lay)
    assert p.space_pos_.tolist() == [0, 1, 3]                       # the histogram bin is no distance
    e = np.array([[3.5, 5.0, 0.0, 59.0]])                           # nearest (in space) to the second
    np.testing.assert_allclose(p.predict(e, np.array([0])), [[4.0 - 3.5, 4.0 - 5.0, 0.7 - 0.0, 0.0 - 59.0]])
    delta = NeighborEffects(space="effect").fit(X[:, [0, 1, 3]], effects, np.array([0, 0]), None,
                                                relevant_entity=rel_entity, relevant_effect=rel_effect, layout=lay)
    assert delta.inputs_.tolist() == [1, 2, 9]
    np.testing.assert_allclose(delta.predict(e[:, [0, 1, 3]], np.array([0])), effects[1:])


def test_target_groups_predict_the_crane_as_a_state_and_the_scan_as_a_change() -> None:
    lay = grid_layout()          # features: 0-2 scan.mean, 3-8 phi_hist, 9 tension
    rel_entity, rel_effect = np.array([1, 9]), np.array([1, 9])
    p = NeighborEffects(target_groups=["crane"])
    assert p.input_features(rel_entity, rel_effect, lay).tolist() == [1, 9]
    # A lift of a 60 N box: the scan cell gets 0.5 nearer, the rope carries 60 N.
    X, effects = np.array([[2.0, 0.0]]), np.array([[-0.5, 60.0]])
    p.fit(X, effects, np.array([1]), None, relevant_entity=rel_entity, relevant_effect=rel_effect, layout=lay)
    # On a rope already carrying 20 N the tension becomes 60 N (not 80); the scan still moves by -0.5.
    np.testing.assert_allclose(p.predict(np.array([[3.0, 20.0]]), np.array([1])), [[-0.5, 40.0]])
    assert p.bounds_[0][1] <= 40.0 <= p.bounds_[1][1] and p.bounds_[1][1] == 60.0
    with pytest.raises(ConfigError, match="target_groups has 'rope'.*crane"):
        NeighborEffects(target_groups=["rope"]).fit(X, effects, np.array([1]), None, relevant_entity=rel_entity,
                                                    relevant_effect=rel_effect, layout=lay)


def test_the_null_class_predicts_no_change_at_all() -> None:
    X, effects, labels = data()
    p = NeighborEffects().fit(X, effects, labels, null_class=0)
    got = p.predict(np.array([[1.2, 0.0], [10.9, 0.0]]), np.array([0, 1]))
    np.testing.assert_array_equal(got[0], [0.0, 0.0])          # row 1's (1, -1) is its noise
    np.testing.assert_allclose(got[1], [11.0, -11.0])
    keep = NeighborEffects(null_is_zero=False).fit(X, effects, labels, null_class=0)
    np.testing.assert_allclose(keep.predict(np.array([[1.2, 0.0]]), np.array([0])), [[1.0, -1.0]])


def test_obstacle_space_finds_the_view_with_something_at_the_same_place_not_an_empty_one() -> None:
    # A 1 x 4 strip of closest returns: the floor at 2, 2, 1, 1 m everywhere it is free.
    lay = FeatureLayout([Block("scan.min", "scanner", (1, 4), 8.0), Block("crane.tension", "crane", (), 70.0)])
    floor = np.array([2.0, 2.0, 1.0, 1.0])
    views = np.array([floor, floor, floor, [0.5, 2.0, 1.0, 1.0], [2.0, 2.0, 1.0, 0.2]])
    X = np.column_stack([views, np.zeros(5)])
    effects = np.arange(5.0)[:, None]                   # each instance's effect is its row number
    query = np.array([[0.7, 2.0, 1.0, 1.0, 0.0]])       # something in cell 0, a little farther off
    rel_entity = np.array([2, 3, 4])                    # ReliefF left the cells beside the robot out

    def nearest(space: str) -> int:
        p = NeighborEffects(space=space, within_class=False)
        inputs = p.input_features(rel_entity, np.arange(4), lay)
        p.fit(X[:, inputs], effects, np.zeros(5, dtype=int), None,
              relevant_entity=rel_entity, relevant_effect=np.arange(4), layout=lay)
        assert p.inputs_.tolist() == ([0, 1, 2, 3, 4] if space == "obstacles" else rel_entity.tolist())
        return int(p.predict(query[:, p.inputs_], np.zeros(1, dtype=int))[0, 0])

    assert nearest("obstacles") == 3       # every cell is read: 0.2 m apart in cell 0
    assert nearest("entity") == 0          # the object's cell is not read: an empty view is as near as any
    X[3, 4] = 60.0                         # with a box hanging from the magnet it is another situation:
    assert nearest("obstacles") == 0       # the rope's tension (standardised) is read too
    no_scan = FeatureLayout([Block("scan.mean", "scanner", (1, 4), 8.0)])
    with pytest.raises(ConfigError, match="space=obstacles reads scan.min"):
        NeighborEffects(space="obstacles").input_features(rel_entity[:2], np.arange(4), no_scan)


def test_named_space_and_targets_predict_what_stood_under_the_magnet_as_a_state() -> None:
    lay = grid_layout()          # features: 0-2 scan.mean, 3-8 phi_hist, 9 tension
    # Cell 2 looks under the magnet: 0.45 over the floor, 0.30 over a box. Two loaded drops:
    # onto the floor (the box lands there, 0.45 -> 0.30) and onto a box (a stack, 0.30 -> 0.20).
    # Cells 0-1 (far off) happen to look like the query's in the floor drop.
    X = np.array([[1.0, 1.0, 0.45, 60.0], [3.0, 3.0, 0.30, 60.0]])      # on [0, 1, 2, 9]
    effects = np.array([[-0.15, -60.0], [-0.10, -60.0]])                 # on [2, 9]
    rel_entity, rel_effect = np.array([0, 1, 9]), np.array([2, 9])       # ReliefF left cell 2 out
    query = np.array([[1.0, 1.0, 0.30, 60.0]])                           # a box under the magnet

    def fitted(**params) -> NeighborEffects:
        p = NeighborEffects(within_class=False, target_groups=["crane"], **params)
        inputs = p.input_features(rel_entity, rel_effect, lay)
        cols = {c: i for i, c in enumerate([0, 1, 2, 9])}
        return p.fit(X[:, [cols[c] for c in inputs]], effects, np.zeros(2, dtype=int), None,
                     relevant_entity=rel_entity, relevant_effect=rel_effect, layout=lay)

    def after(p: NeighborEffects) -> float:
        cols = {c: i for i, c in enumerate([0, 1, 2, 9])}
        x = query[:, [cols[c] for c in p.inputs_]]
        return float(0.30 + p.predict(x, np.zeros(1, dtype=int))[0, 0])

    # ReliefF's features find the floor drop, and its change added to a box's view reads like a stack.
    assert after(fitted()) == pytest.approx(0.15)
    # Measured on what stands under the magnet (and the rope), the drop onto a box is nearest.
    named = fitted(space_features=["scan.mean[0,2]", "crane.tension"])
    assert named.inputs_.tolist() == [2, 9]
    assert after(named) == pytest.approx(0.20)
    # Predicted as a state, the cell reads what the nearest drop ended with, whatever it read before.
    state = fitted(target_features=["scan.mean[0,2]"])
    assert state.inputs_.tolist() == [0, 1, 2, 9]
    assert after(state) == pytest.approx(0.30)       # the floor drop's result: a box on the floor
    assert after(fitted(space_features=["scan.mean[0,2]", "crane.tension"],
                        target_features=["scan.mean[0,2]"])) == pytest.approx(0.20)
    with pytest.raises(ConfigError, match="unknown feature 'scan.nearest"):
        fitted(space_features=["scan.nearest[0,2]"])
    with pytest.raises(ConfigError, match="target_features must be a list of feature names"):
        fitted(target_features="scan.mean[0,2]")
