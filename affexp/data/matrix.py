"""Instance-by-feature matrices read block-wise from the store, never whole.

A dataset's ``entities`` and ``effects`` look like ``N x F`` float32 arrays (row ``i`` is
instance ``i``) but hold no data: indexing one reads just the requested rows and columns
from the zarr arrays, and only the compressed chunks that contain them are decompressed.
Learning asks for one action's rows and the few thousand columns that matter to it, so no
stage ever holds the full matrix (35 k features x 50 000 instances would be 7 GB).

:func:`read_block` is the one call learning code uses, so it works the same on these
matrices and on plain numpy arrays (tests, synthetic data)::

    x = read_block(dataset.entities, rows, cols)   # len(rows) x len(cols) float32
"""

from __future__ import annotations

from typing import Any

import numpy as np

from affexp.errors import DataError

#: Upper bound of the decompressed bytes one zarr read produces (rows are read in batches).
READ_BYTES = 64 << 20


def _as_index(key: Any, n: int) -> np.ndarray:
    """Any numpy-style index along one axis of length ``n`` as an integer array."""
    if isinstance(key, slice):
        return np.arange(n)[key]
    arr = np.asarray(key)
    if arr.dtype == bool:
        if arr.shape != (n,):
            raise IndexError(f"boolean index of shape {arr.shape} for an axis of length {n}")
        return np.flatnonzero(arr)
    if not np.issubdtype(arr.dtype, np.integer):
        raise IndexError(f"only integers, slices and boolean arrays are valid indices, got {arr.dtype}")
    arr = arr.astype(np.int64).ravel()
    if arr.size and (arr.min() < -n or arr.max() >= n):
        raise IndexError(f"index out of range for an axis of length {n}")
    return np.where(arr < 0, arr + n, arr)


