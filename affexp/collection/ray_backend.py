"""``collect.backend=ray``: chunk jobs as Ray tasks, on a running cluster or a local instance.

Every job is one task of one CPU; at most ``workers`` are in flight, so the driver holds
at most that many results. A task's result streams back as soon as it finishes and is
handed to ``land`` on the driver (which writes the block there: workers on other machines
need neither the job's directory nor its checkout, only the installed packages).

Losing a machine: a task whose node dies is run again by Ray on the nodes left (up to
:data:`MAX_RETRIES` times; a chunk is a pure function of its settings, so a rerun gives
the same block). Losing the cluster: the head stops answering, :class:`ClusterWatch`
notices within :data:`~affexp.cluster.LOST_AFTER_S` and the job stops with a one-line
:class:`~affexp.cluster.ClusterLost`; the blocks already written stay, and running the job again resumes
from them. (A driver joined through the head's GCS address may be ended by Ray itself before
that, with a hard exit: its last line is then :data:`ENDED`.) An error a worker raises on
purpose (an :class:`~affexp.errors.AffexpError`: a node without the simulator's plugin, say)
is re-raised as it is.
"""

from __future__ import annotations

import logging
import time
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from typing import Any, TypeVar

from affexp.cluster import ClusterError, ClusterLost, import_ray, ray_session, task_error, watch_alive

J = TypeVar("J")
R = TypeVar("R")

log = logging.getLogger(__name__)

#: Reruns of a chunk whose worker or node died (Ray's own default for tasks). Exceptions
#: raised by the chunk itself are not retried: they would fail again.
MAX_RETRIES = 3
#: How often the driver looks at the head while no chunk finishes (seconds).
POLL_S = 1.0
#: The job's last line if it dies without unwinding while joined to a cluster (Ray's own
#: hard exit when the head goes, or a kill): see :func:`~affexp.cluster.ray_session`.
ENDED = ("the job ended during the Ray collection at {address} (the cluster went away, or the process was killed); "
         "run the same job again to resume from the blocks already written")


def chunk_task(fn: Callable[[J], Any], job: J) -> tuple[str, Any]:
    """The task body: the chunk's result and the id of the node that computed it."""
    import ray

    return ray.get_runtime_context().get_node_id(), fn(job)


def run_on_ray(fn: Callable[[J], Any], jobs: Sequence[J], workers: int, address: str | None,
               land: Callable[[J, Any], R] | None = None) -> Iterator[R]:
    """Yield ``land(job, fn(job))`` (or ``fn(job)``) for every job as its task finishes."""
    ray = import_ray("collect.backend=ray")
    with ray_session(address, local_cpus=workers, what="collect", ended=ENDED) as watch:
        remote = ray.remote(chunk_task).options(num_cpus=1, max_retries=MAX_RETRIES, retry_exceptions=False,
                                              name=f"affexp.{getattr(fn, '__name__', 'chunk')}")
        cpus = ray.cluster_resources().get("CPU", 0)
        if watch.address is not None and workers < cpus:
            log.info("collect: %d chunks at a time (collect.workers) on a cluster of %g CPUs", workers, cpus)
        queue: deque[J] = deque(jobs)
        pending: dict[Any, J] = {}
        nodes: set[str] = set()
        receive_s, land_s, done_count = 0.0, 0.0, 0
        try:
            while queue or pending:
                while queue and len(pending) < workers:
                    job = queue.popleft()
                    try:
                        pending[remote.remote(fn, job)] = job
                    except ConnectionError as exc:  # the cluster went away while submitting
                        raise _failure(ray, exc, watch) from None
                try:
                    ready, _ = ray.wait(list(pending), num_returns=1, timeout=POLL_S)
                except ConnectionError as exc:  # a Ray Client whose server went away
                    raise _failure(ray, exc, watch) from None
                if not ready:
                    watch.check()
                    continue
                job = pending.pop(ready[0])
                t = time.perf_counter()
                try:
                    node, out = ray.get(ready[0])
                except (ray.exceptions.RayError, ConnectionError) as exc:
                    raise _failure(ray, exc, watch) from None
                t_got = time.perf_counter()
                result = land(job, out) if land is not None else out
                receive_s, land_s = receive_s + t_got - t, land_s + time.perf_counter() - t_got
                done_count += 1
                nodes.add(node)
                yield result
        finally:
            # A job stopped early (an error, or the caller) leaves no work behind - unless the
            # cluster is gone, where cancelling would only make a Ray Client try to reconnect.
            for ref in pending if watch_alive(watch) else ():
                try:
                    ray.cancel(ref, force=True)
                except Exception:  # noqa: BLE001 - the cluster may be gone already
                    pass
        if done_count:
            log.info("collect: %d chunks on %d Ray node%s; the driver spent %.1f ms per chunk receiving and "
                     "%.1f ms writing", done_count, len(nodes), "" if len(nodes) == 1 else "s",
                     1e3 * receive_s / done_count, 1e3 * land_s / done_count)


def _failure(ray: Any, exc: BaseException, watch: Any) -> BaseException:
    err = task_error(ray, exc)
    if err is not exc:
        return err
    if isinstance(exc, ray.exceptions.RayTaskError):
        text = str(exc)
        if "failed to import on the worker" in text:  # a node without affexp, or another version of it
            last = (text.strip().splitlines() or [""])[-1].strip()
            return ClusterError(f"the Ray workers at {watch.where} cannot run affexp's collection ({last}); install "
                                f"the same affexp and plugins as this machine on every node")
        return exc  # a bug in the chunk code: its traceback is what helps
    if not watch_alive(watch):
        return ClusterLost(f"lost the Ray cluster at {watch.where} ({type(exc).__name__})")
    first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
    return ClusterLost(f"a collection chunk was lost on the Ray cluster at {watch.where} after {MAX_RETRIES} "
                        f"retries ({type(exc).__name__}: {first})")
