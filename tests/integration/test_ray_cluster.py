"""affexp on a real Ray cluster: two nodes started with ``ray start`` on this machine.

The job joins the cluster the ways a user does (``RAY_ADDRESS``, ``ray://`` through
``collect.ray_address``, ``hydra.launcher.address``), gives joblib's dataset hash, survives
losing a worker node mid-collection (Ray redoes the lost chunks on the node left), stops
with one line when the whole cluster goes and resumes from the blocks it kept; a two-job
sweep runs as Ray tasks on both nodes, recorded as child runs of one MLflow parent, and a
sweep job lost with its node is one line, a KILLED child run and a FAILED parent. A job on
the head's machine, joined through the GCS address, that Ray itself ends with a hard exit
when the cluster goes still ends with one line of affexp's.

The nodes are stopped by their process ids when the module ends, whatever happened; the
test of the lost cluster checks that none of their processes is left, and the last test
starts a cluster of its own.
"""

from __future__ import annotations

import contextlib
import os
import re
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from mlflow.tracking import MlflowClient

pytest.importorskip("ray")

from affexp.collection.ray_backend import ENDED  # noqa: E402
from affexp.stages.cache import stage_lock  # noqa: E402
from affexp.testing.ray_cluster import AUTH_ENV, LocalRayCluster  # noqa: E402

pytestmark = [pytest.mark.ray, pytest.mark.slow]

AFFEXP = Path(sys.executable).with_name("affexp")
#: 12 chunks of 2 settings: long enough to lose a node while chunks are in flight.
COLLECT = ["debug=kinematic", "stages=[collect]", "recording.enabled=false", "collect.settings=24",
           "collect.chunk_size=2", "collect.workers=2"]


def _env(root: Path, **extra: str) -> dict[str, str]:
    env = {**os.environ, **AUTH_ENV, "AFFEXP_CACHE": str(root / "cache"), **extra}
    for key in ("MLFLOW_TRACKING_URI", *(() if "RAY_ADDRESS" in extra else ("RAY_ADDRESS",))):
        env.pop(key, None)
    return env


def _affexp(root: Path, args: list[str], env: dict[str, str], timeout: float = 300) -> subprocess.CompletedProcess[str]:
    root.mkdir(parents=True, exist_ok=True)
    return subprocess.run([str(AFFEXP), *args], cwd=root, capture_output=True, text=True, env=env, timeout=timeout)


def _hash(stdout: str) -> str:
    found = re.search(r"^dataset\s+([0-9a-f]{64})\s", stdout, re.M)
    assert found, stdout[-2000:]
    return found.group(1)


def _blocks(root: Path) -> list[Path]:
    return sorted((root / "cache" / "collect").glob("*/blocks/block-*.json"))


class Driver:
    """An affexp job run in the background, stopped by its id if the test ends first."""

    def __init__(self, root: Path, args: list[str], env: dict[str, str]) -> None:
        root.mkdir(parents=True, exist_ok=True)
        self.proc = subprocess.Popen([str(AFFEXP), *args], cwd=root, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     text=True, env=env)

    def wait_until(self, condition, what: str, timeout: float = 120) -> None:  # noqa: ANN001
        deadline = time.monotonic() + timeout
        while not condition():
            if self.proc.poll() is not None:
                out, err = self.proc.communicate()
                pytest.fail(f"the job ended before {what}:\n{out[-1500:]}\n{err[-1500:]}")
            if time.monotonic() > deadline:
                pytest.fail(f"timed out waiting for {what}")
            time.sleep(0.05)

    def finish(self, timeout: float = 180) -> tuple[int, str, str]:
        out, err = self.proc.communicate(timeout=timeout)
        return self.proc.returncode, out, err

    def __enter__(self) -> "Driver":
        return self

    def __exit__(self, *exc: object) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.communicate()


#: What Ray prints when its client server could not start a job's own server (not our failure).
CLIENT_START_FAILURES = ("Starting Ray client server failed", "Initialization failure from server")


