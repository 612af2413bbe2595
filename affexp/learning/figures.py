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


#: The colour between tiles (white means "none" in the tiles themselves).
GAP_COLOUR = "#c8d2dc"


def _grid_kinds(model: AffordanceModel) -> list[str]:
    return [b.kind for b in model.layout.blocks if len(b.shape) >= 2]


def _tiles(tiles: Sequence[Sequence[np.ndarray]]) -> tuple[np.ndarray, list[float], list[float]]:
    """One image of equally shaped 2-D ``tiles[row][col]``, a NaN line between neighbours, and
    the centres of the tile rows and columns (for tick labels).

    One image on one axes instead of one axes per tile: matplotlib's cost is per axes (about
    35 ms each to build and draw), and the learn stage logs these figures in every job.
    """
    h, w = np.asarray(tiles[0][0]).shape
    rows, cols = len(tiles), len(tiles[0])
    out = np.full((rows * (h + 1) - 1, cols * (w + 1) - 1), np.nan)
    for r, row in enumerate(tiles):
        for c, tile in enumerate(row):
            out[r * (h + 1):r * (h + 1) + h, c * (w + 1):c * (w + 1) + w] = tile
    return out, [r * (h + 1) + (h - 1) / 2 for r in range(rows)], [c * (w + 1) + (w - 1) / 2 for c in range(cols)]


def _show_tiles(ax: Any, image: np.ndarray, cmap: Any, vmin: float, vmax: float, row_centres: list[float],
                row_labels: list[str], col_centres: list[float], col_labels: list[str]) -> None:
    cmap = cmap.with_extremes(bad=GAP_COLOUR)
    ax.imshow(image, cmap=cmap, vmin=vmin, vmax=vmax, interpolation="nearest")
    ax.set_yticks(row_centres, row_labels, fontsize=8)
    ax.set_xticks(col_centres, col_labels, fontsize=8)
    ax.xaxis.tick_top()
    ax.tick_params(length=0)
    for side in ax.spines.values():
        side.set_visible(False)


def relevant_cells(model: AffordanceModel, which: str = "effect") -> Any:
    """One tile row per action, one tile column per grid kind: the fraction of a cell's
    features that are relevant (white: none, black: all). Features outside the grids are
    listed to the right of their action's row."""
    plt = _pyplot()
    kinds = _grid_kinds(model)
    rows, others = [], []
    for a in model.actions:
        m = model[a]
        mask = np.zeros(model.layout.n_features)
        mask[m.relevant_effect if which == "effect" else m.relevant_entity] = 1.0
        others.append([model.layout.name(i) for i in np.flatnonzero(mask)
                       if not any(model.layout.name(i).startswith(k + "[") for k in kinds)])
        row = []
        for kind in kinds:
            grid = model.layout.grid(kind, mask)
            depth = int(np.prod(grid.shape[2:], dtype=int))
            row.append(grid.reshape(grid.shape[:2] + (-1,)).sum(axis=2) / max(1, depth))
        rows.append(row)
    fig = plt.figure(figsize=(2.2 * max(1, len(kinds)) + 1.6, 2.2 * len(model.actions) + 0.4))
    ax = fig.add_axes((0.16, 0.02, 0.68, 0.9))
    if kinds:
        image, row_at, col_at = _tiles(rows)
        _show_tiles(ax, image, plt.get_cmap("Greys"), 0.0, 1.0, row_at, list(model.actions), col_at, kinds)
        ax.set_anchor("N")  # the tiles under the title, the spare height below
        for y, names in zip(row_at, others):
            ax.text(image.shape[1] + 2, y, "\n".join(names), fontsize=6, va="center")
    fig.suptitle(f"relevant {which} features per cell", fontsize=10)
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
    tiles, vmax = [], 1e-9
    for k in classes:
        pair = []
        for proto in (m.prototypes_mean, m.prototypes_medoid):
            dense = np.zeros(model.layout.n_features)
            dense[m.relevant_effect] = proto[k]
            pair.append(model.layout.grid(kind, dense))
            vmax = max(vmax, float(np.abs(pair[-1]).max()))
        tiles.append(pair)
    scatter = positions is not None
    fig = plt.figure(figsize=(2.4 * (3 if scatter else 2), 2.4 * len(classes) + 0.4))
    grid = fig.add_gridspec(len(classes), 3 if scatter else 2, left=0.1, right=0.98, bottom=0.04, top=0.9,
                            wspace=0.35, hspace=0.3)
    if scatter:  # one extent for every class: the whole interaction area
        pos_all = np.asarray(positions, dtype=float)
        finite = pos_all[np.isfinite(pos_all).all(axis=1)]
        lo, hi = (finite.min(axis=0), finite.max(axis=0)) if len(finite) else (np.zeros(2), np.ones(2))
        pad = 0.05 * max(float((hi - lo).max()), 1e-3)
        for r, k in enumerate(classes):
            ax = fig.add_subplot(grid[r, 0])
            members = m.rows[m.labels == k]
            members = members[members < len(pos_all)]   # learn.mirror's instances have no scene
            pos = pos_all[members]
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
    ax = fig.add_subplot(grid[:, 1:] if scatter else grid[:, :])
    image, row_at, col_at = _tiles(tiles)
    _show_tiles(ax, image, plt.get_cmap("gray_r"), -vmax, vmax, row_at, [f"class {k}" for k in classes], col_at,
                ["mean prototype", "medoid prototype"])
    fig.suptitle(f"{action}: effect classes ({kind} change)", fontsize=10)
    return fig
