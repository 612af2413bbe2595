"""AffordanceModel: batch predictions, save -> load, damaged files, and the learn stage."""

from pathlib import Path
from types import SimpleNamespace

import mlflow.artifacts
import numpy as np
import pytest

from affexp.errors import DataError
from affexp.learning.fit import fit_affordance_model
from affexp.learning.model import AffordanceModel
from affexp.stages.cache import is_complete
from affexp.stages.learn import MODEL_FILE, learn
from affexp.stages.model_ref import load_model_ref
from affexp.testing.learning import synthetic_relations, thesis_layout
from affexp.tracking import Tracker
from affexp.types import ACTIONS, Scene, SceneObject

CLUSTERER = {"name": "kmeans", "n_clusters": 5}
CLASSIFIER = {"name": "svm"}
SETTINGS = {"relieff": {"n_features": 40, "samples_per_class": 10}}


@pytest.fixture(scope="module")
def data():
    layout = thesis_layout(grid=8, bins=3)
    return layout, synthetic_relations(layout, 30, seed=4)


@pytest.fixture(scope="module")
def model(data):
    layout, d = data
    return fit_affordance_model(d["entities"], d["effects"], d["actions"], layout, clusterer=CLUSTERER,
                                classifier=CLASSIFIER, settings=SETTINGS, seed=0)


def test_predict_gives_prototypes_and_next_entities_for_a_batch(model, data):
    layout, d = data
    batch = d["entities"][:9]
    pred = model.predict(batch)
    assert tuple(pred) == ACTIONS == model.actions
    for a, p in pred.items():
        m = model[a]
        assert p.effect_id.shape == (9,) and p.prototype.shape == p.next_entity.shape == (9, layout.n_features)
        ids, effects = model.predict_action(a, batch)
        np.testing.assert_array_equal(ids, p.effect_id)
        np.testing.assert_array_equal(effects, p.prototype)
        np.testing.assert_allclose(p.next_entity, batch + p.prototype)
        outside = np.setdiff1d(np.arange(layout.n_features), m.relevant_effect)
        assert not p.prototype[:, outside].any()
        for i in range(9):
            np.testing.assert_allclose(p.prototype[i], model.prototype(a, p.effect_id[i]), atol=1e-6)
            np.testing.assert_allclose(p.prototype[i, m.relevant_effect], m.prototypes_mean[p.effect_id[i]], atol=1e-6)
    single_ids, single = model.predict_action("lift", batch[3])
    assert single_ids.shape == (1,) and single.shape == (1, layout.n_features)
    assert single_ids[0] == pred["lift"].effect_id[3]
    empty_ids, empty = model.predict_action("drop", batch[:0])
    assert empty_ids.shape == (0,) and empty.shape == (0, layout.n_features)


def test_training_predictions_match_labels_mostly(model, data):
    _, d = data
    for a in model.actions:
        m = model[a]
        ids, _ = model.predict_action(a, d["entities"][m.rows])
        assert np.mean(ids == m.labels) > 0.5
        assert m.relevant_entity.size == min(40, d["entities"].shape[1]) or m.n_classes == 1


def test_medoid_prototypes_are_member_effects(data):
    layout, d = data
    model = fit_affordance_model(d["entities"], d["effects"], d["actions"], layout, clusterer=CLUSTERER,
                                 classifier=CLASSIFIER, settings=dict(SETTINGS, prototype="medoid"), seed=0)
    for a in model.actions:
        m = model[a]
        for k in range(m.n_classes):
            row = m.medoid_rows[k]
            assert m.labels[list(m.rows).index(row)] == k
            np.testing.assert_array_equal(m.prototypes[k], d["effects"][row, m.relevant_effect])


def test_same_data_and_seed_give_the_same_model_hash(model, data):
    layout, d = data
    again = fit_affordance_model(d["entities"], d["effects"], d["actions"], layout, clusterer=CLUSTERER,
                                 classifier=CLASSIFIER, settings=SETTINGS, seed=0)
    other = fit_affordance_model(d["entities"], d["effects"], d["actions"], layout, clusterer=CLUSTERER,
                                 classifier=CLASSIFIER, settings=SETTINGS, seed=1)
    assert again.hash == model.hash
    assert other.hash != model.hash


def test_save_load_gives_identical_predictions(model, data, tmp_path):
    layout, d = data
    path = model.save(tmp_path / "m.affexp")
    loaded = AffordanceModel.load(path, layout=layout)
    assert loaded.hash == model.hash and loaded.actions == model.actions
    for a in model.actions:
        for x, y in zip(model.predict_action(a, d["entities"]), loaded.predict_action(a, d["entities"])):
            np.testing.assert_array_equal(x, y)
    assert loaded.summary() == model.summary()


