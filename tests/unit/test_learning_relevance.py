"""The 2 %/2 % rule (thesis 6.2.1) and the group weighting of effect columns (6.2.2)."""

import numpy as np
import pytest

from affexp.errors import ConfigError
from affexp.features.layout import Block, FeatureLayout
from affexp.learning import relevance, weighting
from affexp.learning.settings import LearnSettings


@pytest.fixture
def layout():
    return FeatureLayout([Block("scan.mean", "scanner", (2, 2), 10.0),
                          Block("encoder.translation", "encoders", (), 1.0),
                          Block("crane.tension", "crane", (), 20.0)])


def hand_made(n=100):
    e = np.zeros((n, 6), np.float32)
    e[:2, 0] = 0.21          # > 2 % of 10 in exactly 2 % of instances -> relevant
    e[5, 1] = 0.21           # changed in one instance only -> not relevant
    e[:50, 2] = 0.2          # exactly 2 %: not "more than" -> never changed
    e[10:13, 3] = -0.5       # negative changes count by magnitude -> relevant
    e[:, 4] = 0.019          # every instance, but below 2 % of 1.0
    e[:, 5] = 0.5            # crane: 0.5 N of 20 N is 2.5 % -> relevant
    return e


def test_two_percent_rule_on_hand_made_effects(layout):
    e = hand_made()
    counts = relevance.change_counts(e, np.arange(100), layout.max_change, 0.02)
    assert counts.tolist() == [2, 1, 0, 3, 0, 100]
    assert relevance.relevant_features(counts, 100, 0.02).tolist() == [0, 3, 5]


def test_thresholds_are_configurable(layout):
    e = hand_made()
    counts = relevance.change_counts(e, np.arange(100), layout.max_change, 0.01)
    assert counts.tolist() == [2, 1, 50, 3, 100, 100]
    assert relevance.relevant_features(counts, 100, 0.03).tolist() == [2, 3, 4, 5]


def test_rows_select_the_action_and_chunks_do_not_matter(layout, monkeypatch):
    e = hand_made(1100)
    rows = np.arange(0, 1100, 2)
    monkeypatch.setattr(relevance, "_ROWS_PER_CHUNK", 7)
    small = relevance.change_counts(e, rows, layout.max_change, 0.02)
    monkeypatch.setattr(relevance, "_ROWS_PER_CHUNK", 10_000)
    assert small.tolist() == relevance.change_counts(e, rows, layout.max_change, 0.02).tolist() == [1, 0, 0, 2, 0, 550]


def test_a_smaller_max_change_of_one_kind_makes_its_small_changes_count(layout):
    """learn.relevance_max_change: scan.mean's 0.19 (1.9 % of 10) counts at a maximum of 5."""
    e = hand_made()
    e[:3, 1] = 0.19
    limits = relevance.max_changes(layout, {"scan.mean": 5.0})
    assert limits.tolist() == [5.0, 5.0, 5.0, 5.0, 1.0, 20.0]
    assert relevance.change_counts(e, np.arange(100), layout.max_change, 0.02).tolist()[:4] == [2, 1, 0, 3]
    assert relevance.change_counts(e, np.arange(100), limits, 0.02).tolist()[:4] == [2, 4, 50, 3]
    assert relevance.max_changes(layout, None).tolist() == layout.max_change.tolist()
    with pytest.raises(ConfigError, match=r"relevance_max_change: unknown feature 'scan\.min'.*scan\.mean"):
        relevance.max_changes(layout, {"scan.min": 2.0})
    with pytest.raises(ConfigError, match="relevance_max_change"):
        LearnSettings.from_mapping({"relevance_max_change": {"scan.mean": 0.0}})
    with pytest.raises(ConfigError, match="relevance_max_change must map feature kinds"):
        LearnSettings.from_mapping({"relevance_max_change": {"scan.mean": "2 m"}})
    assert LearnSettings.from_mapping({"relevance_max_change": {"scan.mean": 2}}).relevance_max_change == {"scan.mean": 2.0}


def test_a_learned_model_gets_the_small_changes_as_relevant_features():
    """Through the learning stage: the distance kinds' smaller maximum adds features, never drops any."""
    from affexp.learning.fit import fit_affordance_model
    from affexp.testing.learning import synthetic_relations, thesis_layout

    layout = thesis_layout(grid=8, bins=3)
    d = synthetic_relations(layout, 20, seed=2)
    common = dict(clusterer={"name": "kmeans", "n_clusters": 4}, classifier={"name": "svm"}, seed=0)
    base = {"relieff": {"n_features": 30, "samples_per_class": 5}}
    thesis = fit_affordance_model(d["entities"], d["effects"], d["actions"], layout, settings=base, **common)
    near = fit_affordance_model(d["entities"], d["effects"], d["actions"], layout, **common,
                                settings={**base, "relevance_max_change": {"scan.min": 0.5, "scan.mean": 0.5}})
    grew = 0
    for a in thesis.actions:
        before, after = set(thesis[a].relevant_effect.tolist()), set(near[a].relevant_effect.tolist())
        assert before <= after
        added = sorted(after - before)
        assert all(layout.name(i).startswith(("scan.min", "scan.mean")) for i in added)
        grew += len(added)
    assert grew > 0


def test_min_changed_instances_rounds_up_and_needs_one():
    assert relevance.min_changed_instances(100, 0.02) == 2
    assert relevance.min_changed_instances(101, 0.02) == 3
    assert relevance.min_changed_instances(10, 0.0) == 1


def test_scaled_distance_is_the_group_weighted_sum(layout):
    rng = np.random.default_rng(0)
    feats = np.array([0, 1, 3, 4, 5])
    weights = {"scanner": 2.0, "encoders": 0.5, "crane": 1.0}
    scale = weighting.column_scale(layout, feats, weights)
    x, y = rng.normal(size=(2, 5))
    got = np.sum((x * scale - y * scale) ** 2)
    d = (x - y) / layout.max_change[feats]
    want = 2.0 * np.sum(d[:3] ** 2) / 3 + 0.5 * d[3] ** 2 / 1 + 1.0 * d[4] ** 2 / 1
    assert got == pytest.approx(want)
    assert weighting.relevant_groups(layout, feats) == {"scanner": 3, "encoders": 1, "crane": 1}


def test_settings_reject_unknown_keys_and_bad_values():
    with pytest.raises(ConfigError, match="change_treshold"):
        LearnSettings.from_mapping({"change_treshold": 0.02})
    with pytest.raises(ConfigError, match="prototype"):
        LearnSettings.from_mapping({"prototype": "median"})
    with pytest.raises(ConfigError, match="group_weights"):
        LearnSettings.from_mapping({"group_weights": {"lidar": 1.0}})
    s = LearnSettings.from_mapping({"group_weights": {"crane": 3.0}, "relieff": {"n_features": 7}})
    assert s.group_weights == {"scanner": 1.0, "encoders": 1.0, "crane": 3.0}
    assert (s.relieff.n_features, s.relieff.samples_per_class) == (7, 20)


def test_default_config_file_matches_the_settings_defaults():
    from pathlib import Path

    import yaml

    conf = Path(__file__).resolve().parents[2] / "conf" / "learn" / "default.yaml"
    assert LearnSettings.from_mapping(yaml.safe_load(conf.read_text())) == LearnSettings()
