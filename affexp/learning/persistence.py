"""The model file format: a zip archive whose loading runs no code from the file.

::

    model.affexp                 a zip archive (``unzip -l`` lists it)
      affexp.json                format, version, kind, content hash and the state as JSON
      arrays/<i>.npy             every numpy array, in NumPy's own .npy format (what .npz holds)
      estimators/<i>.skops       every fitted estimator, in skops' format

The state (an :class:`~affexp.learning.model.AffordanceModel`'s layout, report and
per-action :class:`~affexp.learning.model.ActionModel`, or a macro set) is encoded
*generically* by value type, so a new dataclass field needs no format change:

* numpy arrays (and numpy scalars) -> ``arrays/``, read back with ``allow_pickle=False``;
* fitted estimators (anything with ``get_params``) -> ``estimators/``, loaded by
  ``skops.io`` with an explicit list of trusted types (:mod:`affexp.learning.trust`);
* dataclasses -> their fields, rebuilt only as one of the dataclasses the caller names
  (the file names a dataclass, it never names an import path);
* ``None``, bools, numbers, strings, lists, tuples and string-keyed dicts -> JSON.

Anything else is refused when saving, naming the field. Loading checks the zip's CRCs and
the content hash (accidents: a truncated copy, a flipped byte) and refuses, in one line,
object arrays (pickles), types nobody trusted and old pickle-format files. The content
hash is stored inside the file, so it detects damage, not a deliberate edit: safety comes
from never executing what the file says, not from the hash.
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import math
import zipfile
import zlib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from affexp.errors import DataError
from affexp.files import atomic_file

FORMAT = "affexp-model"
VERSION = 2
META = "affexp.json"
#: How the first (pickle) format began; such files are refused, never unpickled.
LEGACY_MAGIC = b"AFFEXP-MODEL 1\n"
_TAG = "$"  # keys of JSON objects that stand for a non-JSON value start with it
#: Deflate at its fastest level: halves a thesis-size model (49 -> 23 MB) for about a second
#: more when saving and a third of one when loading (tests/benchmarks/bench_model_file.py).
COMPRESSION, COMPRESS_LEVEL = zipfile.ZIP_DEFLATED, 1
_EPOCH = (1980, 1, 1, 0, 0, 0)  # fixed zip timestamps for our own members


@dataclass
class Encoded:
    """A state split into JSON, arrays and serialised estimators, with its content hash."""

    tree: Any
    arrays: list[np.ndarray] = field(default_factory=list)
    estimators: list[bytes] = field(default_factory=list)
    estimator_info: list[dict[str, str]] = field(default_factory=list)

    @cached_property
    def hash(self) -> str:
        return content_hash(self.tree, self.arrays, self.estimators)


def content_hash(tree: Any, arrays: Iterable[np.ndarray], estimators: Iterable[bytes]) -> str:
    """SHA-256 of the canonical JSON, every array's dtype, shape and bytes, and every
    estimator's content (:func:`_estimator_digest`), so that equal models hash equal."""
    h = hashlib.sha256(_canonical(tree))
    for a in arrays:
        a = _c_order(a)
        h.update(f"|{a.dtype.str}{a.shape}|".encode())
        h.update(a.data if a.size else b"")
    for blob in estimators:
        h.update(b"|" + _estimator_digest(blob))
    return h.hexdigest()


def _estimator_digest(blob: bytes) -> bytes:
    """A digest of a skops file's *content*: skops names nodes and array files by ``id()``,
    refers to an object it met before by that id and stamps zip times, so the schema is
    hashed with references expanded, ids dropped and array files replaced by their bytes'
    hash - the same estimator gives the same digest in any process, shared objects or not."""
    try:
        with zipfile.ZipFile(io.BytesIO(blob)) as zf:
            schema = json.loads(zf.read("schema.json"))
            nodes: dict[Any, Any] = {}

            def index(node: Any) -> None:
                if isinstance(node, dict):
                    if "__id__" in node and node.get("__loader__") != "CachedNode":
                        nodes.setdefault(node["__id__"], node)
                    for v in node.values():
                        index(v)
                elif isinstance(node, list):
                    for v in node:
                        index(v)

            def canon(node: Any, depth: int = 0) -> Any:
                if depth > 200:
                    raise ValueError("schema nesting too deep")
                if isinstance(node, list):
                    return [canon(v, depth + 1) for v in node]
                if not isinstance(node, dict):
                    return node
                if node.get("__loader__") == "CachedNode" and node.get("__id__") in nodes:
                    return canon(nodes[node["__id__"]], depth + 1)
                out = {}
                for k, v in node.items():
                    if k == "__id__":
                        continue
                    if k == "file" and isinstance(v, str) and v in zf.NameToInfo:
                        out[k] = hashlib.sha256(zf.read(v)).hexdigest()
                    else:
                        out[k] = canon(v, depth + 1)
                return out

            index(schema)
            return hashlib.sha256(_canonical(canon(schema))).digest()
    except (zipfile.BadZipFile, KeyError, ValueError, RecursionError):  # not skops' layout: the bytes as they are
        return hashlib.sha256(blob).digest()