def _runs(sorted_unique: np.ndarray, block: int) -> list[tuple[int, int]]:
    """Half-open spans of whole blocks that cover ``sorted_unique`` (adjacent blocks merged)."""
    blocks = np.unique(sorted_unique // block)
    out: list[tuple[int, int]] = []
    for b in blocks:
        if out and out[-1][1] == b * block:
            out[-1] = (out[-1][0], (b + 1) * block)
        else:
            out.append((int(b * block), int((b + 1) * block)))
    return out


class FeatureMatrix:
    """``N x F`` float32 view of a zarr array: row ``i`` is ``array[slot[i], setting[i]]``
    (``slot`` is ``None`` for a per-setting array such as the entities)."""

    ndim = 2
    dtype = np.dtype(np.float32)

    def __init__(self, array: Any, setting: np.ndarray, slot: np.ndarray | None, name: str,
                 block_settings: int, column_block: int):
        self._array = array
        self._setting = np.asarray(setting, dtype=np.int64)
        self._slot = None if slot is None else np.asarray(slot, dtype=np.int64)
        self.name = name
        self._block = int(block_settings)
        self._col_block = int(column_block)
        self.shape = (len(self._setting), int(array.shape[-1]))

    def __len__(self) -> int:
        return self.shape[0]

    @property
    def nbytes(self) -> int:
        """Bytes the full matrix would take in memory (nothing is held)."""
        return self.shape[0] * self.shape[1] * 4

    def __repr__(self) -> str:
        return f"FeatureMatrix({self.name}, {self.shape[0]} x {self.shape[1]} float32, read on demand)"

    # ------------------------------------------------------------------ reads
    def block(self, rows: Any, cols: Any = None) -> np.ndarray:
        """``len(rows) x len(cols)`` float32: the cells at ``rows`` (instances) and ``cols``
        (features, default all), in the order asked for, duplicates allowed."""
        r = _as_index(rows, self.shape[0])
        c = np.arange(self.shape[1]) if cols is None else _as_index(cols, self.shape[1])
        out = np.empty((len(r), len(c)), dtype=np.float32)
        if not len(r) or not len(c):
            return out
        col_spans = _runs(np.unique(c), self._col_block)
        slots = np.zeros(len(r), np.int64) if self._slot is None else self._slot[r]
        settings = self._setting[r]
        for slot in np.unique(slots):
            pick = np.flatnonzero(slots == slot)
            wanted = np.unique(settings[pick])
            for c0, c1 in col_spans:
                c1 = min(c1, self.shape[1])
                in_span = np.flatnonzero((c >= c0) & (c < c1))
                self._read_span(int(slot), wanted, settings[pick], pick, c0, c1, c[in_span] - c0, in_span, out)
        return out

    def _read_span(self, slot: int, wanted: np.ndarray, settings: np.ndarray, pick: np.ndarray, c0: int, c1: int,
                   local_cols: np.ndarray, out_cols: np.ndarray, out: np.ndarray) -> None:
        """Fill ``out[pick][:, out_cols]`` from columns ``c0:c1``, reading whole blocks of
        settings, at most :data:`READ_BYTES` at a time."""
        per_block = self._block * (c1 - c0) * 4
        step = max(1, READ_BYTES // max(per_block, 1)) * self._block
        for s0, s1 in _runs(wanted, self._block):
            s1 = min(s1, int(self._array.shape[-2]))
            for b0 in range(s0, s1, step):
                b1 = min(s1, b0 + step)
                here = (settings >= b0) & (settings < b1)
                if not here.any():
                    continue
                region = (slice(b0, b1), slice(c0, c1)) if self._slot is None else (slot, slice(b0, b1), slice(c0, c1))
                data = self._read(region)
                rows_here = np.flatnonzero(here)
                out[np.ix_(pick[rows_here], out_cols)] = data[np.ix_(settings[rows_here] - b0, local_cols)]

    def _read(self, region: tuple) -> np.ndarray:
        try:
            return np.asarray(self._array[region])
        except Exception as exc:  # zarr: checksum mismatch, truncated shard, decompression error
            raise DataError(f"{self.name} in {self._array.store_path} cannot be read ({type(exc).__name__}: {exc}); "
                            f"delete the dataset directory and re-run the collection") from None

    def __getitem__(self, key: Any) -> np.ndarray:
        """numpy-style reads: ``m[i]``, ``m[rows]``, ``m[rows, cols]``, ``m[np.ix_(rows, cols)]``,
        ``m[mask]``; always a new in-memory array."""
        if isinstance(key, tuple):
            if len(key) != 2:
                raise IndexError(f"{self.name} is 2-D, got {len(key)} indices")
            rows, cols = key
            if isinstance(rows, np.ndarray) and isinstance(cols, np.ndarray) and rows.ndim == 2 and cols.ndim == 2:
                return self.block(rows.ravel(), cols.ravel())  # np.ix_(rows, cols)
            out = self.block(rows, cols)
            if np.ndim(rows) == 0 and not isinstance(rows, slice):
                out = out[0]
            if np.ndim(cols) == 0 and not isinstance(cols, slice):
                out = out[..., 0]
            return out
        out = self.block(key)
        return out[0] if np.ndim(key) == 0 and not isinstance(key, slice) else out

    def __array__(self, dtype: Any = None, copy: Any = None) -> np.ndarray:
        out = self.block(slice(None))
        return out if dtype is None else out.astype(dtype)


def read_block(matrix: Any, rows: Any, cols: Any = None) -> np.ndarray:
    """``matrix[rows][:, cols]`` as a new array, reading only those cells: a
    :class:`FeatureMatrix` decompresses only the chunks they lie in, a numpy array or
    memmap copies only them. ``cols=None`` means every column."""
    if isinstance(matrix, FeatureMatrix) or callable(getattr(matrix, "block", None)):
        return matrix.block(rows, cols)   # a dataset's view, or a view over one (learn.mirror)
    rows = np.asarray(rows) if not isinstance(rows, slice) else rows
    if cols is None:
        return np.array(matrix[rows])
    if isinstance(rows, slice) or isinstance(cols, slice):
        return np.array(matrix[rows][:, cols]) if not isinstance(rows, slice) else np.array(matrix[rows, cols])
    return np.array(matrix[np.ix_(rows, np.asarray(cols))])
