"""The model file format: generic over dataclass fields, and loading runs no code from the file.

Each crafted file below is checked twice: affexp refuses it in one line without creating
the marker file, and - as the control that proves the file is a real attack - the naive
loader (pickle, numpy with allow_pickle, skops trusting what the file names) does create it.
"""

from __future__ import annotations

import io
import json
import pickle
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import skops.io as sio

from affexp.errors import DataError
from affexp.learning import persistence
from affexp.learning.classifiers import ConstantClassifier, svm
from affexp.learning.fit import fit_affordance_model
from affexp.learning.kmeans import KMeans
from affexp.learning.model import AffordanceModel
from affexp.testing.learning import synthetic_relations, thesis_layout


@pytest.fixture(scope="module")
def model():
    layout = thesis_layout(grid=8, bins=3)
    d = synthetic_relations(layout, 20, seed=2)
    return fit_affordance_model(d["entities"], d["effects"], d["actions"], layout, clusterer={"name": "kmeans", "n_clusters": 4},
                                classifier={"name": "svm"}, settings={"relieff": {"n_features": 30, "samples_per_class": 5}},
                                seed=0)


@dataclass
class Extended:
    """A stand-in for a future ActionModel: new fields of every supported kind."""

    name: str
    weights: np.ndarray
    estimator: Any
    clusterer: Any
    per_class: dict[str, np.ndarray] = field(default_factory=dict)
    shape: tuple[int, int] = (0, 0)
    score: float = float("nan")
    count: np.int64 = np.int64(0)
    note: str | None = None


def test_new_fields_of_any_supported_kind_need_no_format_change(tmp_path):
    x = np.random.default_rng(0).normal(size=(30, 3))
    y = np.arange(30) % 3
    value = Extended("lift", np.arange(6, dtype=np.float32).reshape(2, 3), svm().fit(x, y), KMeans(3, random_state=0).fit(x),
                     {"$odd": np.ones(2), "b": np.zeros((0, 4))}, (2, 3), float("nan"), np.int64(7), None)
    enc = persistence.encode({"items": [value], "inf": float("inf")}, dataclass_types=(Extended,))
    path = persistence.write(tmp_path / "x.affexp", enc, kind="test")
    meta, state, digest = persistence.read(path, kind="test", dataclass_types=(Extended,))
    got = state["items"][0]
    assert digest == enc.hash and state["inf"] == float("inf")
    assert got.weights.dtype == np.float32 and np.array_equal(got.weights, value.weights)
    np.testing.assert_array_equal(got.estimator.predict(x), value.estimator.predict(x))
    np.testing.assert_array_equal(got.clusterer.cluster_centers_, value.clusterer.cluster_centers_)
    assert set(got.per_class) == {"$odd", "b"} and got.per_class["b"].shape == (0, 4)
    assert got.shape == (2, 3) and np.isnan(got.score) and got.count == 7 and isinstance(got.count, np.int64)
    assert got.note is None
    # The JSON part is strict JSON (no NaN), and the archive holds only plain formats.
    names = zipfile.ZipFile(path).namelist()
    assert names[0] == "affexp.json" and all(n.endswith((".npy", ".skops")) for n in names[1:])
    json.loads(zipfile.ZipFile(path).read("affexp.json"), parse_constant=lambda c: pytest.fail(f"non-JSON {c}"))


def test_unsupported_values_are_refused_when_saving_naming_the_field():
    @dataclass
    class Bad:
        action: str
        thing: Any

    with pytest.raises(TypeError, match=r"lift\.thing of type builtins.set"):
        persistence.encode(Bad("lift", {1, 2}), dataclass_types=(Bad,))
    with pytest.raises(TypeError, match="object arrays"):
        persistence.encode(np.array([object()]))


def test_the_hash_depends_on_content_only(model, tmp_path):
    a = model.save(tmp_path / "a.affexp")
    b = AffordanceModel.load(a).save(tmp_path / "b.affexp")  # re-encoded in this process
    assert AffordanceModel.load(b).hash == AffordanceModel.load(a).hash == model.hash