def test_truncated_or_foreign_files_are_one_line_errors(model, tmp_path):
    # (every kind of damaged and crafted file: tests/unit/test_model_file.py)
    path = model.save(tmp_path / "m.affexp")
    blob = path.read_bytes()
    (tmp_path / "short.affexp").write_bytes(blob[:-10])
    with pytest.raises(DataError, match="truncated"):
        AffordanceModel.load(tmp_path / "short.affexp")
    (tmp_path / "x.affexp").write_bytes(b"PK\x03\x04 not a model")
    with pytest.raises(DataError, match="not an affexp model") as err:
        AffordanceModel.load(tmp_path / "x.affexp")
    assert "\n" not in str(err.value)
    with pytest.raises(DataError, match="does not exist"):
        AffordanceModel.load(tmp_path / "missing.affexp")


def test_a_different_feature_layout_is_refused(model, tmp_path):
    path = model.save(tmp_path / "m.affexp")
    with pytest.raises(DataError, match="feature layout"):
        AffordanceModel.load(path, layout=thesis_layout(grid=9, bins=3))


def test_an_action_without_any_effect_is_one_class(data):
    layout, d = data
    effects = np.array(d["effects"])
    lift = d["actions"] == "lift"
    effects[lift] = 0.0
    model = fit_affordance_model(d["entities"], effects, d["actions"], layout, clusterer=CLUSTERER,
                                 classifier=CLASSIFIER, settings=SETTINGS, seed=0)
    m = model["lift"]
    assert m.n_classes == 1 and m.relevant_effect.size == 0 and m.relevant_entity.size == 0
    ids, eff = model.predict_action("lift", d["entities"][:4])
    assert ids.tolist() == [0, 0, 0, 0] and not eff.any()
    assert model.report["actions"]["lift"]["relevant_effect_fraction"] == 0.0


def test_report_and_summary(model):
    r = model.report["actions"]["lift"]
    assert sum(r["class_sizes"]) == r["instances"] == 30
    assert np.array(r["confusion"]).sum() == r["n_test"] > 0
    assert 0.0 <= r["accuracy"] <= 1.0
    text = model.summary()
    assert "lift" in text and "10.86 %" in text  # the thesis' figure is printed alongside
    metrics = model.metrics()
    assert metrics["n_classes/lift"] == model["lift"].n_classes
    assert metrics["relevant_effect_fraction/drop"] == pytest.approx(model["drop"].relevant_effect.size / model.layout.n_features)


def _dataset(layout, d):
    scenes = [Scene(objects=(SceneObject("box" if b else "sphere", (0.2, 0.2, 0.2) if b else (0.2,), (x, y)),))
              for b, (x, y) in zip(d["box"], d["cells"] * 0.1)]
    return SimpleNamespace(layout=layout, entities=d["entities"], effects=d["effects"], actions=d["actions"],
                           hash="test", scenes=scenes, setting=np.arange(len(scenes)))


def test_learn_stage_saves_marks_complete_and_reuses(data, tmp_path, monkeypatch):
    from affexp.data import Dataset

    layout, d = data
    scenes = _dataset(layout, d).scenes
    ds = Dataset.from_arrays(tmp_path / "dataset", layout, d["entities"], d["effects"], d["actions"], scenes=scenes)
    tmp_path = tmp_path / "learn"
    tracker = Tracker.disabled()
    first = learn(ds, SETTINGS, CLUSTERER, CLASSIFIER, 0, tmp_path, tracker=tracker)
    assert is_complete(tmp_path) and (tmp_path / MODEL_FILE).is_file()

    def no_refit(*args, **kwargs):
        raise AssertionError("a complete stage directory must be loaded, not refitted")

    monkeypatch.setattr("affexp.stages.learn.fit_affordance_model", no_refit)
    second = learn(ds, SETTINGS, CLUSTERER, CLASSIFIER, 0, tmp_path, tracker=tracker)
    assert second.hash == first.hash


def test_learn_stage_logs_to_mlflow(data, tmp_path):
    pytest.importorskip("mlflow")
    layout, d = data
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    tracker = Tracker.start(uri, "learn-test")
    model = learn(_dataset(layout, d), SETTINGS, CLUSTERER, CLASSIFIER, 0, tmp_path / "stage", tracker=tracker,
                  register_as="affexp-test")
    run = tracker.client.get_run(tracker.run_id)
    assert run.data.metrics["learn/n_classes/lift"] == model["lift"].n_classes
    assert "learn/accuracy/move-forward" in run.data.metrics
    figs = {a.path for a in tracker.client.list_artifacts(tracker.run_id, "learn")}
    assert {"learn/relevant_effect_cells.png", "learn/effect_classes_lift.png", "learn/report.json"} <= figs
    # The model is the run's logged MLflow model "model", registered as version 1.
    assert run.data.tags["learn.registered_model"] == "affexp-test/1"
    (logged,) = tracker.client.search_logged_models([run.info.experiment_id])
    assert logged.name == "model" and logged.source_run_id == tracker.run_id and logged.tags["affexp.model_hash"] == model.hash
    local = Path(mlflow.artifacts.download_artifacts(logged.artifact_location, dst_path=str(tmp_path / "dl")))
    assert {"MLmodel", "data/model.affexp", "input_example.json", "requirements.txt"} <= {
        str(p.relative_to(local)) for p in local.rglob("*") if p.is_file()}
    assert AffordanceModel.load(local / "data" / "model.affexp").hash == model.hash
    version = tracker.client.get_model_version("affexp-test", "1")
    assert version.run_id == tracker.run_id and version.source == logged.artifact_location
    cfg = {"tracking": {"uri": uri}}
    for ref in (f"runs:/{tracker.run_id}/model", tracker.run_id, "models:/affexp-test/1", "models:/affexp-test/latest",
                f"models:/{logged.model_id}", str(local)):
        assert load_model_ref(ref, cfg).hash == model.hash, ref


