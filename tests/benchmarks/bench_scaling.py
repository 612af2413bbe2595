"""Cost curves: disk, wall time and peak memory of collect and learn against dataset size.

Run: ``.venv/bin/python tests/benchmarks/bench_scaling.py [--kinematic 1000,5000,20000,50000]
[--dart 1000,5000] [--scratch DIR] [--keep] [--no-mlflow]``.

For every size (relation instances; settings = instances / 5 actions) it collects a
dataset with the default config (180 x 180 scans, 30 x 30 grid: 35 103 features, 2 workers)
in the kinematic world, where physics costs almost nothing so the data path is what is
measured, and in DART for the smaller sizes, then learns on it with the default learning
config (k-means k = 20, ReliefF, SVM, 25 % holdout). Each stage runs in its own process so
that its peak memory is its own: the figure shows the peak of the sum of resident memory
over the stage's processes (driver and workers), sampled every 0.1 s, and the learner's
steps separately. It prints a table and the log-log slope of every curve between sizes
(1 = linear; n log n between 20 000 and 50 000 instances is 1.09), writes
``docs/figures/cost_curves.{png,json}`` and logs both, with one metric per stage and size
(``step`` = instances), to an MLflow run in the ``benchmarks`` experiment.

Datasets are written under ``--scratch`` (default: a temporary directory) and deleted at
the end unless ``--keep``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import yaml

ROOT = Path(__file__).resolve().parents[2]
FIGURES = ROOT / "docs" / "figures"


def _load(path: Path) -> dict[str, Any]:
    node = yaml.safe_load(path.read_text())
    node.pop("defaults", None)
    return node


def configs(world: str, settings: int) -> tuple[dict, dict, dict]:
    collect_cfg = _load(ROOT / "conf/collect/default.yaml")
    collect_cfg["sampler"] = _load(ROOT / "conf/collect/sampler/coverage.yaml")   # the default method's
    collect_cfg.update(settings=settings, workers=2, record_interactions=0)
    if world == "dart":
        sim = _load(ROOT / "plugins/affexp-dart/affexp_dart/conf/simulator/dart.yaml")
        sim["scanner"]["backend"] = "analytic"
    else:
        sim = _load(ROOT / "conf/simulator/kinematic.yaml")
    return collect_cfg, sim, _load(ROOT / "conf/features/range_grid.yaml")


# ------------------------------------------------------------------ stages (child processes)
def stage_collect(world: str, settings: int, out: Path) -> dict[str, Any]:
    from affexp.recording import Recorder
    from affexp.stages.collect import collect
    from affexp.tracking import Tracker

    collect_cfg, sim, features = configs(world, settings)
    t = time.perf_counter()
    ds = collect(collect_cfg, sim, features, 0, out, tracker=Tracker.disabled(), recorder=Recorder.disabled(),
                 progress=False)
    return {"wall_s": time.perf_counter() - t, "instances": len(ds), "disk_mb": ds.manifest["disk_bytes"] / 1e6,
            "hash": ds.hash}


def stage_learn(out: Path) -> dict[str, Any]:
    from affexp.data import Dataset
    from affexp.learning.fit import fit_affordance_model

    conf = ROOT / "conf"
    t = time.perf_counter()
    ds = Dataset.load(out)
    model = fit_affordance_model(ds.entities, ds.effects, ds.actions, ds.layout,
                                 clusterer=_load(conf / "clusterer/kmeans.yaml"),
                                 classifier=_load(conf / "classifier/svm.yaml"),
                                 settings=_load(conf / "learn/default.yaml"), seed=0)
    report = model.report["actions"]
    return {"wall_s": time.perf_counter() - t, "steps_s": model.timings,
            "relevant_effect": {a: r["relevant_effect_features"] for a, r in report.items()},
            "accuracy": {a: r["accuracy"] for a, r in report.items()}}


def child(args: argparse.Namespace) -> None:
    out = Path(args.out)
    result = stage_collect(args.world, args.settings, out) if args.stage == "collect" else stage_learn(out)
    result["self_peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    Path(args.result).write_text(json.dumps(result))


# --------------------------------------------------------------- measuring from outside
def _tree_rss_mb(pid: int) -> float:
    """Resident memory of ``pid`` and all its descendants, from /proc."""
    children: dict[int, list[int]] = {}
    rss: dict[int, float] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as f:
                stat = f.read()
            fields = stat[stat.rindex(")") + 2:].split()
            children.setdefault(int(fields[1]), []).append(int(entry))
            rss[int(entry)] = int(fields[21]) * os.sysconf("SC_PAGE_SIZE") / 2**20
        except (OSError, ValueError):
            continue
    total, todo = 0.0, [pid]
    while todo:
        p = todo.pop()
        total += rss.get(p, 0.0)
        todo.extend(children.get(p, []))
    return total


def run_stage(stage: str, world: str, settings: int, out: Path) -> dict[str, Any]:
    result_file = out.parent / f"{out.name}.{stage}.json"
    cmd = [sys.executable, __file__, "--stage", stage, "--world", world, "--settings", str(settings),
           "--out", str(out), "--result", str(result_file)]
    load = os.getloadavg()[0]
    proc = subprocess.Popen(cmd)
    peak = [0.0]

    def watch() -> None:
        while proc.poll() is None:
            peak[0] = max(peak[0], _tree_rss_mb(proc.pid))
            time.sleep(0.1)

    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    if proc.wait() != 0:
        raise SystemExit(f"the {stage} stage for {world} {settings} settings failed (exit {proc.returncode})")
    watcher.join()
    result = json.loads(result_file.read_text())
    result.update(stage=stage, world=world, settings=settings, peak_rss_mb=max(peak[0], result["self_peak_rss_mb"]),
                  load_before=load, load_after=os.getloadavg()[0])
    return result


# ------------------------------------------------------------------------- reporting
def slopes(rows: list[dict[str, Any]], key: str) -> dict[tuple[str, str], list[float]]:
    """Log-log slope between consecutive sizes, per (world, stage)."""
    out: dict[tuple[str, str], list[float]] = {}
    for world in sorted({r["world"] for r in rows}):
        for stage in ("collect", "learn"):
            pts = sorted((r["instances"], r[key]) for r in rows if r["world"] == world and r["stage"] == stage
                         and r.get(key))
            out[(world, stage)] = [math.log(y1 / y0) / math.log(x1 / x0)
                                   for (x0, y0), (x1, y1) in zip(pts, pts[1:])]
    return out


def figure(rows: list[dict[str, Any]], path: Path) -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 4, figsize=(19, 4.4))
    panels = [("disk_mb", "disk (MB)", ("collect",)), ("wall_s", "wall time (s)", ("collect", "learn")),
              ("peak_rss_mb", "peak RSS (MB)", ("collect", "learn"))]
    styles = {"kinematic": "-o", "dart": "--s"}
    xs = sorted({r["instances"] for r in rows})
    for ax, (key, label, stages) in zip(axes, panels):
        for world in ("kinematic", "dart"):
            for stage in stages:
                pts = sorted((r["instances"], r[key]) for r in rows if r["world"] == world and r["stage"] == stage)
                if pts:
                    ax.plot(*zip(*pts), styles[world], label=f"{stage} ({world})")
        if key != "peak_rss_mb" and xs:  # reference slopes through the first kinematic point
            first = min((r for r in rows if r["world"] == "kinematic" and r["stage"] == stages[-1]),
                        key=lambda r: r["instances"], default=None)
            if first is not None and first.get(key):
                x0, y0 = first["instances"], first[key]
                ax.plot(xs, [y0 * x / x0 for x in xs], ":", color="grey", label="~ n")
                ax.plot(xs, [y0 * (x / x0) ** 2 for x in xs], ":", color="black", label="~ n^2")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("relation instances")
        ax.set_title(label)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    ax = axes[3]  # which learning step grows fastest
    learn = sorted((r for r in rows if r["world"] == "kinematic" and r["stage"] == "learn"), key=lambda r: r["instances"])
    for step in (learn[0]["steps_s"] if learn else {}):
        if step != "total":
            ax.plot([r["instances"] for r in learn], [max(r["steps_s"][step], 1e-3) for r in learn], "-o", label=step)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("relation instances")
    ax.set_title("learn steps, kinematic (s, all actions)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.suptitle("affexp cost curves (2 workers on 2 shared cores; 35 103 features; default learning config)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    return fig


def log_to_mlflow(rows: list[dict[str, Any]], fig: Any, json_path: Path) -> str:
    from affexp.tracking import Tracker, default_tracking_uri

    tracker = Tracker.start(default_tracking_uri(ROOT), "benchmarks", run_name="cost-curves",
                            tags={"benchmark": "bench_scaling"})
    for r in rows:
        prefix = f"{r['world']}/{r['stage']}/"
        metrics = {"wall_s": r["wall_s"], "peak_rss_mb": r["peak_rss_mb"]}
        if r["stage"] == "collect":
            metrics["disk_mb"] = r["disk_mb"]
        else:
            metrics.update({f"step_s/{k}": v for k, v in r["steps_s"].items()})
        tracker.log_metrics(metrics, prefix=prefix, step=r["instances"])
    tracker.log_figure(fig, "cost_curves.png")
    tracker.log_artifact(json_path)
    tracker.end()
    return str(tracker.run_id)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--kinematic", default="1000,5000,20000,50000", help="instances, comma-separated ('' for none)")
    p.add_argument("--dart", default="1000,5000")
    p.add_argument("--scratch", help="where the datasets go (deleted at the end unless --keep)")
    p.add_argument("--keep", action="store_true")
    p.add_argument("--no-mlflow", action="store_true")
    p.add_argument("--figure", default=str(FIGURES / "cost_curves.png"))
    p.add_argument("--replot", help="draw (and log) the figure from a saved cost_curves.json, measuring nothing")
    p.add_argument("--stage", choices=["collect", "learn"], help=argparse.SUPPRESS)
    p.add_argument("--world", help=argparse.SUPPRESS)
    p.add_argument("--settings", type=int, help=argparse.SUPPRESS)
    p.add_argument("--out", help=argparse.SUPPRESS)
    p.add_argument("--result", help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.stage:
        return child(args)
    if args.replot:
        rows = json.loads(Path(args.replot).read_text())
        return report(rows, args)
    plan = [(w, int(n)) for w, sizes in (("kinematic", args.kinematic), ("dart", args.dart))
            for n in sizes.split(",") if n]
    scratch = Path(args.scratch or tempfile.mkdtemp(prefix="bench_scaling_"))
    scratch.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, Any]] = []
    print(f"load average before: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores; scratch {scratch}")
    try:
        for world, n in plan:
            out = scratch / f"{world}-{n}"
            for stage in ("collect", "learn"):
                r = run_stage(stage, world, n // 5, out)
                if stage == "learn":  # what was collected (unstable actions are dropped)
                    r["instances"] = rows[-1]["instances"]
                rows.append(r)
                extra = f"disk {r['disk_mb']:8.1f} MB" if stage == "collect" else \
                    "steps " + ", ".join(f"{k} {v:.1f}" for k, v in r["steps_s"].items() if k != "total")
                print(f"{world:9s} {r['instances']:6d} {stage:7s} wall {r['wall_s']:8.1f} s  peak RSS "
                      f"{r['peak_rss_mb']:7.0f} MB  {extra}  (load {r['load_before']:.1f} -> {r['load_after']:.1f})",
                      flush=True)
            if not args.keep:
                shutil.rmtree(out, ignore_errors=True)
    finally:
        if not args.keep and not args.scratch:
            shutil.rmtree(scratch, ignore_errors=True)
    report(rows, args)


def report(rows: list[dict[str, Any]], args: argparse.Namespace) -> None:
    for key in ("wall_s", "peak_rss_mb", "disk_mb"):
        for (world, stage), s in slopes(rows, key).items():
            if s:
                print(f"log-log slope of {key:12s} {world:9s} {stage:7s}: " + ", ".join(f"{v:.2f}" for v in s))
    learn = sorted((r for r in rows if r["world"] == "kinematic" and r["stage"] == "learn"), key=lambda r: r["instances"])
    if len(learn) >= 2:
        a, b = learn[-2], learn[-1]
        growth = {k: math.log(max(b["steps_s"][k], 1e-9) / max(a["steps_s"][k], 1e-9)) / math.log(b["instances"] / a["instances"])
                  for k in a["steps_s"] if k != "total"}
        print("learn steps, log-log slope between the two largest kinematic sizes: "
              + ", ".join(f"{k} {v:.2f}" for k, v in sorted(growth.items(), key=lambda kv: -kv[1])))
    json_path = Path(args.figure).with_suffix(".json")
    json_path.parent.mkdir(parents=True, exist_ok=True)
    if not args.replot or Path(args.replot).resolve() != json_path.resolve():
        json_path.write_text(json.dumps(rows, indent=1, sort_keys=True))
    fig = figure(rows, Path(args.figure))
    print(f"figure {args.figure}, data {json_path}")
    if not args.no_mlflow:
        print(f"MLflow run {log_to_mlflow(rows, fig, json_path)} in experiment 'benchmarks' "
              f"(mlflow ui --backend-store-uri {ROOT / 'runs' / 'mlflow.db'})")


if __name__ == "__main__":
    main()
