"""Collection on a Ray cluster of 1 and 2 nodes against joblib with the same number of workers.

Run: ``.venv/bin/python tests/benchmarks/bench_ray_cluster.py [--settings 60] [--chunk 10]
[--repeats 2]``.

It starts a cluster on this machine as the tests do (:class:`affexp.testing.ray_cluster.LocalRayCluster`:
``ray start --head`` plus ``ray start --address`` per extra node, one CPU each) and collects
the same dataset (the kinematic world with the default 180 x 180 scanner and 30 x 30 grid,
35 103 features, so that the data path is what is measured) four ways: joblib with 1 and 2
workers, Ray on the head alone (1 worker) and on both nodes (2 workers). Each collection
runs in a process of its own (the driver), into a fresh directory; the best of
``--repeats`` runs is reported (every run is a new driver, so Ray starts its workers
afresh each time, as loky does: start-up is part of every figure).

Printed per way: instances per second, the ratio to joblib with as many workers, the
driver's time per chunk (receiving a block from a Ray worker and writing it into the store,
from the backend's own log line), the block size shipped, peak RSS of the driver and of
everything the way runs (driver + loky workers, or driver + every process of the Ray
nodes: raylets, GCS, agents, workers), and the dataset's disk use. The load average
(``uptime``) is printed before and after: the machine is shared.

Measured on this 2-core machine (load average 5-8 from other sessions, so ratios are rough),
``--settings 200 --chunk 20``: joblib 50.9 inst/s with 1 worker, 44.9 with 2; Ray 64.7 on
1 node, 68.3 on 2 nodes (1.27x and 1.52x joblib with as many workers: the Ray worker computes
while the driver writes, where joblib's single worker does both); the driver spends 5-17 ms
receiving and 31-38 ms writing each ~1.9 MB block, so it keeps up with about 25 busy workers
of the kinematic world (1.5 s of work per chunk) and far more of DART's; peak RSS 177 MB for
the driver, 1.4 GB (1 node) and 2.3 GB (2 nodes) with every process of the Ray nodes; 19.9 MB
on disk either way, one dataset hash for all four.
"""

from __future__ import annotations

import argparse
import json
import logging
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


def _load(path: Path) -> dict[str, Any]:
    node = yaml.safe_load(path.read_text())
    node.pop("defaults", None)
    return node


