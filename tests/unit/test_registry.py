"""The registry builds components by name from entry points, lazily, with one-line errors."""

from __future__ import annotations

import sys
from importlib import metadata

import pytest
from sklearn.cluster import KMeans as SkKMeans

from affexp import registry
from affexp.errors import ConfigError, UnknownComponentError


def test_builtins_are_registered_through_entry_points():
    assert {"kmeans", "sklearn_kmeans", "agglomerative", "gaussian_mixture"} <= set(registry.available("clusterer"))
    assert {"svm", "random_forest"} <= set(registry.available("classifier"))
    assert {"bfs", "best_first"} <= set(registry.available("planner"))
    assert "range_grid" in registry.available("features")
    assert "kinematic" in registry.available("simulator")


def test_build_passes_params_and_returns_the_estimator_unchanged():
    est = registry.build("clusterer", {"name": "sklearn_kmeans", "n_clusters": 3, "n_init": 1})
    assert isinstance(est, SkKMeans)
    assert est.get_params()["n_clusters"] == 3


def test_unknown_name_lists_the_available_ones():
    with pytest.raises(UnknownComponentError) as err:
        registry.build("clusterer", {"name": "kmeens"})
    msg = str(err.value)
    assert "kmeens" in msg and "kmeans" in msg and "agglomerative" in msg
    assert "\n" not in msg


def test_unknown_parameter_is_a_config_error_naming_it():
    with pytest.raises(ConfigError, match="no parameter 'nclusters'"):
        registry.build("clusterer", {"name": "sklearn_kmeans", "nclusters": 3})


def test_target_paths_are_refused():
    with pytest.raises(ConfigError, match="_target_"):
        registry.build("clusterer", {"name": "sklearn_kmeans", "_target_": "os.system"})


def test_unknown_group_is_a_config_error():
    with pytest.raises(ConfigError, match="groups are"):
        registry.available("regressor")


def test_plugins_are_imported_only_when_selected(monkeypatch):
    """Listing names imports nothing; a broken plugin fails only when it is asked for."""
    broken = metadata.EntryPoint(name="broken", value="affexp_no_such_module:Thing", group="affexp.clusterers")
    real = metadata.entry_points

    def fake(**kw):
        eps = list(real(**kw))
        return eps + [broken] if kw.get("group") == "affexp.clusterers" else eps

    monkeypatch.setattr(metadata, "entry_points", fake)
    names = registry.available("clusterer")
    assert "broken" in names and "affexp_no_such_module" not in sys.modules
    assert isinstance(registry.build("clusterer", {"name": "sklearn_kmeans"}), SkKMeans)
    with pytest.raises(UnknownComponentError, match="cannot be imported.*reinstall"):
        registry.build("clusterer", {"name": "broken"})
