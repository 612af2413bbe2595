"""Running independent chunk jobs on worker processes: joblib locally, or a Ray cluster.

Both backends run the same picklable job function and yield results as jobs finish, in
whatever order; the dataset does not depend on that order because every chunk is a pure
function of its setting indices and is written to its own files.
"""

from __future__ import annotations

import os
import signal
import threading
import time
import warnings
from collections.abc import Callable, Iterator, Sequence
from typing import Any, TypeVar

from affexp.errors import ConfigError

J = TypeVar("J")
R = TypeVar("R")

BACKENDS = ("joblib", "ray")


def run_jobs(fn: Callable[[J], Any], jobs: Sequence[J], backend: str = "joblib", workers: int = 1,
             ray_address: str | None = None, land: Callable[[J, Any], R] | None = None) -> Iterator[R]:
    """Yield ``fn(job)`` for every job as it completes - or, when ``land`` is given,
    ``land(job, fn(job))`` with ``land`` run in this process (the Ray backend's workers may
    be on machines that do not see this one's files; joblib's share them, and ``fn`` must
    then do the whole job itself, ``land`` being ignored).

    ``workers=1`` with joblib runs in this process (no pickling, easy debugging). With Ray,
    ``workers`` bounds the chunks in flight and ``ray_address`` says which cluster to join
    (see :mod:`affexp.cluster`: ``None`` means ``$RAY_ADDRESS`` if set, else a local
    instance of ``workers`` CPUs).
    """
    if workers < 1:
        raise ConfigError(f"collect.workers must be >= 1, got {workers}")
    if backend == "joblib":
        return _joblib(fn, jobs, workers)
    if backend == "ray":
        from affexp.collection.ray_backend import run_on_ray

        return run_on_ray(fn, jobs, workers, ray_address, land)
    raise ConfigError(f"unknown collect.backend {backend!r}; choose one of {', '.join(BACKENDS)}")


def _joblib(fn: Callable[[J], R], jobs: Sequence[J], workers: int) -> Iterator[R]:
    if workers == 1 or len(jobs) <= 1:
        for job in jobs:
            yield fn(job)
        return
    from joblib import Parallel, delayed

    _quiet_resource_tracker()
    # Stopped by Ctrl-C or SIGTERM, joblib warns that the chunks in flight were cancelled
    # (they are redone when the same command resumes), which would print a second line
    # after the job's one-line message. Only that warning is silenced.
    warnings.filterwarnings("ignore", message=r"\d+ tasks which were still being processed by the workers "
                            r"have been cancelled", category=UserWarning)
    parallel = Parallel(n_jobs=min(workers, len(jobs)), backend="loky", return_as="generator_unordered")
    try:
        yield from parallel(delayed(_in_worker)(fn, job, os.getpid()) for job in jobs)
    except BaseException:  # Ctrl-C, SIGTERM, a failed job: stop the workers now, and cleanly
        from joblib.externals.loky import get_reusable_executor

        get_reusable_executor().shutdown(wait=True, kill_workers=True)
        raise


def _quiet_resource_tracker() -> None:
    """Start multiprocessing's resource tracker (loky's workers share it) with its one
    warning silenced: a worker stopped with its job (Ctrl-C, SIGTERM) leaves the semaphore
    of numcodecs' blosc lock to it, and it frees that and says so on stderr after the job's
    last line. Nothing changes if the tracker already runs."""
    from multiprocessing import resource_tracker

    before = os.environ.get("PYTHONWARNINGS")
    os.environ["PYTHONWARNINGS"] = ",".join(filter(None, [before, "ignore:resource_tracker:UserWarning"]))
    try:
        resource_tracker.ensure_running()
    finally:
        if before is None:
            del os.environ["PYTHONWARNINGS"]
        else:
            os.environ["PYTHONWARNINGS"] = before


def _in_worker(fn: Callable[[J], R], job: J, driver: int) -> R:
    """Run ``fn(job)`` in a loky worker that dies with its driver (see :func:`die_with_parent`)."""
    die_with_parent(driver)
    return fn(job)


_watching: int | None = None


def die_with_parent(parent: int, interval: float = 0.2) -> None:
    """Make this worker process exit as soon as process ``parent`` (the driver) is gone.

    loky keeps its workers for minutes after their driver was killed (``kill -9``), and
    they go on computing the jobs already handed to them, writing into a dataset that the
    next run is resuming; a thread that checks who the parent is every ``interval`` seconds
    ends them instead. Ctrl-C is left to the driver (a terminal sends it to every process
    of the group): workers ignore SIGINT, and go when the driver goes.
    """
    global _watching
    if _watching == parent:
        return
    _watching = parent
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(interval)
        os._exit(1)

    threading.Thread(target=watch, name="affexp-die-with-parent", daemon=True).start()

