"""learn.always_relevant and the neighbours' group weights: the crane kept and made to count."""

from __future__ import annotations

import numpy as np
import pytest
from omegaconf import OmegaConf

from affexp.errors import ConfigError
from affexp.features.layout import Block, FeatureLayout
from affexp.learning.effect_predictors import NeighborEffects
from affexp.learning.settings import LearnSettings
from affexp.pipeline import learn_key
from affexp.testing.learning import fit_synthetic, synthetic_relations, thesis_layout


@pytest.fixture(scope="module")
def data():
    layout = thesis_layout(grid=8, bins=3)
    return layout, synthetic_relations(layout, 24, seed=3)


def _fit(data, **extra):
    return fit_synthetic(*data, extra, effect_predictor={"name": "neighbors"})


def test_the_named_groups_join_relieffs_features_for_every_action(data):
    layout, d = data
    plain, kept = _fit(data), _fit(data, always_relevant=["crane", "encoders"])
    sensors = np.flatnonzero(layout.group_mask("crane") | layout.group_mask("encoders"))
    assert sensors.size >= 2
    assert any(not set(sensors) <= set(plain[a].relevant_entity) for a in plain.actions)  # ReliefF left some out
    for action in plain.actions:
        before, after = set(plain[action].relevant_entity), set(kept[action].relevant_entity)
        assert before <= after and set(sensors) <= after and after - before <= set(sensors)
        groups = kept.report["actions"][action]["relevant_entity_groups"]
        assert groups["crane"] == int(layout.group_mask("crane").sum())
        # the classifier and the neighbours read them: predicting works on the wider inputs
        ids, _ = kept.predict_action(action, d["entities"][:3])
        assert len(ids) == 3
    assert kept.report["settings"]["always_relevant"] == ["encoders", "crane"]


def test_groups_given_per_action_join_only_those_actions_features(data):
    layout, _ = data
    plain, kept = _fit(data), _fit(data, always_relevant={"lift": ["crane"]})
    assert set(np.flatnonzero(layout.group_mask("crane"))) <= set(kept["lift"].relevant_entity)
    for action in plain.actions:
        if action != "lift":
            assert np.array_equal(kept[action].relevant_entity, plain[action].relevant_entity)
    assert kept.report["settings"]["always_relevant"] == {"lift": ["crane"]}


def test_an_action_s_own_effect_predictor_lays_its_keys_over_the_group_s(data):
    first, others = "lift", ["drop", "move-forward", "turn-left", "turn-right"]
    own = _fit(data, always_relevant={first: ["crane"]},
               action_effect_predictors={first: {"group_weights": {"crane": 100}}})
    assert sorted(own.actions) == sorted([first, *others])
    assert own[first].effect_predictor.group_weights == {"crane": 100}
    assert own[first].effect_predictor.n_neighbors == 1          # the rest is effect_predictor's
    assert all(own[a].effect_predictor.group_weights is None for a in others)
    whole = _fit(data, action_effect_predictors={first: "prototype"})
    assert type(whole[first].effect_predictor).__name__ != type(whole[others[0]].effect_predictor).__name__


@pytest.mark.parametrize("settings", [{"always_relevant": {"fly": ["crane"]}},
                                      {"action_effect_predictors": {"fly": {"n_neighbors": 3}}}])
def test_per_action_settings_naming_an_unknown_action_fail_listing_the_actions(data, settings):
    with pytest.raises(ConfigError, match=r"name action\(s\) \['fly'\].*its actions are"):
        _fit(data, **settings)


def test_an_unknown_effect_predictor_for_one_action_fails_before_fitting(data):
    with pytest.raises(ConfigError, match="nearest_ghost"):
        _fit(data, action_effect_predictors={"lift": "nearest_ghost"})


@pytest.mark.parametrize("bad", ["crane", ["rope"], [3], {"lift": "crane"}, {"lift": ["rope"]}])
def test_anything_but_a_list_of_sensor_groups_is_a_config_error(bad):
    with pytest.raises(ConfigError, match="learn.always_relevant is a list of sensor groups"):
        LearnSettings.from_mapping({"always_relevant": bad})


def _crane_layout() -> FeatureLayout:
    return FeatureLayout([Block("scan.mean", "scanner", (1, 3), 8.0), Block("crane.tension", "crane", (), 70.0)])


def test_a_weighted_crane_picks_the_neighbour_with_the_same_load():
    # Training: an empty crane over a box a little farther off (lifted: the rope takes 60 N),
    # and a loaded crane over a box at the query's distance (lift does nothing).
    X = np.array([[1.0, 1.0, 1.0, 0.0], [1.2, 1.2, 1.2, 60.0]])
    effects = np.array([[0.0, 0.0, 0.0, 60.0], [0.0, 0.0, 0.0, 0.0]])
    query = np.array([[1.2, 1.2, 1.2, 0.0]])            # the box of the second, the crane of the first
    feats = np.arange(4)

    def nearest(**params):
        p = NeighborEffects(within_class=False, **params)
        p.fit(X, effects, np.zeros(2, dtype=int), None, relevant_entity=feats, relevant_effect=feats,
              layout=_crane_layout())
        return int(p.neighbors(query, None)[0][0, 0])

    # standardised: three scan columns 2 apart (12) against one tension column 2 apart (4)
    assert nearest() == 1
    assert nearest(group_weights={"crane": 100}) == 0     # 12 against 400
    assert nearest(group_weights={"crane": 1}) == 1
    with pytest.raises(ConfigError, match="group_weights has 'rope'"):
        nearest(group_weights={"rope": 2})
    with pytest.raises(ConfigError, match="group_weights must map sensor groups to weights >= 0"):
        nearest(group_weights={"crane": -1})


def _key(**changes):
    cfg = OmegaConf.create({"learn": {"prototype": "mean", **changes.get("learn", {})}, "clusterer": {"name": "kmeans"},
                            "classifier": {"name": "svm"}, "seed": 0,
                            "effect_predictor": {"name": "neighbors", **changes.get("effect_predictor", {})}})
    return learn_key(cfg, "data")


def test_empty_settings_leave_the_model_key_as_before_they_existed():
    assert _key(learn={"always_relevant": [], "action_effect_predictors": None},
                effect_predictor={"group_weights": {}}) == _key()
    assert _key(effect_predictor={"space_features": [], "target_features": []}) == _key()
    assert _key(effect_predictor={"space_features": ["crane.tension"]}) != _key()
    assert _key(learn={"always_relevant": None, "action_effect_predictors": {}}) == _key()
    assert _key(learn={"action_effect_predictors": {"lift": {"group_weights": {"crane": 100}}}}) != _key()
    assert _key(learn={"always_relevant": ["crane"]}) != _key()
    assert _key(effect_predictor={"group_weights": {"crane": 100}}) != _key()
