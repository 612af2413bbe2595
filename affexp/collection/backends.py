"""Running independent chunk jobs on worker processes: joblib locally, or a Ray cluster.

Both backends run the same picklable job function and yield results as jobs finish, in
whatever order; the dataset does not depend on that order because every chunk is a pure
function of its setting indices and is written to its own files.
"""

from __future__ import annotations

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

    parallel = Parallel(n_jobs=min(workers, len(jobs)), backend="loky", return_as="generator_unordered")
    yield from parallel(delayed(fn)(job) for job in jobs)