def _c_order(a: np.ndarray) -> np.ndarray:
    return a if a.flags.c_contiguous else np.array(a, order="C")  # (ascontiguousarray makes 0-d arrays 1-d)


def _canonical(tree: Any) -> bytes:
    return json.dumps(tree, sort_keys=True, separators=(",", ":"), allow_nan=False).encode()


# ------------------------------------------------------------------ encoding
def encode(state: Any, *, dataclass_types: Iterable[type] = ()) -> Encoded:
    """Split ``state`` for :func:`write`; a value of an unsupported type raises ``TypeError``."""
    known = {t.__name__: t for t in dataclass_types}
    out = Encoded(tree=None)
    out.tree = _encode(state, "state", out, known)
    return out


def _encode(value: Any, where: str, out: Encoded, known: Mapping[str, type]) -> Any:
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, int):
        return int(value)
    if isinstance(value, float):
        return value if math.isfinite(value) else {_TAG + "float": repr(value)}
    if isinstance(value, (np.ndarray, np.generic)):
        arr = np.asarray(value)
        if arr.dtype.hasobject:
            raise TypeError(f"cannot save {where}: object arrays would need pickle; store numbers or strings")
        out.arrays.append(arr)
        return {_TAG + "array": len(out.arrays) - 1, **({"scalar": True} if isinstance(value, np.generic) else {})}
    if hasattr(value, "get_params") and not isinstance(value, type):
        return {_TAG + "estimator": _encode_estimator(value, where, out)}
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        name = type(value).__name__
        if known.get(name) is not type(value):
            raise TypeError(f"cannot save {where}: dataclass {name} is not one this file kind may hold")
        label = getattr(value, "action", None) or getattr(value, "name", None)
        where = label if isinstance(label, str) else where  # errors name "lift.classifier"
        fields = {f.name: _encode(getattr(value, f.name), f"{where}.{f.name}", out, known)
                  for f in dataclasses.fields(value)}
        return {_TAG + "dataclass": name, "fields": fields}
    if isinstance(value, Mapping):
        if not all(isinstance(k, str) for k in value):
            raise TypeError(f"cannot save {where}: dict keys must be strings")
        items = {k: _encode(v, f"{where}.{k}", out, known) for k, v in value.items()}
        if any(k.startswith(_TAG) for k in items):
            return {_TAG + "dict": [[k, v] for k, v in items.items()]}
        return items
    if isinstance(value, list):
        return [_encode(v, f"{where}[{i}]", out, known) for i, v in enumerate(value)]
    if isinstance(value, tuple):
        return {_TAG + "tuple": [_encode(v, f"{where}[{i}]", out, known) for i, v in enumerate(value)]}
    raise TypeError(f"cannot save {where} of type {type(value).__module__}.{type(value).__qualname__}; "
                    f"model fields must be numpy arrays, fitted estimators, dataclasses or plain JSON values")


def _encode_estimator(est: Any, where: str, out: Encoded) -> int:
    import skops.io as sio

    from affexp.learning import trust

    blob = sio.dumps(est)
    untrusted = trust.untrusted_in(sio.get_untrusted_types(data=blob))
    if untrusted:
        raise TypeError(f"cannot save {where}: {trust.how_to_trust(untrusted)}")
    out.estimators.append(blob)
    out.estimator_info.append({"path": where, "type": f"{type(est).__module__}.{type(est).__qualname__}"})
    return len(out.estimators) - 1