def _collect_once(backend: str, workers: int, address: str | None, settings: int, chunk: int, out: Path) -> dict:
    """In the driver process: one collection; returns its figures."""
    from affexp.recording import Recorder
    from affexp.stages.collect import collect
    from affexp.tracking import Tracker

    per_chunk: list[float] = []

    class Grab(logging.Handler):
        def emit(self, record: logging.LogRecord) -> None:
            if "per chunk receiving" in record.msg:
                per_chunk.append((float(record.args[-2]), float(record.args[-1])))

    logging.getLogger("affexp.collection.ray_backend").addHandler(Grab())
    logging.getLogger("affexp.collection.ray_backend").setLevel(logging.INFO)
    cfg = _load(ROOT / "conf/collect/default.yaml")
    cfg["sampler"] = _load(ROOT / "conf/collect/sampler/coverage.yaml")
    cfg.update(settings=settings, chunk_size=chunk, workers=workers, backend=backend, ray_address=address,
               record_interactions=0)
    sim = _load(ROOT / "conf/simulator/kinematic.yaml")
    feats = _load(ROOT / "conf/features/range_grid.yaml")
    t = time.perf_counter()
    ds = collect(cfg, sim, feats, 0, out, tracker=Tracker.disabled(), recorder=Recorder.disabled(), progress=False)
    seconds = time.perf_counter() - t
    disk = sum(f.stat().st_size for f in out.rglob("*") if f.is_file())
    blocks = sorted(out.rglob("block-*.json"))
    block_bytes = sum(sum(v["bytes"] if isinstance(v, dict) and "bytes" in v else 0
                          for v in json.loads(b.read_text()).get("files", {}).values()) for b in blocks)
    return {"instances": len(ds), "seconds": seconds, "hash": ds.hash, "driver_ms_per_chunk": per_chunk[-1] if per_chunk
            else None, "chunks": len(blocks), "block_mb": block_bytes / max(len(blocks), 1) / 1e6,
            "disk_mb": disk / 1e6, "driver_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


def _rss_mb(pids: list[int]) -> float:
    page = os.sysconf("SC_PAGE_SIZE")
    total = 0
    for pid in pids:
        try:
            total += int(Path(f"/proc/{pid}/statm").read_text().split()[1]) * page
        except (OSError, ValueError, IndexError):
            pass
    return total / 1e6


def run_way(backend: str, workers: int, address: str | None, args: argparse.Namespace, scratch: Path,
            cluster: Any) -> dict:
    from affexp.testing.ray_cluster import _session

    out = scratch / f"{backend}-{workers}-{time.monotonic_ns()}"
    cmd = [sys.executable, __file__, "--one", json.dumps([backend, workers, address, args.settings, args.chunk,
                                                          str(out)])]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True, start_new_session=True)
    peak, stop = [0.0], threading.Event()

    def sample() -> None:
        while not stop.is_set():
            pids = [p for p, _ in _session(proc.pid)]
            if cluster is not None:
                pids += [p for node in cluster.nodes for p in node.pids()]
            peak[0] = max(peak[0], _rss_mb(pids))
            time.sleep(0.1)

    thread = threading.Thread(target=sample, daemon=True)
    thread.start()
    stdout, _ = proc.communicate(timeout=1800)
    stop.set()
    thread.join()
    if proc.returncode:
        raise SystemExit(f"the {backend} run with {workers} workers failed")
    result = json.loads(stdout.strip().splitlines()[-1])
    result["total_rss_mb"] = peak[0]
    shutil.rmtree(out, ignore_errors=True)
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--settings", type=int, default=60)
    parser.add_argument("--chunk", type=int, default=10)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--one", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:
        backend, workers, address, settings, chunk, out = json.loads(args.one)
        print(json.dumps(_collect_once(backend, workers, address, settings, chunk, Path(out))))
        return

    from affexp.testing.ray_cluster import AUTH_ENV, LocalRayCluster

    os.environ.update(AUTH_ENV)   # the drivers started below inherit the cluster's token
    print("load before:", subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip())
    rows: list[tuple[str, dict, int]] = []
    with tempfile.TemporaryDirectory(prefix="affexp-bench-ray-") as tmp:
        scratch = Path(tmp)

        def best(backend: str, workers: int, address: str | None, cluster: Any) -> dict:
            runs = [run_way(backend, workers, address, args, scratch, cluster) for _ in range(args.repeats)]
            return min(runs, key=lambda r: r["seconds"])

        for workers in (1, 2):
            rows.append((f"joblib, {workers} worker{'s' * (workers > 1)}", best("joblib", workers, None, None),
                         workers))
        with LocalRayCluster(scratch / "cluster") as cluster:
            cluster.start_head(num_cpus=1)
            one = best("ray", 1, cluster.address, cluster)
            rows.append(("ray, 1 node (1 CPU), 1 worker", one, 1))
            cluster.add_node(num_cpus=1)
            two = best("ray", 2, cluster.address, cluster)
            rows.append(("ray, 2 nodes (1 CPU each), 2 workers", two, 2))
    print("load after: ", subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip())
    hashes = {r["hash"] for _, r, _ in rows}
    print(f"\n{args.settings} settings in chunks of {args.chunk} (kinematic world, 180 x 180 rays, 35 103 features); "
          f"best of {args.repeats}; one dataset hash for all ways: {len(hashes) == 1}")
    joblib = {w: r for name, r, w in rows if name.startswith("joblib")}
    header = f"{'way':38} {'inst/s':>7} {'vs joblib':>9} {'driver ms/chunk (get + write)':>29} {'block MB':>8} " \
             f"{'driver RSS MB':>13} {'total RSS MB':>12} {'disk MB':>7}"
    print(header)
    for name, r, w in rows:
        rate = r["instances"] / r["seconds"]
        ratio = rate / (joblib[w]["instances"] / joblib[w]["seconds"])
        ms = "{:.0f} + {:.0f}".format(*r["driver_ms_per_chunk"]) if r["driver_ms_per_chunk"] else "-"
        print(f"{name:38} {rate:7.1f} {ratio:9.2f} {ms:>29} {r['block_mb']:8.2f} {r['driver_rss_mb']:13.0f} "
              f"{r['total_rss_mb']:12.0f} {r['disk_mb']:7.1f}")


if __name__ == "__main__":
    main()