def _client_job(root: Path, args: list[str], env: dict[str, str]) -> Driver:
    """A job joining through Ray Client, running once it wrote a first block; started again
    (up to four times in all) if the head's Ray Client server failed to start the job's own
    server process ("Starting Ray client server failed": its shim process exits at once, with
    empty logs), which Ray 2.61 does now and then on a loaded machine - twice in a row in one
    CI run of 2026-12-21, with CLI tests on the other core (logs in the cluster's
    ray-logs/). The same start fails inside Ray's proxier too ("Initialization failure from
    server": psutil met a zombie of that process while reading its command line, CI run of
    2026-12-24)."""
    attempts = 4
    for attempt in range(attempts):
        job = Driver(root, args, env)
        deadline = time.monotonic() + 120
        while job.proc.poll() is None and not _blocks(root) and time.monotonic() < deadline:
            time.sleep(0.05)
        if job.proc.poll() is None or attempt == attempts - 1:
            return job
        out, err = job.proc.communicate()
        if not any(m in err for m in CLIENT_START_FAILURES):
            pytest.fail(f"the job ended before collecting:\n{out[-1500:]}\n{err[-1500:]}")
        time.sleep(2)  # the head frees the failed server's port first
    raise AssertionError("unreachable")


@pytest.fixture(scope="module")
def cluster(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LocalRayCluster]:
    with LocalRayCluster(tmp_path_factory.mktemp("ray") / "cluster") as c:
        c.start_head(num_cpus=1)
        c.add_node(num_cpus=1)
        yield c


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> str:
    """The dataset hash of the same collection with joblib on this machine."""
    root = tmp_path_factory.mktemp("joblib")
    out = _affexp(root, [*COLLECT, "collect.backend=joblib"], _env(root))
    assert out.returncode == 0, out.stderr[-3000:]
    return _hash(out.stdout)


def test_a_lost_worker_node_s_chunks_are_redone_on_the_node_left(cluster: LocalRayCluster, reference: str,
                                                                tmp_path: Path) -> None:
    # Joined through Ray's own convention, RAY_ADDRESS (collect.ray_address left null).
    worker = cluster.nodes[1]
    with Driver(tmp_path, [*COLLECT, "collect.backend=ray"], _env(tmp_path, RAY_ADDRESS=cluster.address)) as job:
        job.wait_until(lambda: worker.task_pids("affexp.ship_chunk"), "a chunk running on the second node")
        assert len(_blocks(tmp_path)) < 12
        cluster.kill(worker)  # every process of the node at once, as a machine that loses power
        code, out, err = job.finish()
    assert code == 0, err[-3000:]
    assert "joined the Ray cluster at " + cluster.address + " (2 nodes, 2 CPUs)" in err
    assert "12 chunks on 1 Ray node" in err or "12 chunks on 2 Ray nodes" in err
    assert "Traceback" not in err and "affexp: error:" not in err  # (nor the line of a job that died)
    assert _hash(out) == reference
    assert len(_blocks(tmp_path)) == 12
    # The cluster goes on with its head alone; a new node joins for the tests after this one.
    cluster.add_node(num_cpus=1)


def test_a_two_job_sweep_runs_as_ray_tasks_recorded_as_children_of_one_parent(cluster: LocalRayCluster,
                                                                              tmp_path: Path) -> None:
    args = ["-m", "debug=kinematic", "stages=[collect,learn]", "recording.enabled=false", "collect.settings=6",
            "classifier=svm,knn", "hydra/launcher=ray_cluster", f"hydra.launcher.address={cluster.address}",
            "hydra.launcher.num_cpus=1"]
    out = _affexp(tmp_path, args, _env(tmp_path))
    assert out.returncode == 0, out.stderr[-3000:]
    # One job per node (each has one CPU, each job asks for one): both ran at once.
    nodes = re.findall(r"hydra/launcher=ray_cluster: job (\d) finished on node ([0-9a-f]+)", out.stderr + out.stdout)
    assert sorted(j for j, _ in nodes) == ["0", "1"]
    assert len({n for _, n in nodes}) == 2
    client = MlflowClient(f"sqlite:///{tmp_path / 'runs' / 'mlflow.db'}")
    runs = client.search_runs([client.get_experiment_by_name("affexp").experiment_id])
    parents = [r for r in runs if r.data.tags.get("sweep") == "parent"]
    assert len(parents) == 1 and parents[0].info.status == "FINISHED"
    assert parents[0].data.params["hydra/launcher"] == "ray_cluster"
    children = [r for r in runs if r.data.tags.get("mlflow.parentRunId") == parents[0].info.run_id]
    assert sorted(c.data.params["classifier.name"] for c in children) == ["knn", "svm"]
    assert all(c.info.status == "FINISHED" for c in children)
    assert {c.info.run_name for c in children} == {"classifier=svm", "classifier=knn"}
    # The two jobs shared one collection through the stage cache.
    assert len([d for d in (tmp_path / "cache" / "collect").iterdir() if d.is_dir()]) == 1


