"""The search tree as a rerun picture: ``search/tree/{nodes,edges,plan}``.

Nodes are laid out by depth (downwards, 1 unit per level) and by their sibling order
within a depth (spread over ``width`` units, in Algorithm 1's queue order, so children sit
under their parent). They are coloured by goal distance: green satisfies the goal, yellow
to red is further away, grey could not be scored. The chosen plan is a thick blue strip
labelled with its actions. Nothing is computed when recording is off.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from affexp.planning.tree import SearchTree
from affexp.recording import Recorder

_GREEN = np.array([40, 190, 80])
_YELLOW = np.array([235, 200, 40])
_RED = np.array([210, 50, 40])
_GREY = np.array([150, 150, 150])
_BLUE = (60, 110, 230)


def node_positions(tree: SearchTree, width: float = 10.0) -> np.ndarray:
    """``(N, 3)`` positions: x by sibling order within a depth, z = -depth."""
    depth, code = tree.depth, tree.code
    x = np.zeros(tree.size)
    for d in np.unique(depth):
        sel = np.flatnonzero(depth == d)
        order = sel[np.argsort(code[sel], kind="stable")]
        x[order] = (np.arange(sel.size) + 0.5) / sel.size * width
    return np.stack([x, np.zeros(tree.size), -depth.astype(np.float64)], axis=1)


def distance_colors(distance: np.ndarray) -> np.ndarray:
    """``(N, 3)`` uint8 colours: green at 0, then yellow to red up to the largest distance."""
    out = np.tile(_GREY, (distance.size, 1)).astype(np.float64)
    finite = np.isfinite(distance)
    if finite.any():
        top = max(float(distance[finite].max()), 1e-12)
        t = np.clip(distance[finite] / top, 0.0, 1.0)[:, None]
        near = _GREEN + (_YELLOW - _GREEN) * (2 * t)
        far = _YELLOW + (_RED - _YELLOW) * (2 * t - 1)
        out[finite] = np.where(t < 0.5, near, far)
    out[distance == 0] = _GREEN
    return out.round().astype(np.uint8)


def log_search_tree(recorder: Recorder | None, tree: SearchTree, best: int | None,
                    actions: Sequence[str], path: str = "search/tree") -> None:
    """Log ``tree`` (and the ``best`` node's path) under ``path``; a no-op when disabled."""
    if recorder is None or not recorder.enabled:
        return
    rr = recorder.rr()
    pos = node_positions(tree)
    colors = distance_colors(tree.distance)
    recorder.log(f"{path}/nodes", rr.Points3D(pos, colors=colors, radii=0.04))
    if tree.size > 1:
        child = np.arange(1, tree.size)
        strips = np.stack([pos[tree.parent[child]], pos[child]], axis=1)
        recorder.log(f"{path}/edges", rr.LineStrips3D(strips, colors=colors[child], radii=0.01))
    if best is not None and best > 0:
        chain = [0] + tree.path(best)
        label = " > ".join(actions[a] for a in tree.actions_of(best))
        recorder.log(f"{path}/plan", rr.LineStrips3D([pos[chain]], colors=[_BLUE], radii=0.03, labels=[label]))