# ------------------------------------------------------------------- writing
def write(path: str | Path, enc: Encoded, *, kind: str, header: Mapping[str, Any] | None = None) -> Path:
    """Write ``enc`` as a ``kind`` file atomically (a crash never leaves half a model at ``path``)."""
    path = Path(path)
    meta = {"format": FORMAT, "version": VERSION, "kind": kind, "content_hash": enc.hash, **dict(header or {}),
            "arrays": [{"dtype": a.dtype.str, "shape": list(a.shape)} for a in enc.arrays],
            "estimators": enc.estimator_info, "state": enc.tree}
    with atomic_file(path) as f, zipfile.ZipFile(f, "w", allowZip64=True) as zf:
        _add(zf, META, json.dumps(meta, indent=1, allow_nan=False).encode())
        for i, a in enumerate(enc.arrays):
            buf = io.BytesIO()
            np.lib.format.write_array(buf, _c_order(a), allow_pickle=False)
            _add(zf, f"arrays/{i}.npy", buf.getbuffer())
        for i, blob in enumerate(enc.estimators):
            _add(zf, f"estimators/{i}.skops", blob)
    return path


def _add(zf: zipfile.ZipFile, name: str, data: bytes | memoryview) -> None:
    info = zipfile.ZipInfo(name, date_time=_EPOCH)
    info.compress_type = COMPRESSION
    zf.writestr(info, data, compresslevel=COMPRESS_LEVEL)


# ------------------------------------------------------------------- reading
def read(path: str | Path, *, kind: str, dataclass_types: Iterable[type] = ()) -> tuple[dict[str, Any], Any, str]:
    """``(meta, state, content hash)`` of a ``kind`` file; any problem is a one-line :class:`DataError`."""
    path = Path(path)
    if not path.is_file():
        raise DataError(f"model file {path} does not exist; run the learn stage or fix the path")
    with open(path, "rb") as f:
        head = f.read(30 + len(META))
    if head.startswith(LEGACY_MAGIC):
        raise DataError(f"{path} is in affexp's old pickle format, which can run code when loaded, so it is not "
                        f"loaded; re-run the learn stage (or, only for a file you trust: "
                        f"python -m affexp.learning.legacy {path})")
    # write() puts affexp.json first, so a model file starts with that member's local header.
    if not (head.startswith(b"PK\x03\x04") and head[30:] == META.encode()):
        raise DataError(f"{path} is not an affexp model file; point to a model.affexp written by learn")
    try:
        with zipfile.ZipFile(path) as zf:
            if META not in zf.NameToInfo:  # e.g. cut short: zipfile found an inner skops archive's directory
                raise zipfile.BadZipFile("no complete archive directory")
            return _read(zf, path, kind, {t.__name__: t for t in dataclass_types})
    except (zipfile.BadZipFile, zlib.error) as exc:
        raise DataError(f"model file {path} is damaged or truncated ({exc}); re-copy it or re-run the learn stage") from None
    except (OSError, EOFError, ValueError, KeyError) as exc:
        raise DataError(f"model file {path} is damaged ({type(exc).__name__}: {exc}); re-copy it or re-run the learn stage") from None


def _read(zf: zipfile.ZipFile, path: Path, kind: str, known: Mapping[str, type]) -> tuple[dict[str, Any], Any, str]:
    try:
        meta = json.loads(zf.read(META))
        fmt, version, stored_hash = meta["format"], int(meta["version"]), str(meta["content_hash"])
    except (ValueError, TypeError, KeyError):
        raise DataError(f"model file {path} has a damaged {META}; re-run the learn stage to rewrite it") from None
    if fmt != FORMAT:
        raise DataError(f"{path} is not an affexp model file (format {fmt!r}); point to a model.affexp written by learn")
    if version > VERSION:
        raise DataError(f"{path} was written by a newer affexp (model format {version}, this one reads {VERSION}); "
                        f"upgrade affexp")
    if meta.get("kind") != kind:
        raise DataError(f"{path} holds {meta.get('kind')!r}, not {kind!r}; point to a {kind} file")
    reader = _Reader(zf, path, known)
    arrays = [reader.array(i) for i in range(len(meta.get("arrays", [])))]
    blobs = [reader.blob(i) for i in range(len(meta.get("estimators", [])))]
    if content_hash(meta.get("state"), arrays, blobs) != stored_hash:
        raise DataError(f"model file {path} is altered (content hash mismatch); re-copy it or re-run the learn stage")
    return meta, reader.decode(meta.get("state"), "state"), stored_hash