def _collect_dir(root: Path, overrides: list[str]) -> Path:
    """The collect stage's folder of a job with ``overrides`` whose cache is ``root/cache``."""
    from hydra import compose, initialize_config_module

    from affexp.stages.cache import stage_dir
    from affexp.stages.collect import collect_settings_hash_parts

    with initialize_config_module("affexp.conf", version_base="1.3"):
        cfg = compose("config", overrides=overrides)
    return stage_dir(root / "cache", "collect",
                     collect_settings_hash_parts(cfg.collect, cfg.simulator, cfg.features, cfg.seed))


def _children(root: Path) -> list[Any]:
    client = MlflowClient(f"sqlite:///{root / 'runs' / 'mlflow.db'}")
    runs = client.search_runs([client.get_experiment_by_name("affexp").experiment_id])
    return [r for r in runs if "mlflow.parentRunId" in r.data.tags]


def test_a_sweep_job_lost_with_its_node_is_a_killed_child_run(cluster: LocalRayCluster, tmp_path: Path) -> None:
    job_args = ["debug=kinematic", "stages=[collect]", "recording.enabled=false"]
    args = ["-m", *job_args, "classifier=svm,knn", "hydra/launcher=ray_cluster",
            f"hydra.launcher.address={cluster.address}", "hydra.launcher.num_cpus=1"]
    collect_dir = _collect_dir(tmp_path, [*job_args, "classifier=svm"])  # both jobs': no classifier in it
    worker = next(n for n in cluster.nodes if n.alive and not n.head)  # (a node lost earlier stays listed)
    # The test holds the collection's lock, as a job computing it would: neither job (one per
    # node) gets past its collect stage until the second node is gone, whatever the load.
    held = contextlib.ExitStack()
    held.enter_context(stage_lock(collect_dir))
    with held, Driver(tmp_path, args, _env(tmp_path)) as job:
        # (Child runs are looked for once a job runs: the sweep has made the MLflow store by then.)
        job.wait_until(lambda: worker.task_pids("affexp job")
                       and [r.info.status for r in _children(tmp_path)] == ["RUNNING"] * 2,
                       "both jobs running, one on the second node")
        cluster.kill(worker)  # the machine and the job on it, at once
        held.close()  # the job on the head goes on
        code, out, err = job.finish()
    cluster.add_node(num_cpus=1)  # for the tests after this one, whatever this one finds
    assert code == 2, err[-3000:]
    lines = [line for line in err.splitlines() if line.startswith("affexp: error:")]
    assert len(lines) == 1 and err.strip().splitlines()[-1] == lines[0], err[-3000:]
    lost = re.fullmatch(r"affexp: error: job (\d) \(.* (classifier=\w+)\) was lost on the Ray cluster \(\w+: .+\)",
                        lines[0])
    assert lost, lines[0]
    assert "Traceback" not in err
    # The other job, on the head, collected into the folder whose lock the test held.
    assert re.search(rf"^dataset\s+[0-9a-f]{{64}}\s+{re.escape(str(collect_dir))}$", out, re.M), out[-3000:]
    assert re.search(rf"hydra/launcher=ray_cluster: job {1 - int(lost.group(1))} finished on node", out + err)
    children = {r.info.run_name: r for r in _children(tmp_path)}
    assert sorted(children) == ["classifier=knn", "classifier=svm"]
    other = ({"classifier=svm", "classifier=knn"} - {lost.group(2)}).pop()
    assert children[lost.group(2)].info.status == "KILLED"
    assert children[other].info.status == "FINISHED"
    assert children[other].data.metrics["collect/instances"] > 0
    parents = {r.data.tags["mlflow.parentRunId"] for r in children.values()}
    assert len(parents) == 1
    parent = MlflowClient(f"sqlite:///{tmp_path / 'runs' / 'mlflow.db'}").get_run(parents.pop())
    assert parent.data.tags["sweep"] == "parent" and parent.info.status == "FAILED"


