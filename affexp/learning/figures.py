"""Figures like the thesis' 6.2-6.5, as matplotlib figures (logged by the learn stage).

* :func:`relevant_cells` - per action and grid kind, how many of a cell's features are
  relevant (effect features: Figure 6.2; entity features: Figure 6.5). White is none.
* :func:`effect_classes` - for a few effect classes of one action (Figures 6.3-6.4): where
  the object was in the class' interactions, and the change in mean distance of the mean
  and of the medoid prototype. Medium gray is no change, darker is farther, lighter nearer.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from affexp.learning.model import AffordanceModel


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _grid_kinds(model: AffordanceModel) -> list[str]:
    return [b.kind for b in model.layout.blocks if len(b.shape) >= 2]


def relevant_cells(model: AffordanceModel, which: str = "effect") -> Any:
    """One row per action, one column per grid kind: relevant features per cell."""
    plt = _pyplot()
    kinds = _grid_kinds(model)
    fig, axes = plt.subplots(len(model.actions), max(1, len(kinds)), squeeze=False,
                             figsize=(2.2 * max(1, len(kinds)), 2.2 * len(model.actions)))
    for r, a in enumerate(model.actions):
        m = model[a]
        mask = np.zeros(model.layout.n_features)
        mask[m.relevant_effect if which == "effect" else m.relevant_entity] = 1.0
        others = [model.layout.name(i) for i in np.flatnonzero(mask)
                  if not any(model.layout.name(i).startswith(k + "[") for k in kinds)]
        for c, kind in enumerate(kinds):
            grid = model.layout.grid(kind, mask)
            counts = grid.reshape(grid.shape[:2] + (-1,)).sum(axis=2)
            depth = int(np.prod(grid.shape[2:], dtype=int))
            ax = axes[r, c]
            ax.imshow(counts, cmap="Greys", vmin=0, vmax=max(1, depth), interpolation="nearest")
            ax.set_xticks([])
            ax.set_yticks([])
            if r == 0:
                ax.set_title(kind, fontsize=8)
            if c == 0:
                ax.set_ylabel(a, fontsize=8)
        axes[r, -1].text(1.05, 0.5, "\n".join(others) or "", transform=axes[r, -1].transAxes, fontsize=6, va="center")
    fig.suptitle(f"relevant {which} features per cell", fontsize=10)
    fig.tight_layout()
    return fig


def largest_classes(model: AffordanceModel, action: str, n: int = 3) -> list[int]:
    """The ``n`` largest effect classes of ``action`` (ties: lower id first)."""
    sizes = model[action].class_sizes
    return [int(k) for k in np.argsort(-sizes, kind="stable")[:n]]


def effect_classes(model: AffordanceModel, action: str, *, classes: Sequence[int] | None = None,
                   positions: np.ndarray | None = None, boxes: np.ndarray | None = None,
                   kind: str = "scan.mean") -> Any:
    """Rows: effect classes; columns: object positions (if ``positions``, the ``N x 2``
    object position of every dataset row, and ``boxes`` whether it was a box), mean
    prototype, medoid prototype, both on grid ``kind``."""
    plt = _pyplot()
    m = model[action]
    classes = list(classes) if classes is not None else largest_classes(model, action)
    cols = (1 if positions is not None else 0) + 2
    fig, axes = plt.subplots(len(classes), cols, squeeze=False, figsize=(2.4 * cols, 2.4 * len(classes)))
    if positions is not None:  # one extent for every class: the whole interaction area
        finite = np.asarray(positions, dtype=float)[np.isfinite(np.asarray(positions, dtype=float)).all(axis=1)]
        lo, hi = (finite.min(axis=0), finite.max(axis=0)) if len(finite) else (np.zeros(2), np.ones(2))
        pad = 0.05 * max(float((hi - lo).max()), 1e-3)
    vmax = 1e-9
    images = []
    for k in classes:
        pair = []
        for proto in (m.prototypes_mean, m.prototypes_medoid):
            dense = np.zeros(model.layout.n_features)
            dense[m.relevant_effect] = proto[k]
            pair.append(model.layout.grid(kind, dense))
            vmax = max(vmax, float(np.abs(pair[-1]).max()))
        images.append(pair)
    for r, k in enumerate(classes):
        c0 = 0
        if positions is not None:
            ax = axes[r, 0]
            members = m.rows[m.labels == k]
            pos = np.asarray(positions)[members]
            box = np.ones(len(members), bool) if boxes is None else np.asarray(boxes)[members].astype(bool)
            ax.scatter(pos[box, 1], pos[box, 0], marker="s", s=12, facecolors="none", edgecolors="k")
            ax.scatter(pos[~box, 1], pos[~box, 0], marker="o", s=12, facecolors="none", edgecolors="tab:blue")
            ax.set_xlim(hi[1] + pad, lo[1] - pad)  # +y (robot's left) on the left, as the range image
            ax.set_ylim(lo[0] - pad, hi[0] + pad)
            ax.set_aspect("equal")
            ax.set_ylabel(f"class {k} ({len(members)})", fontsize=8)
            ax.tick_params(labelsize=6)
            if r == 0:
                ax.set_title("object positions", fontsize=8)
            c0 = 1
        for j, (title, img) in enumerate(zip(("mean", "medoid"), images[r])):
            ax = axes[r, c0 + j]
            ax.imshow(img, cmap="gray_r", vmin=-vmax, vmax=vmax, interpolation="nearest")
            ax.set_xticks([])
            ax.set_yticks([])
            if r == 0:
                ax.set_title(f"{title} prototype", fontsize=8)
            if c0 + j == 0:
                ax.set_ylabel(f"class {k}", fontsize=8)
    fig.suptitle(f"{action}: effect classes ({kind} change)", fontsize=10)
    fig.tight_layout()
    return fig
