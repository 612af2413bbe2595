"""Joining a Ray cluster: which address, one-line errors, and noticing that it is gone.

Used by the collection's Ray backend (``collect.backend=ray``) and by the sweep launcher
(``hydra/launcher=ray_cluster``). The address follows Ray's own convention:

* an explicit address (``collect.ray_address``, ``hydra.launcher.address``): ``host:port``
  of the head's GCS, ``auto`` (the cluster this machine belongs to) or ``ray://host:port``
  (the head's Ray Client server, for a driver outside the cluster);
* else ``$RAY_ADDRESS`` if set;
* else a local instance of Ray started for the job (``local`` forces one).

Only a local instance is sized by the job (``num_cpus``): a running cluster has its own
resources, and Ray refuses them when connecting.

A driver whose cluster disappears (head node lost, network cut) is terminated by Ray's core
worker after 60 s without the GCS, with a C++ log line; :class:`ClusterWatch` notices first
(the head stops accepting connections) so the job can stop with one line and keep what it
has written. A driver joined through the GCS address (not ``ray://``) runs a core worker
that can end the process sooner - when it touches the lost head's object store, say - with a
hard exit that runs no Python; :func:`ray_session` then keeps an
:func:`~affexp.exit_notice.exit_notice` so that the job still ends with one line. A Ray Client
driver (``ray://``) has no core worker: losing the cluster is a Python error there, which
the caller reports.
"""

from __future__ import annotations

import contextlib
import logging
import os
import socket
import time
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

from affexp.errors import AffexpError, MissingExtraError
from affexp.exit_notice import exit_notice

log = logging.getLogger(__name__)

#: Seconds without an answer from the head after which the cluster counts as lost (Ray
#: itself ends the driver after 60 s; a restarting GCS comes back within a few seconds).
LOST_AFTER_S = 10.0


class ClusterError(AffexpError):
    """The Ray cluster cannot be reached, or lost work beyond what Ray retries."""


class ClusterLost(ClusterError):
    """The cluster went away (or lost a task past its retries) while a job was using it."""


def import_ray(what: str) -> Any:
    try:
        import ray
    except ImportError:
        raise MissingExtraError(f"{what} needs Ray: pip install 'affexp[ray]'") from None
    return ray


def resolve_address(configured: str | None) -> str | None:
    """The address to join, or ``None`` for a local instance started for the job."""
    if configured in (None, ""):
        configured = os.environ.get("RAY_ADDRESS") or None
    if configured == "local":
        return None
    return configured


def _host_port(address: str) -> tuple[str, int] | None:
    text = address.split("://", 1)[-1].rsplit("/", 1)[0]
    host, _, port = text.rpartition(":")
    try:
        return (host or "127.0.0.1"), int(port)
    except ValueError:
        return None


def _answers(host: str, port: int, timeout: float = 1.0) -> bool:
    try:
        with socket.create_connection((host, port), timeout=timeout):
            return True
    except OSError:
        return False


@dataclass
class ClusterWatch:
    """Polls the head (GCS or Ray Client server) while a job waits on the cluster."""

    address: str | None           # what was joined (for messages); None = a local instance
    probe: tuple[str, int] | None  # where the head answers
    lost_after: float = LOST_AFTER_S
    _silent_since: float | None = field(default=None, repr=False)

    def check(self) -> None:
        """Raise :class:`ClusterLost` once the head has not answered for ``lost_after`` seconds."""
        if self.probe is None:
            return
        if _answers(*self.probe):
            self._silent_since = None
            return
        now = time.monotonic()
        if self._silent_since is None:
            self._silent_since = now
            log.warning("the Ray cluster at %s does not answer; waiting up to %.0f s for it", self.where,
                        self.lost_after)
        elif now - self._silent_since >= self.lost_after:
            raise ClusterLost(f"lost the Ray cluster at {self.where} (no answer for {self.lost_after:.0f} s)")

    @property
    def where(self) -> str:
        return self.address or (f"{self.probe[0]}:{self.probe[1]}" if self.probe else "this machine")


@contextlib.contextmanager
def ray_session(address: str | None, *, local_cpus: int, what: str,
                init: Mapping[str, Any] | None = None, ended: str | None = None) -> Iterator[ClusterWatch]:
    """Ray initialised for the ``with`` block (joined, or started locally with ``local_cpus``)
    and shut down after it, unless it was already initialised (a job that runs as a Ray
    task, or a caller's own ``ray.init``). Yields the watch on the head.

    ``ended`` is the error printed (as ``affexp: error: ...``, ``{address}`` replaced by the
    address joined) if Ray ends the process with a hard exit in the block while it is joined
    to a running cluster through the GCS address."""
    ray = import_ray(what)
    if ray.is_initialized():
        yield _watch(ray, None)
        return
    target = resolve_address(address)
    hard_exit = ended is not None and target is not None and "://" not in target
    notice = exit_notice(f"affexp: error: {ended}".format(address=target)) if hard_exit else contextlib.nullcontext()
    with notice, _joined(ray, target, local_cpus=local_cpus, what=what, init=init) as watch:
        yield watch


@contextlib.contextmanager
def _joined(ray: Any, target: str | None, *, local_cpus: int, what: str,
            init: Mapping[str, Any] | None) -> Iterator[ClusterWatch]:
    kwargs: dict[str, Any] = {"log_to_driver": False, "logging_level": logging.WARNING, **dict(init or {})}
    if target is None:
        kwargs.update(address="local", num_cpus=local_cpus, include_dashboard=False)
    else:
        kwargs["address"] = target
    try:
        ray.init(**kwargs)
    except (ConnectionError, ValueError, RuntimeError) as exc:
        first = " ".join(str(exc).split()) or type(exc).__name__
        where = f"at {target}" if target else "locally"
        raise ClusterError(f"{what} could not join a Ray cluster {where}: {first} (start one with `ray start "
                           f"--head`, or set the address: collect.ray_address / hydra.launcher.address / "
                           f"RAY_ADDRESS)") from None
    try:
        watch = _watch(ray, target)
        if target is not None:
            resources = ray.cluster_resources()
            log.info("%s: joined the Ray cluster at %s (%d nodes, %g CPUs)", what, target,
                     sum(n["Alive"] for n in ray.nodes()), resources.get("CPU", 0))
        yield watch
    finally:
        lost = False
        with contextlib.suppress(Exception):
            lost = not watch_alive(watch)
        if not lost:
            ray.shutdown()
        # A driver whose cluster is gone skips the shutdown, which waits on the dead GCS;
        # the process ends soon after (the job stops with its one-line error).


def watch_alive(watch: ClusterWatch) -> bool:
    return watch.probe is None or _answers(*watch.probe)


def _watch(ray: Any, target: str | None) -> ClusterWatch:
    probe = _host_port(target) if target and "://" in target else None
    if probe is None:
        with contextlib.suppress(Exception):
            probe = _host_port(ray.get_runtime_context().gcs_address)
    return ClusterWatch(target, probe)


def task_error(ray: Any, exc: BaseException) -> BaseException:
    """The exception to raise for a failed task: the worker's own :class:`AffexpError` (a
    one-line error raised on a node), else ``exc``."""
    cause = getattr(exc, "cause", None)
    if isinstance(exc, ray.exceptions.RayTaskError) and isinstance(cause, AffexpError):
        return cause
    return exc