def _resumes_with_joblib(tmp_path: Path, env: dict[str, str], reference: str, kept: int) -> None:
    """The same job, run again without the cluster, collects only the rest: the reference
    hash, with the ``kept`` blocks resumed."""
    again = _affexp(tmp_path, [*COLLECT, "collect.backend=joblib"], env)
    assert again.returncode == 0, again.stderr[-3000:]
    assert _hash(again.stdout) == reference
    client = MlflowClient(f"sqlite:///{tmp_path / 'runs' / 'mlflow.db'}")
    run = client.search_runs([client.get_experiment_by_name("affexp").experiment_id], order_by=["start_time DESC"])[0]
    assert run.data.metrics["collect/resumed_chunks"] == kept


def test_a_lost_cluster_stops_the_job_with_one_line_and_it_resumes(cluster: LocalRayCluster, reference: str,
                                                                   tmp_path: Path) -> None:
    # A driver outside the cluster (Ray Client, ray://); Ray's 30 s of reconnect attempts shortened.
    env = _env(tmp_path, RAY_CLIENT_RECONNECT_GRACE_PERIOD="3")
    args = [*COLLECT, "collect.backend=ray", f"collect.ray_address={cluster.client_address}"]
    pids = [pid for node in cluster.nodes for pid in node.pids()]
    with _client_job(tmp_path, args, env) as job:
        job.wait_until(lambda: len(_blocks(tmp_path)) >= 1, "a first block")
        for node in list(cluster.nodes):  # the head first: the whole cluster is lost at once
            cluster.kill(node)
        code, out, err = job.finish()
    cluster.stop()
    kept = len(_blocks(tmp_path))
    assert code != 0
    lines = [line for line in err.strip().splitlines() if line.startswith("affexp: error:")]
    assert len(lines) == 1, err[-3000:]
    assert lines[0].startswith(f"affexp: error: lost the Ray cluster at {cluster.client_address}")
    assert f"{kept} of the 12 blocks to do were written and are kept: run the same job again" in lines[0]
    assert "Traceback" not in err
    assert 1 <= kept < 12
    # Nothing of the cluster is left behind: every process of both nodes has ended.
    assert not [pid for pid in pids if Path(f"/proc/{pid}").exists()
                and "Z" not in Path(f"/proc/{pid}/stat").read_text().split(")")[-1][:3]]

    # Later, without the cluster: the same job resumes from the kept blocks.
    _resumes_with_joblib(tmp_path, env, reference, kept)


def test_a_driver_ended_by_ray_itself_when_the_cluster_goes_still_ends_with_one_line(reference: str,
                                                                                       tmp_path: Path) -> None:
    # A job on the head's machine joins through the GCS address `ray start --head` prints (not
    # ray://). Ray's core worker in it ends the process with a hard exit, which runs no Python of
    # the job, once the head is gone: at once when it touches the head's object store, else after
    # gcs_rpc_server_reconnect_timeout_s without the GCS (60 s; 2 here, so always before affexp's
    # own watch gives up at 10 s). The module's cluster is stopped by now: a head of its own.
    env = _env(tmp_path, RAY_gcs_rpc_server_reconnect_timeout_s="2")
    with LocalRayCluster(tmp_path / "cluster") as own:
        head = own.start_head(num_cpus=2)
        with Driver(tmp_path, [*COLLECT, "collect.backend=ray", f"collect.ray_address={own.address}"], env) as job:
            job.wait_until(lambda: len(_blocks(tmp_path)) >= 1, "a first block")
            own.kill(head)  # the whole cluster, the driver's own node with it
            code, out, err = job.finish()
    kept = len(_blocks(tmp_path))
    assert code != 0
    line = "affexp: error: " + ENDED.format(address=own.address)
    lines = [text for text in err.splitlines() if text.strip()]
    assert lines[-1] == line, err[-3000:]
    assert [text for text in lines if text.startswith("affexp: error:")] == [line]
    assert "Traceback" not in err
    assert 1 <= kept < 12
    # The watcher that printed the line has ended with it.
    assert not [p for p in Path("/proc").glob("[0-9]*/cmdline") if line.encode() in _read(p)]

    _resumes_with_joblib(tmp_path, env, reference, kept)


def _read(path: Path) -> bytes:
    try:
        return path.read_bytes()
    except OSError:  # a process that ended meanwhile
        return b""