def test_damaged_files_are_one_line_errors(model, tmp_path):
    path = model.save(tmp_path / "m.affexp")
    blob = path.read_bytes()
    cases = {"short": blob[: len(blob) // 2], "foreign": b"GIF89a" + blob[6:]}
    # Flip one byte inside an array's data: the zip CRC (or the content hash) catches it.
    info = next(i for i in zipfile.ZipFile(path).infolist() if i.filename.startswith("arrays/") and i.compress_size > 100)
    flipped = bytearray(blob)
    flipped[info.header_offset + 30 + len(info.filename) + len(info.extra) + info.compress_size // 2] ^= 0xFF
    cases["flipped"] = bytes(flipped)
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        zf.writestr("readme.txt", "a zip, but not a model")
    cases["zip"] = buf.getvalue()
    expected = {"short": "damaged or truncated", "foreign": "not an affexp model", "flipped": "altered|damaged",
                "zip": "not an affexp model"}
    for name, data in cases.items():
        (tmp_path / f"{name}.affexp").write_bytes(data)
        with pytest.raises(DataError, match=expected[name]) as err:
            AffordanceModel.load(tmp_path / f"{name}.affexp")
        assert "\n" not in str(err.value) and f"{name}.affexp" in str(err.value)


# ------------------------------------------------------------- crafted files
class _Touch:
    """Unpickling this creates ``path``: what an attacker's payload would do."""

    def __init__(self, path: Path):
        self.path = str(path)

    def __reduce__(self):
        return (Path.touch, (Path(self.path),))


def _replace(path: Path, out: Path, member: str, data: bytes) -> Path:
    with zipfile.ZipFile(path) as src, zipfile.ZipFile(out, "w") as dst:
        for info in src.infolist():
            dst.writestr(info, data if info.filename == member else src.read(info))
    return out


def _one_line_refusal(path: Path, marker: Path, *needles: str) -> str:
    with pytest.raises(DataError) as err:
        AffordanceModel.load(path)
    msg = str(err.value)
    assert "\n" not in msg and all(n in msg for n in needles), msg
    assert not marker.exists(), "loading ran the file's code"
    return msg


def test_an_old_pickle_format_file_is_refused_unread(tmp_path):
    marker = tmp_path / "pwned"
    payload = pickle.dumps(_Touch(marker))
    head = json.dumps({"sha256": __import__("hashlib").sha256(payload).hexdigest(), "size": len(payload)}).encode()
    path = tmp_path / "model.affexp"
    path.write_bytes(persistence.LEGACY_MAGIC + head + b"\n" + payload)  # its header hash is "right"
    _one_line_refusal(path, marker, "old pickle format", "python -m affexp.learning.legacy")
    pickle.loads(payload)  # the control: unpickling it does run code
    assert marker.exists()


def test_an_array_holding_a_pickle_is_refused(model, tmp_path):
    marker = tmp_path / "pwned"
    path = model.save(tmp_path / "m.affexp")
    buf = io.BytesIO()
    np.save(buf, np.array([_Touch(marker)], dtype=object), allow_pickle=True)
    crafted = _replace(path, tmp_path / "crafted.affexp", "arrays/0.npy", buf.getvalue())
    # The content hash is not what stops it: recompute it as an attacker would.
    _one_line_refusal(crafted, marker, "arrays/0.npy", "pickled")
    np.load(io.BytesIO(buf.getvalue()), allow_pickle=True)  # the control
    assert marker.exists()


def _skops_calling(command_arg: str) -> bytes:
    """A skops file whose one node makes skops call ``os.system(command_arg)``: a ``LossNode``
    (skops rebuilds it by calling the constructor the file names, with the file's arguments)."""
    arg = {"__class__": "str", "__module__": "builtins", "__loader__": "JsonNode",
           "content": json.dumps(command_arg), "is_json": True, "__id__": 2}
    node = {"__class__": "system", "__module__": "os", "__loader__": "LossNode", "__id__": 1,
            "__reduce__": {"args": {"__class__": "tuple", "__module__": "builtins", "__loader__": "TupleNode",
                                    "content": [arg], "__id__": 3}},
            "content": {"__class__": "dict", "__module__": "builtins", "__loader__": "DictNode", "content": {},
                        "key_types": {"__class__": "list", "__module__": "builtins", "__loader__": "ListNode",
                                      "content": [], "__id__": 5},
                        "__id__": 4}}
    real = zipfile.ZipFile(io.BytesIO(sio.dumps(ConstantClassifier().fit(np.zeros((2, 1)), [0, 0]))))
    schema = json.loads(real.read("schema.json"))
    schema = {**node, "protocol": schema["protocol"], "_skops_version": schema["_skops_version"]}
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        zf.writestr("schema.json", json.dumps(schema))
    return buf.getvalue()


def test_an_estimator_naming_an_untrusted_callable_is_refused(model, tmp_path):
    marker = tmp_path / "pwned"
    path = model.save(tmp_path / "m.affexp")
    blob = _skops_calling(f"touch {marker}")
    crafted = _replace(path, tmp_path / "crafted.affexp", "estimators/0.skops", blob)
    meta = json.loads(zipfile.ZipFile(crafted).read("affexp.json"))
    arrays, blobs = [], []
    with zipfile.ZipFile(crafted) as zf:
        for i in range(len(meta["arrays"])):
            arrays.append(np.lib.format.read_array(zf.open(f"arrays/{i}.npy")))
        blobs = [zf.read(f"estimators/{i}.skops") for i in range(len(meta["estimators"]))]
    meta["content_hash"] = persistence.content_hash(meta["state"], arrays, blobs)  # the attacker fixes the hash
    crafted = _replace(crafted, tmp_path / "crafted2.affexp", "affexp.json", json.dumps(meta).encode())
    msg = _one_line_refusal(crafted, marker, "'os.system'", "affexp.trusted_types", "move-forward")
    assert "does not trust" in msg
    sio.loads(blob, trusted=sio.get_untrusted_types(data=blob))  # the control: skops trusting the file
    assert marker.exists()


def test_a_file_naming_another_dataclass_is_refused(model, tmp_path):
    path = model.save(tmp_path / "m.affexp")
    meta = json.loads(zipfile.ZipFile(path).read("affexp.json"))
    meta["state"]["models"][0]["$dataclass"] = "Popen"
    arrays = []
    with zipfile.ZipFile(path) as zf:
        for i in range(len(meta["arrays"])):
            arrays.append(np.lib.format.read_array(zf.open(f"arrays/{i}.npy")))
        blobs = [zf.read(f"estimators/{i}.skops") for i in range(len(meta["estimators"]))]
    meta["content_hash"] = persistence.content_hash(meta["state"], arrays, blobs)
    crafted = _replace(path, tmp_path / "crafted.affexp", "affexp.json", json.dumps(meta).encode())
    with pytest.raises(DataError, match="'Popen', which this file kind does not hold"):
        AffordanceModel.load(crafted)


class _Unregistered(ConstantClassifier):
    """An estimator class nobody registered as a component or declared as trusted."""


def test_saving_an_untrusted_estimator_fails_at_once_naming_the_fix():
    est = _Unregistered().fit(np.zeros((2, 1)), [0, 0])
    with pytest.raises(TypeError, match=r"lift\.classifier: holds type '[\w.]*_Unregistered'.*affexp\.trusted_types"):
        persistence.encode({"m": {"lift": {"classifier": est}}})


def test_an_old_file_you_trust_converts_to_the_same_model(model, tmp_path):
    from affexp.learning.legacy import convert, main

    payload = pickle.dumps({"layout": model.layout.to_dict(), "models": list(model.models.values()),
                            "report": model.report}, protocol=5)
    head = json.dumps({"sha256": __import__("hashlib").sha256(payload).hexdigest(), "size": len(payload),
                       "layout_fingerprint": model.layout.fingerprint})
    old = tmp_path / "old.affexp"
    old.write_bytes(persistence.LEGACY_MAGIC + head.encode() + b"\n" + payload)
    new = convert(old)
    assert new == tmp_path / "old.v2.affexp" and AffordanceModel.load(new).hash == model.hash
    (tmp_path / "cut.affexp").write_bytes(old.read_bytes()[:-5])
    assert main([str(tmp_path / "cut.affexp"), str(tmp_path / "x.affexp")]) == 2 and not (tmp_path / "x.affexp").exists()
