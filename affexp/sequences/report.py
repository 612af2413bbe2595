"""The equivalence report: MLflow tables, counts and a figure a reader can check by eye.

Per goal the figure has two panels:

* **scene map** (left) - a top view in the robot's start frame (robot at the origin facing
  +x, +y to the left, like figure 7.4 of the thesis): every scene's objects are drawn where
  they stand (square: box, circle: sphere), labelled with the letter codes of the sequences
  planned there (``FF`` = two ``move-forward``, ``LFR``: turn left, forward, turn right).
  Scenes that share a label and a filled marker are one *entity equivalence* class; a
  hollow marker did not reach the goal.
* **scene x sequence matrix** (right) - one row per scene, one column per sequence; a filled
  cell reached the goal, a hollow one was planned but missed it. A column with two filled
  cells is an entity class, a row with two filled cells a behaviour class, and all filled
  cells of one goal together its affordance class.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from affexp.sequences.equivalence import (
    KINDS,
    EquivalenceClass,
    Trial,
    class_rows,
    equivalence_classes,
    pair_counts,
    trial_rows,
)
from affexp.execution.report import plan_code
from affexp.sequences.naming import parse_behaviour
from affexp.tracking import Tracker
from affexp.types import Scene


def plan_codes(trials: Sequence[Trial]) -> dict[str, str]:
    """Sequence -> its letter code (``turn-left+move-forward`` -> ``LF``, as in the execute
    stage's figures), so a label reads as the plan itself."""
    return {b: plan_code(parse_behaviour(b)) for b in sorted({t.behaviour for t in trials})}


def _order(codes: Mapping[str, str], trials: Sequence[Trial]) -> list[str]:
    """Sequences by the number of scenes they were planned in (most first), then by code."""
    scenes_of = Counter(b for _g, _s, b in {(t.goal, t.scene, t.behaviour) for t in trials})
    return sorted(codes, key=lambda b: (-scenes_of[b], codes[b]))


def equivalence_metrics(trials: Sequence[Trial], classes: Sequence[EquivalenceClass]) -> dict[str, float]:
    """Counts to log: classes and pairs per relation, trials, reached trials."""
    pairs = pair_counts(trials)
    out: dict[str, float] = {"trials": pairs["trials"], "reached": pairs["reached"],
                             "behaviours": len({t.behaviour for t in trials})}
    for kind in KINDS:
        out[f"classes/{kind}"] = sum(c.kind == kind for c in classes)
        out[f"pairs/{kind}"] = pairs[kind]
    return out


def _draw_object(ax: Any, obj: Any, filled: bool, color: str) -> None:
    """The object's true outline (thin, grey: grid cells overlap) and a marker at its centre
    in the sequence's colour, filled when the goal was reached."""
    from matplotlib.patches import Circle, Rectangle
    from matplotlib.transforms import Affine2D

    x, y = obj.position
    if obj.shape == "sphere":
        ax.add_patch(Circle((x, y), obj.size[0] / 2, fill=False, edgecolor="0.75", lw=0.5))
    else:
        lx, ly = obj.size[0], obj.size[1]
        rect = Rectangle((x - lx / 2, y - ly / 2), lx, ly, fill=False, edgecolor="0.75", lw=0.5)
        rect.set_transform(Affine2D().rotate_around(x, y, obj.yaw) + ax.transData)
        ax.add_patch(rect)
    ax.scatter([x], [y], s=28, marker="o" if obj.shape == "sphere" else "s", c=[color] if filled else "none",
               edgecolors=color, linewidths=1, zorder=3)


def _scene_map(ax: Any, goal_trials: Sequence[Trial], codes: Mapping[str, str], colors: Mapping[str, str],
               scenes: Mapping[str, Scene], unplanned: Sequence[str]) -> None:
    from matplotlib.patches import Rectangle

    ax.add_patch(Rectangle((-0.25, -0.2), 0.5, 0.4, facecolor="0.7", edgecolor="k", lw=1))  # the robot
    ax.annotate("", xy=(0.35, 0.0), xytext=(0.0, 0.0), arrowprops={"arrowstyle": "->", "lw": 1.2})
    by_scene: dict[str, list[Trial]] = {}
    for t in goal_trials:
        by_scene.setdefault(t.scene, []).append(t)
    xs, ys = [-0.3, 0.4], [-0.3, 0.3]
    unplaced = []
    for name in unplanned:  # no plan found: grey, labelled "-"
        scene = scenes.get(name)
        for obj in scene.objects if scene is not None else ():
            _draw_object(ax, obj, True, "0.8")
            xs.append(obj.position[0])
            ys.append(obj.position[1])
        if scene is not None and scene.objects:
            ax.annotate("-", scene.objects[0].position, xytext=(0, 5), textcoords="offset points", fontsize=5,
                        ha="center", va="bottom")
        else:
            unplaced.append(f"{name}: no plan")
    for name, ts in sorted(by_scene.items()):
        scene = scenes.get(name)
        ts = sorted({(t.behaviour, t.reached) for t in ts})
        if scene is None or not scene.objects:
            unplaced.append(f"{name}: " + ",".join(codes[b] + ("" if ok else " (missed)") for b, ok in ts))
            continue
        reached = [b for b, ok in ts if ok]
        first = reached[0] if reached else ts[0][0]
        for obj in scene.objects:
            _draw_object(ax, obj, bool(reached), colors[first])
            xs.append(obj.position[0])
            ys.append(obj.position[1])
        label = "\n".join(codes[b] for b, _ in ts)
        x, y = scene.objects[0].position
        ax.annotate(label, (x, y), xytext=(0, 5), textcoords="offset points", fontsize=5, ha="center", va="bottom",
                    zorder=4)
    if unplaced:  # scenes with no object to draw (a clear front) are listed instead
        ax.text(0.01, 0.99, "no objects:\n" + "\n".join(unplaced), transform=ax.transAxes, fontsize=6,
                va="top", ha="left")
    ax.set_xlim(min(xs) - 0.2, max(xs) + 0.2)
    ax.set_ylim(min(ys) - 0.2, max(ys) + 0.2)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, ahead)")
    ax.set_ylabel("y (m, left)")


