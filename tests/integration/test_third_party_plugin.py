"""A throwaway third-party plugin, installed (non-editable) into a temporary folder, plugs in
with no change to affexp: its clusterer is listed, selected by name, and its config is found;
its classifier's fitted state (a helper class it declares in ``affexp.trusted_types``) is
saved in and loaded from model files, and without the plugin such a file is refused."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

AFFEXP = Path(sys.executable).with_name("affexp")

PLUGIN = {
    "pyproject.toml": """
        [build-system]
        requires = ["setuptools>=68"]
        build-backend = "setuptools.build_meta"
        [project]
        name = "affexp-halfsplit"
        version = "0.0.7"
        dependencies = []
        [project.entry-points."affexp.clusterers"]
        halfsplit = "affexp_halfsplit:HalfSplit"
        [project.entry-points."affexp.classifiers"]
        centroids = "affexp_halfsplit:NearestCentroid"
        [project.entry-points."affexp.trusted_types"]
        halfsplit = "affexp_halfsplit:TRUSTED_TYPES"
        [project.entry-points."affexp.hydra_conf"]
        halfsplit = "affexp_halfsplit.conf"
        [tool.setuptools]
        packages = ["affexp_halfsplit", "affexp_halfsplit.conf"]
        [tool.setuptools.package-data]
        "affexp_halfsplit.conf" = ["**/*.yaml"]
    """,
    "affexp_halfsplit/__init__.py": '''
        """Splits samples at the median of one column: a clusterer nobody in affexp knows."""
        import numpy as np
        from sklearn.base import BaseEstimator, ClassifierMixin, ClusterMixin

        class HalfSplit(ClusterMixin, BaseEstimator):
            def __init__(self, column=0):
                self.column = column

            def fit(self, X, y=None):
                X = np.asarray(X)
                self.threshold_ = float(np.median(X[:, self.column]))
                self.labels_ = (X[:, self.column] > self.threshold_).astype(int)
                return self

            def predict(self, X):
                return (np.asarray(X)[:, self.column] > self.threshold_).astype(int)

        class Centroids:
            """The fitted state of NearestCentroid: a plain helper object, not an estimator."""
            def __init__(self, labels, means):
                self.labels, self.means = labels, means

        class NearestCentroid(ClassifierMixin, BaseEstimator):
            def __init__(self, shrink=0.0):
                self.shrink = shrink

            def fit(self, X, y):
                X, y = np.asarray(X, dtype=float), np.asarray(y)
                labels = np.unique(y)
                self.classes_ = labels
                self.centroids_ = Centroids(labels, np.array([X[y == c].mean(axis=0) for c in labels]))
                return self

            def predict(self, X):
                d = ((np.asarray(X, dtype=float)[:, None, :] - self.centroids_.means[None]) ** 2).sum(axis=2)
                return self.centroids_.labels[d.argmin(axis=1)]

        TRUSTED_TYPES = [Centroids]   # what a fitted NearestCentroid holds besides numpy and itself
    ''',
    "affexp_halfsplit/conf/__init__.py": "",
    "affexp_halfsplit/conf/clusterer/halfsplit.yaml": """
        # The third party's own option file: clusterer=halfsplit
        name: halfsplit
        column: 1
    """,
}


@pytest.fixture(scope="module")
def plugin_site(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("thirdparty")
    src = root / "src"
    for rel, text in PLUGIN.items():
        path = src / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text).lstrip())
    site = root / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps",
                    "--target", str(site), str(src)], check=True, capture_output=True)
    return site


def _run(args: list[str], site: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(site)}
    return subprocess.run(args, capture_output=True, text=True, env=env, timeout=300)


def test_plugins_lists_the_third_party_clusterer(plugin_site):
    out = _run([str(AFFEXP), "plugins"], plugin_site)
    assert out.returncode == 0, out.stderr
    line = next(ln for ln in out.stdout.splitlines() if " halfsplit " in f" {ln} " and ln.startswith("clusterer"))
    assert "affexp-halfsplit" in line and "0.0.7" in line and "ok" in line


def test_its_config_file_is_in_the_search_path_and_selectable(plugin_site):
    info = _run([str(AFFEXP), "--info", "searchpath"], plugin_site)
    assert "pkg://affexp_halfsplit.conf" in info.stdout, info.stdout + info.stderr
    job = _run([str(AFFEXP), "clusterer=halfsplit", "--cfg", "job"], plugin_site)
    assert job.returncode == 0, job.stderr
    assert "name: halfsplit" in job.stdout and "column: 1" in job.stdout


def test_registry_builds_it_by_name_and_it_passes_the_conformance_check(plugin_site):
    code = textwrap.dedent("""
        import numpy as np
        from affexp import registry
        from affexp.testing import check_clusterer
        est = registry.build("clusterer", {"name": "halfsplit", "column": 1})
        labels = est.fit_predict(np.array([[0, 1.0], [0, 5.0], [0, 2.0], [0, 9.0]]))
        print(type(est).__module__, labels.tolist())
        check_clusterer(registry.build("clusterer", {"name": "halfsplit"}))
    """)
    out = _run([sys.executable, "-c", code], plugin_site)
    assert out.returncode == 0, out.stderr
    assert "affexp_halfsplit [0, 1, 0, 1]" in out.stdout


def test_a_misspelled_option_fails_in_one_line_listing_the_choices(plugin_site):
    out = _run([str(AFFEXP), "clusterer=halfsplitt"], plugin_site)
    assert out.returncode == 2
    err = out.stderr.strip()
    assert err.count("\n") == 0, err
    assert "halfsplitt" in err and "halfsplit" in err and "kmeans" in err


SAVE = textwrap.dedent("""
    import sys
    import numpy as np
    from affexp import registry
    from affexp.learning import persistence
    from affexp.testing import check_classifier
    check_classifier(registry.build("classifier", {"name": "centroids"}))
    X = np.array([[0.0, 0.0], [0.1, 0.0], [5.0, 5.0], [5.1, 5.0]])
    est = registry.build("classifier", {"name": "centroids"}).fit(X, [0, 0, 1, 1])
    persistence.write(sys.argv[1], persistence.encode({"estimator": est}), kind="check")
    loaded = persistence.read(sys.argv[1], kind="check")[1]["estimator"]
    print(type(loaded.centroids_).__module__, loaded.predict(X).tolist())
""")

LOAD = textwrap.dedent("""
    import sys
    from affexp.errors import DataError
    from affexp.learning import persistence
    try:
        persistence.read(sys.argv[1], kind="check")
    except DataError as exc:
        print(exc)
""")


def test_a_plugin_estimators_declared_state_is_saved_and_loaded_and_refused_without_it(plugin_site, tmp_path):
    path = tmp_path / "plugin.affexp"
    out = _run([sys.executable, "-c", SAVE, str(path)], plugin_site)
    assert out.returncode == 0, out.stderr
    assert "affexp_halfsplit [0, 0, 1, 1]" in out.stdout
    # Without the plugin installed nothing trusts its types: one line naming the type and the fix.
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    alone = subprocess.run([sys.executable, "-c", LOAD, str(path)], capture_output=True, text=True, env=env, timeout=300)
    msg = alone.stdout.strip()
    assert alone.returncode == 0 and msg.count("\n") == 0, alone.stderr
    assert "holds type 'affexp_halfsplit.Centroids'" in msg or "holds type 'affexp_halfsplit.NearestCentroid'" in msg
    assert 'affexp.trusted_types' in msg and "does not trust" in msg