class _Reader:
    """Decodes the JSON tree, reading each array and estimator once."""

    def __init__(self, zf: zipfile.ZipFile, path: Path, known: Mapping[str, type]):
        self.zf, self.path, self.known = zf, path, known
        self._arrays: dict[int, np.ndarray] = {}
        self._blobs: dict[int, bytes] = {}

    def array(self, i: int) -> np.ndarray:
        if i not in self._arrays:
            name = f"arrays/{int(i)}.npy"
            try:
                with self.zf.open(name) as m:
                    self._arrays[i] = np.lib.format.read_array(m, allow_pickle=False)
            except ValueError as exc:
                if "allow_pickle" in str(exc):
                    raise DataError(f"model file {self.path}: {name} holds pickled Python objects, which affexp never "
                                    f"loads; this file was not written by affexp's learn stage") from None
                raise
        return self._arrays[i]

    def blob(self, i: int) -> bytes:
        if i not in self._blobs:
            self._blobs[i] = self.zf.read(f"estimators/{int(i)}.skops")
        return self._blobs[i]

    def estimator(self, i: int, where: str) -> Any:
        import skops.io as sio

        from affexp.learning import trust

        blob = self.blob(i)
        try:
            found = sio.get_untrusted_types(data=blob)
        except Exception as exc:  # noqa: BLE001 - a damaged or foreign skops file
            raise DataError(f"model file {self.path}: {where} is not a readable skops file ({type(exc).__name__}: "
                            f"{exc}); re-run the learn stage") from None
        untrusted = trust.untrusted_in(found)
        if untrusted:
            raise DataError(f"model file {self.path}: {where} {trust.how_to_trust(untrusted)}")
        try:
            return sio.loads(blob, trusted=found)
        except Exception as exc:  # noqa: BLE001 - e.g. an estimator class changed since it was saved
            raise DataError(f"model file {self.path}: {where} cannot be loaded by this version "
                            f"({type(exc).__name__}: {exc}); re-run the learn stage") from None

    def decode(self, node: Any, where: str) -> Any:
        if isinstance(node, list):
            return [self.decode(v, f"{where}[{i}]") for i, v in enumerate(node)]
        if not isinstance(node, dict):
            return node
        tags = [k for k in node if k.startswith(_TAG)]
        if not tags:
            return {k: self.decode(v, f"{where}.{k}") for k, v in node.items()}
        tag = tags[0][len(_TAG):]
        body = node[tags[0]]
        if tag == "array":
            arr = self.array(int(body))
            return arr[()] if node.get("scalar") else arr
        if tag == "estimator":
            return self.estimator(int(body), where)
        if tag == "float":
            return float(body)
        if tag == "tuple":
            return tuple(self.decode(v, f"{where}[{i}]") for i, v in enumerate(body))
        if tag == "dict":
            return {str(k): self.decode(v, f"{where}.{k}") for k, v in body}
        if tag == "dataclass":
            return self._dataclass(str(body), node.get("fields") or {}, where)
        raise DataError(f"model file {self.path}: {where} has an unknown value tag {tags[0]!r}; "
                        f"was it written by a newer affexp?")

    def _dataclass(self, name: str, fields: Mapping[str, Any], where: str) -> Any:
        cls = self.known.get(name)
        if cls is None:
            raise DataError(f"model file {self.path}: {where} is a {name!r}, which this file kind does not hold; "
                            f"this file was not written by affexp's learn stage")
        label = fields.get("action") or fields.get("name")
        where = label if isinstance(label, str) else where
        own = {f.name for f in dataclasses.fields(cls)}
        extra = sorted(set(fields) - own)
        if extra:
            raise DataError(f"model file {self.path}: {where} has fields {extra} that this affexp's {name} lacks; "
                            f"it was written by another affexp version, upgrade affexp or re-run the learn stage")
        values = {k: self.decode(v, f"{where}.{k}") for k, v in fields.items()}
        try:
            return cls(**values)
        except TypeError as exc:  # a field this version needs is missing
            raise DataError(f"model file {self.path}: {where} cannot be rebuilt as {name} ({exc}); "
                            f"re-run the learn stage") from None