def test_figures_show_each_action_s_relevant_fraction_per_cell_and_each_class_s_prototypes(model, data):
    from affexp.learning import figures

    layout, d = data
    kinds = ["scan.min", "scan.max", "scan.mean", "scan.phi_hist", "scan.theta_hist"]
    fig = figures.relevant_cells(model, "entity")
    image = np.ma.filled(fig.axes[0].images[0].get_array(), np.nan)
    h, w = layout.grid("scan.min", np.zeros(layout.n_features)).shape[:2]
    assert image.shape == (len(model.actions) * (h + 1) - 1, len(kinds) * (w + 1) - 1)
    assert [t.get_text() for t in fig.axes[0].get_xticklabels()] == kinds
    for r, a in enumerate(model.actions):  # tile (action, kind): the relevant share of the cell's features
        mask = np.zeros(layout.n_features)
        mask[model[a].relevant_entity] = 1.0
        for c, kind in enumerate(kinds):
            grid = layout.grid(kind, mask)
            want = grid.reshape(h, w, -1).mean(axis=2)
            np.testing.assert_allclose(image[r * (h + 1):r * (h + 1) + h, c * (w + 1):c * (w + 1) + w], want)
    assert np.isnan(image[h]).all() and np.isnan(image[:, w]).all()  # a gap between tiles
    assert figures.largest_classes(model, "lift", 2) == np.argsort(-model["lift"].class_sizes, kind="stable")[:2].tolist()
    fig = figures.effect_classes(model, "lift", classes=[0, 1], positions=d["cells"] * 0.1, boxes=d["box"])
    positions, prototypes = fig.axes[:2], fig.axes[-1]
    assert len(fig.axes) == 3 and [ax.get_ylabel() for ax in positions] == [
        f"class {k} ({int((model['lift'].labels == k).sum())})" for k in (0, 1)]
    tiles = np.ma.filled(prototypes.images[0].get_array(), np.nan)
    m = model["lift"]
    dense = np.zeros(layout.n_features)
    dense[m.relevant_effect] = m.prototypes_medoid[1]
    np.testing.assert_allclose(tiles[h + 1:, w + 1:], layout.grid("scan.mean", dense))  # class 1, medoid


def test_effect_bounds_contain_every_prediction(model, data):
    layout, d = data
    low, high = model.effect_bounds()
    assert low.shape == high.shape == (layout.n_features,) and np.all(low <= 0) and np.all(high >= 0)
    for a in model.actions:
        _, eff = model.predict_action(a, d["entities"])
        assert np.all(eff >= low - 1e-6) and np.all(eff <= high + 1e-6)
    dense = np.array([model.prototype(a, k) for a in model.actions for k in range(model[a].n_classes)])
    np.testing.assert_allclose(low, np.minimum(dense.min(axis=0), 0.0))
    np.testing.assert_allclose(high, np.maximum(dense.max(axis=0), 0.0))


def test_learning_from_the_store_reads_blocks_and_gives_the_same_model(model, data, tmp_path, monkeypatch):
    """The dataset's block-wise views learn exactly what in-memory arrays learn, and the
    learner never asks for the whole matrix."""
    from affexp.data import Dataset
    from affexp.data.matrix import FeatureMatrix

    layout, d = data
    ds = Dataset.from_arrays(tmp_path / "d", layout, d["entities"], d["effects"], d["actions"])
    reads = []
    block = FeatureMatrix.block

    def spy(self, rows, cols=None):
        out = block(self, rows, cols)
        reads.append(out.size)
        return out

    monkeypatch.setattr(FeatureMatrix, "block", spy)
    monkeypatch.setattr(FeatureMatrix, "__array__", lambda *a, **k: pytest.fail("the full matrix was read"))
    again = fit_affordance_model(ds.entities, ds.effects, ds.actions, layout, clusterer=CLUSTERER,
                                 classifier=CLASSIFIER, settings=SETTINGS, seed=0)
    assert again.hash == model.hash
    assert reads and max(reads) < len(ds) * layout.n_features / len(ACTIONS) + 1  # at most one action's rows
