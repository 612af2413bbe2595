"""The model file at thesis size: size, save and load time, against a pickle of the same model.

Run: ``.venv/bin/python tests/benchmarks/bench_model_file.py [--model FILE] [--per-action N]``.
``--model`` takes a model file (the current format, or an old pickle-format file - which this
script, and only this script, unpickles to compare); without it a model is fitted on synthetic
relation instances with the thesis' layout (35 103 features, ``--per-action`` instances per
action, the default learn config). Prints, for the current format (deflate level 1) and the
same format uncompressed, and for a plain pickle of the same state (what affexp's first
format held): file size, best save and load time of 3, and peak RSS.
"""

from __future__ import annotations

import argparse
import pickle
import resource
import sys
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from timing import best_of, timed  # noqa: E402

from affexp.learning import persistence  # noqa: E402
from affexp.learning.model import AffordanceModel  # noqa: E402

CONF = Path(__file__).resolve().parents[2] / "conf"


def _model(args: argparse.Namespace) -> AffordanceModel:
    if args.model:
        head = Path(args.model).read_bytes()[: len(persistence.LEGACY_MAGIC)]
        if head == persistence.LEGACY_MAGIC:
            from affexp.features.layout import FeatureLayout
            from affexp.learning.legacy import read_legacy

            state = read_legacy(args.model)["state"]
            return AffordanceModel(FeatureLayout.from_dict(state["layout"]), {m.action: m for m in state["models"]},
                                   state["report"])
        return AffordanceModel.load(args.model)
    from affexp.learning.fit import fit_affordance_model
    from affexp.testing.learning import synthetic_relations, thesis_layout

    layout = thesis_layout()
    d = synthetic_relations(layout, args.per_action, seed=0)
    return fit_affordance_model(d["entities"], d["effects"], d["actions"], layout,
                                clusterer=yaml.safe_load((CONF / "clusterer" / "kmeans.yaml").read_text()),
                                classifier=yaml.safe_load((CONF / "classifier" / "svm.yaml").read_text()),
                                settings=yaml.safe_load((CONF / "learn" / "default.yaml").read_text()), seed=0)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", help="a model file (current or old pickle format)")
    ap.add_argument("--per-action", type=int, default=1000)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    model = _model(args)
    n_sv = sum(len(getattr(model[a].classifier[-1], "support_", [])) for a in model.actions
               if hasattr(model[a].classifier, "steps"))
    print(f"model {model.hash}: {len(model.actions)} actions, {model.layout.n_features} features, {n_sv} support vectors")
    state = model._state()
    entities = np.random.default_rng(0).random((64, model.layout.n_features))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for label, compression in (("affexp (deflate 1)", zipfile.ZIP_DEFLATED), ("affexp (stored)", zipfile.ZIP_STORED)):
            path = Path(tmp) / f"{compression}.affexp"
            persistence.COMPRESSION = compression
            fresh = lambda: AffordanceModel(model.layout, model.models, model.report)  # noqa: E731 - re-encodes
            t_save = best_of(lambda: fresh().save(path), args.repeats)
            loaded, t_load = timed(lambda: AffordanceModel.load(path), args.repeats)
            for a in model.actions:
                assert np.array_equal(loaded.predict_action(a, entities)[0], model.predict_action(a, entities)[0])
            rows.append((label, path.stat().st_size, t_save, t_load))
        persistence.COMPRESSION = zipfile.ZIP_DEFLATED
        path = Path(tmp) / "state.pickle"
        t_save = best_of(lambda: path.write_bytes(pickle.dumps(state, protocol=5)), args.repeats)
        t_load = best_of(lambda: pickle.loads(path.read_bytes()), args.repeats)  # noqa: S301 - our own file
        rows.append(("pickle (old format)", path.stat().st_size, t_save, t_load))
    print(f"\n{'format':<22} {'size MB':>8} {'save s':>7} {'load s':>7} {'load vs pickle':>15}")
    for label, size, t_save, t_load in rows:
        print(f"{label:<22} {size / 1e6:>8.1f} {t_save:>7.2f} {t_load:>7.3f} {t_load / rows[-1][3]:>14.1f}x")
    print(f"peak RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6:.2f} GB")


if __name__ == "__main__":
    main()
