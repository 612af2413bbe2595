"""Feature layout: the name, sensor group and maximum possible change of every feature.

Everything the robot learns is a vector of features; the layout is how a person (a goal, a
figure, a test) talks about its entries. A layout is a list of *blocks*; a block is one
feature kind laid out on a grid, e.g. ``scan.mean`` on a 30 x 30 grid or
``scan.phi_hist`` on 30 x 30 x 18 bins, or a scalar such as ``encoder.translation``.

Names look like ``scan.mean[12,15]``, ``scan.phi_hist[12,15][3]``, ``crane.tension``.
Patterns select many features at once:

* ``scan.mean[20:30,10:20]`` - a block of cells (half-open ranges, row then column),
* ``scan.phi_hist[12,15][*]`` or ``scan.phi_hist[12,15]`` - every bin of one cell,
* ``scan.*`` or ``encoder.*`` - shell-style globs over kinds.

The maximum possible change of a feature is the scale of the thesis' thresholds: an effect
feature "changed" when it moved by more than 2 % of it, and a goal's default tolerance is
5 % of it.
"""

from __future__ import annotations

import fnmatch
import hashlib
import json
import re
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from affexp.errors import ConfigError

GROUPS: tuple[str, ...] = ("scanner", "encoders", "crane")

_NAME = re.compile(r"^(?P<kind>[^\[\]]+)(?P<index>(\[[^\[\]]*\])*)$")


@dataclass(frozen=True)
class Block:
    """One feature kind: ``shape`` is ``()`` for a scalar, ``(rows, cols)`` for a grid,
    ``(rows, cols, bins)`` for a histogram per cell."""

    kind: str
    group: str
    shape: tuple[int, ...]
    max_change: float

    @property
    def size(self) -> int:
        return int(np.prod(self.shape, dtype=int)) if self.shape else 1

    def names(self) -> list[str]:
        if not self.shape:
            return [self.kind]
        out = []
        for idx in np.ndindex(*self.shape):
            cell = ",".join(str(i) for i in idx[:2])
            rest = "".join(f"[{i}]" for i in idx[2:])
            out.append(f"{self.kind}[{cell}]{rest}")
        return out


#: The most features a layout may have: every relation instance is a row of this many
#: float32s (the thesis' layout has 35 103; a million is 4 MB an instance).
MAX_FEATURES = 1_000_000