def _matrix(ax: Any, goal_trials: Sequence[Trial], codes: Mapping[str, str], colors: Mapping[str, str]) -> None:
    scenes = sorted({t.scene for t in goal_trials})
    present = {t.behaviour for t in goal_trials}
    behaviours = [b for b in _order(codes, goal_trials) if b in present]
    reached: dict[tuple[str, str], bool] = {}
    for t in goal_trials:
        reached[(t.scene, t.behaviour)] = reached.get((t.scene, t.behaviour), False) or t.reached
    for (s, b), ok in reached.items():
        i, j = scenes.index(s), behaviours.index(b)
        ax.scatter([j], [i], s=40, marker="s", c=[colors[b]] if ok else "none", edgecolors=colors[b])
    ax.set_xticks(range(len(behaviours)), [codes[b] for b in behaviours], fontsize=7,
                  rotation=90 if len(behaviours) > 6 else 0)
    ax.set_yticks(range(len(scenes)), scenes, fontsize=max(4, min(8, int(400 / max(len(scenes), 1)))))
    ax.set_xlim(-0.5, max(len(behaviours), 1) - 0.5)
    ax.set_ylim(max(len(scenes), 1) - 0.5, -0.5)
    ax.set_xlabel("planned sequence")
    ax.grid(True, lw=0.3, alpha=0.5)


def equivalence_figure(trials: Sequence[Trial], scenes: Mapping[str, Scene] | None = None,
                       unplanned: Mapping[str, str] | None = None) -> Any:
    """The figure described in the module docstring (one row of two panels per goal).

    ``scenes`` maps scene names to scenes (for the map); ``unplanned`` maps the names of
    scenes where no plan was found to their goal (drawn grey, labelled ``-``)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    scenes = dict(scenes or {})
    unplanned = dict(unplanned or {})
    goals = sorted({t.goal for t in trials} | set(unplanned.values())) or ["(no plans)"]
    codes = plan_codes(trials)
    order = _order(codes, trials)
    palette = plt.get_cmap("tab20")
    colors = {b: matplotlib.colors.to_hex(palette(i % 20)) for i, b in enumerate(order)}
    n_scenes = max([len({t.scene for t in trials if t.goal == g}) for g in goals] + [1])
    height = max(4.0, 0.13 * n_scenes + 1.5)
    fig, axes = plt.subplots(len(goals), 2, figsize=(12, height * len(goals)), squeeze=False,
                             gridspec_kw={"width_ratios": [1.4, 1]})
    for row, goal in enumerate(goals):
        gt = [t for t in trials if t.goal == goal]
        _scene_map(axes[row, 0], gt, codes, colors, scenes, sorted(n for n, g in unplanned.items() if g == goal))
        _matrix(axes[row, 1], gt, codes, colors)
        axes[row, 0].set_title(f"goal {goal}: scenes labelled by planned sequence")
        axes[row, 1].set_title(f"goal {goal}: filled = reached the goal")
    legend = "F move-forward, L turn-left, R turn-right, U lift, D drop.  " + "; ".join(
        f"{codes[b]} = {b}" for b in order[:12]) + ("; ..." if len(order) > 12 else "")
    fig.text(0.01, 0.005, legend, fontsize=6, va="bottom", wrap=True)
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    return fig


def log_equivalence(tracker: Tracker, trials: Sequence[Trial], scenes: Mapping[str, Scene] | None = None,
                    prefix: str = "sequences/", figure_dir: Path | None = None,
                    unplanned: Mapping[str, str] | None = None) -> dict[str, Any]:
    """Compute the classes of ``trials`` and log them: two tables (``<prefix>equivalence_
    classes.json``, ``<prefix>equivalence_trials.json``), the figure (``<prefix>equivalence.png``,
    also saved as ``figure_dir/sequences_equivalence.png`` when given) and the counts as
    metrics. Returns ``{"classes": [...], "metrics": {...}}``."""
    classes = equivalence_classes(trials)
    metrics = equivalence_metrics(trials, classes)
    tracker.log_table(class_rows(classes), f"{prefix}equivalence_classes.json")
    tracker.log_table(trial_rows(trials, classes), f"{prefix}equivalence_trials.json")
    fig = equivalence_figure(trials, scenes, unplanned)
    if figure_dir is not None:
        Path(figure_dir).mkdir(parents=True, exist_ok=True)
        fig.savefig(Path(figure_dir) / "sequences_equivalence.png", dpi=120)
    tracker.log_figure(fig, f"{prefix}equivalence.png")
    tracker.log_metrics(metrics, prefix=prefix)
    return {"classes": classes, "metrics": metrics}