class FeatureLayout:
    """Names <-> indices, sensor groups and maximum changes of a feature vector."""

    def __init__(self, blocks: list[Block] | tuple[Block, ...]):
        self.blocks = tuple(blocks)
        kinds = [b.kind for b in self.blocks]
        if len(set(kinds)) != len(kinds):
            raise ConfigError(f"feature layout has duplicate kinds: {kinds}")
        for b in self.blocks:
            if b.group not in GROUPS:
                raise ConfigError(f"feature kind {b.kind!r} has unknown sensor group {b.group!r}; use one of {GROUPS}")
            if not b.max_change > 0:
                raise ConfigError(f"feature kind {b.kind!r} needs a positive max_change, got {b.max_change}")
        offsets = np.cumsum([0] + [b.size for b in self.blocks])
        if offsets[-1] > MAX_FEATURES:  # checked before anything of that size is allocated
            sizes = ", ".join(f"{b.kind} {b.size}" for b in self.blocks if b.size > 1)
            raise ConfigError(f"the feature layout would have {int(offsets[-1])} features ({sizes}), more than "
                              f"{MAX_FEATURES}; lower the extractor's grid or bins")
        self._offsets = {b.kind: int(o) for b, o in zip(self.blocks, offsets)}
        self.n_features = int(offsets[-1])
        self.max_change = np.concatenate([np.full(b.size, b.max_change, dtype=np.float64) for b in self.blocks])
        self.group_index = np.concatenate(
            [np.full(b.size, GROUPS.index(b.group), dtype=np.int8) for b in self.blocks]
        )

    # ----------------------------------------------------------------- names
    @cached_property
    def names(self) -> tuple[str, ...]:
        return tuple(n for b in self.blocks for n in b.names())

    @cached_property
    def _index_of(self) -> dict[str, int]:
        return {n: i for i, n in enumerate(self.names)}

    def name(self, index: int) -> str:
        return self.names[index]

    def index(self, name: str) -> int:
        """Index of one exactly named feature; an unknown name is a one-line error."""
        try:
            return self._index_of[name]
        except KeyError:
            raise ConfigError(self._unknown(name)) from None

    def indices(self, pattern: str) -> np.ndarray:
        """Indices of every feature the name or pattern selects (see module docstring).

        Computed from the blocks' shapes, an exact name too: the table of every name is only
        built if something asks for it (near ``MAX_FEATURES`` it takes 100 MB and seconds)."""
        m = _NAME.match(pattern.strip())
        if not m:
            raise ConfigError(self._unknown(pattern))
        kinds = [b for b in self.blocks if fnmatch.fnmatchcase(b.kind, m["kind"])]
        if not kinds:
            raise ConfigError(self._unknown(pattern))
        parts = [p for group in re.findall(r"\[([^\[\]]*)\]", m["index"]) for p in group.split(",")]
        out = []
        for b in kinds:
            out.append(self._select(b, parts, pattern))
        idx = np.concatenate(out)
        if idx.size == 0:
            raise ConfigError(f"feature pattern {pattern!r} selects no feature; check its ranges")
        return idx

    def _select(self, block: Block, parts: list[str], pattern: str) -> np.ndarray:
        if len(parts) > len(block.shape):
            raise ConfigError(
                f"feature pattern {pattern!r} has {len(parts)} indices but {block.kind} has shape {block.shape}"
            )
        indexer: list[Any] = []
        for dim, part in zip(block.shape, parts):
            part = part.strip()
            try:
                if part in ("*", ":", ""):
                    indexer.append(slice(None))
                elif ":" in part:
                    lo_text, hi_text = part.split(":", 1)
                    lo, hi = int(lo_text) if lo_text else 0, int(hi_text) if hi_text else dim
                    if not 0 <= lo < hi <= dim:  # no Python-style negative or clipped bounds
                        raise ConfigError(f"feature pattern {pattern!r}: range {part!r} is not within 0:{dim} "
                                          f"(lo:hi with 0 <= lo < hi <= {dim})")
                    indexer.append(slice(lo, hi))
                else:
                    i = int(part)
                    if not 0 <= i < dim:
                        raise ConfigError(f"feature pattern {pattern!r}: index {i} is outside 0..{dim - 1}")
                    indexer.append(slice(i, i + 1))
            except ValueError:
                raise ConfigError(
                    f"feature pattern {pattern!r}: {part!r} is not an index, a 'lo:hi' range or '*'"
                ) from None
        grid = np.arange(block.size).reshape(block.shape or (1,))
        return (grid[tuple(indexer)].ravel() + self._offsets[block.kind]).astype(np.int64)

    def _unknown(self, name: str) -> str:
        kinds = ", ".join(f"{b.kind}{list(b.shape) if b.shape else ''}" for b in self.blocks)
        return f"unknown feature {name!r}; feature kinds are: {kinds}"

    # ---------------------------------------------------------------- groups
    def group_mask(self, group: str) -> np.ndarray:
        if group not in GROUPS:
            raise ConfigError(f"unknown sensor group {group!r}; use one of {GROUPS}")
        return self.group_index == GROUPS.index(group)

    def group_of(self, index: int) -> str:
        return GROUPS[int(self.group_index[index])]

    def group_sizes(self) -> dict[str, int]:
        return {g: int(self.group_mask(g).sum()) for g in GROUPS}

    # ----------------------------------------------------------------- views
    def block(self, kind: str) -> Block:
        for b in self.blocks:
            if b.kind == kind:
                return b
        raise ConfigError(self._unknown(kind))

    def slice(self, kind: str) -> slice:
        b = self.block(kind)
        o = self._offsets[kind]
        return slice(o, o + b.size)

    def grid(self, kind: str, vector: np.ndarray) -> np.ndarray:
        """View one feature kind of ``vector`` (``F`` or ``N x F``) as its grid image."""
        b = self.block(kind)
        v = np.asarray(vector)
        return v[..., self.slice(kind)].reshape(v.shape[:-1] + (b.shape or (1,)))

    # ----------------------------------------------------------- persistence
    def to_dict(self) -> dict[str, Any]:
        return {"blocks": [{"kind": b.kind, "group": b.group, "shape": list(b.shape),
                            "max_change": b.max_change} for b in self.blocks]}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "FeatureLayout":
        return cls([Block(x["kind"], x["group"], tuple(x["shape"]), float(x["max_change"])) for x in d["blocks"]])

    @cached_property
    def fingerprint(self) -> str:
        """Short hash of the layout; a model and an extractor match when it is equal."""
        return hashlib.sha256(json.dumps(self.to_dict(), sort_keys=True).encode()).hexdigest()[:16]

    def __eq__(self, other: object) -> bool:
        return isinstance(other, FeatureLayout) and self.to_dict() == other.to_dict()

    def __hash__(self) -> int:
        return hash(self.fingerprint)

    def __repr__(self) -> str:
        return f"FeatureLayout({self.n_features} features, {self.group_sizes()})"
