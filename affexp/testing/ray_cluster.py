"""A Ray cluster of several nodes on this machine, for tests and benchmarks.

:class:`LocalRayCluster` runs the same commands as a real cluster - ``ray start --head`` and
``ray start --address <head>`` per extra node - on 127.0.0.1, each node with a few CPUs,
its own free ports and a temporary directory of its own, so it never meets another Ray
instance on the machine. It never runs ``ray stop`` (which stops every Ray instance of the
user): each node is stopped by the ids of the processes of its own session, and a node whose
starter dies (a killed test run) stops itself. A node can be killed mid-work
(:meth:`LocalRayCluster.kill`) to see what a job does when a machine of a real cluster is lost.
(Ray may still give the nodes the machine's address rather than 127.0.0.1; they are on this
machine either way.)

``python`` chooses the interpreter the nodes (and so their workers) run (another
environment's, to try workers installed differently from the driver)::

    with LocalRayCluster(tmp_path) as cluster:
        cluster.start_head(num_cpus=1)
        cluster.add_node(num_cpus=1)
        ... collect.ray_address=cluster.address ...
        cluster.kill(cluster.nodes[1])

A driver of such a cluster needs :data:`AUTH_ENV` in its environment: Ray 2.61 and newer
start a cluster with token authentication unless told otherwise, and the cluster's token is
one made for this process, not the user's ``~/.ray/auth_token``.
"""

from __future__ import annotations

import os
import re
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

#: Token authentication with a token of this process's own (Ray 2.61 turns it on by default
#: and a node without a token does not start; older Ray ignores both variables). Nodes get it,
#: and a driver of the cluster must have it too.
AUTH_ENV = {"RAY_AUTH_MODE": "token", "RAY_AUTH_TOKEN": secrets.token_hex(32)}
#: Ray's health checks tuned so that a killed node is declared dead in about two seconds
#: (the defaults take 30 s), and no memory monitor: on a machine shared with other jobs,
#: Ray would otherwise kill our workers for memory that other processes use; and the token.
NODE_ENV = {"RAY_health_check_period_ms": "500", "RAY_health_check_failure_threshold": "4",
            "RAY_health_check_initial_delay_ms": "1000", "RAY_memory_monitor_refresh_ms": "0",
            "RAY_USAGE_STATS_ENABLED": "0", **AUTH_ENV}
#: Object store per node: Ray's minimum is 75 MB; chunks of a small collection are far smaller.
OBJECT_STORE_BYTES = 100 * 1024 * 1024


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _listening(port: int, host: str = "127.0.0.1") -> bool:
    with socket.socket() as s:
        s.settimeout(0.5)
        return s.connect_ex((host, port)) == 0


def _node_ip(log: Path) -> str:
    """The address Ray chose for a node (``Local node IP`` in its ``ray start`` output)."""
    text = re.sub(r"\x1b\[[0-9;]*m", "", log.read_text(errors="replace"))
    found = re.search(r"Local node IP: (\S+)", text)
    return found.group(1) if found else "127.0.0.1"


@dataclass
class RayNode:
    """One ``ray start`` of the cluster: its blocking process leads a session that holds
    the node's raylet, agents and workers."""

    name: str
    process: subprocess.Popen[bytes]   # leads the node's session
    log: Path
    num_cpus: int
    head: bool = False

    @property
    def pid(self) -> int:
        return self.process.pid

    @property
    def alive(self) -> bool:
        return self.process.poll() is None

    def pids(self) -> list[int]:
        """Every process of the node: its session (workers get process groups of their own)."""
        return [pid for pid, _ in _session(self.pid)]

    def task_pids(self, name: str = "") -> list[int]:
        """Processes of the node running a Ray task (process title ``ray::<task name>``)."""
        busy = [pid for pid, cmd in _session(self.pid)
                if cmd.startswith("ray::") and not cmd.startswith(("ray::IDLE", "ray::DashboardAgent",
                                                                      "ray::RuntimeEnv"))]
        return [pid for pid, cmd in _session(self.pid) if pid in busy and cmd.startswith(f"ray::{name}")]


def _session(sid: int) -> list[tuple[int, str]]:
    """``(pid, command line)`` of the live processes of session ``sid`` (Linux ``/proc``)."""
    out = []
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            stat = (proc / "stat").read_text()
            fields = stat[stat.rindex(")") + 2:].split()
            if int(fields[3]) != sid or fields[0] == "Z":
                continue
            cmd = (proc / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace").strip()
        except (OSError, ValueError, IndexError):
            continue
        out.append((int(proc.name), cmd))
    return out


def _die_with_parent() -> None:
    """In the child before exec: SIGTERM it when the process that started it ends, so a
    killed test run does not leave a cluster behind (``ray start --block`` then stops its node)."""
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


@dataclass
class LocalRayCluster:
    """Ray nodes on 127.0.0.1; a context manager that stops them all on exit."""

    root: Path
    python: str = sys.executable
    cwd: Path | None = None          # the nodes' working directory (and so their workers')
    env: dict[str, str] = field(default_factory=dict)
    nodes: list[RayNode] = field(default_factory=list)
    port: int = 0
    client_port: int = 0

    def __post_init__(self) -> None:
        self.root = Path(self.root)
        self.root.mkdir(parents=True, exist_ok=True)

    def __enter__(self) -> "LocalRayCluster":
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    @property
    def address(self) -> str:
        """What ``ray start --address``, ``ray.init(address=...)`` and ``RAY_ADDRESS`` take."""
        return f"127.0.0.1:{self.port}"

    @property
    def client_address(self) -> str:
        """The head's Ray Client server (``ray://``), for drivers outside the cluster."""
        return f"ray://127.0.0.1:{self.client_port}"

    @property
    def temp_dir(self) -> Path:
        # Short: Ray puts unix sockets under it (107 characters at most).
        return Path("/tmp") / f"affexp-ray-{os.getpid()}-{id(self) % 100000}"

    def _start(self, name: str, args: list[str], num_cpus: int, head: bool, timeout: float) -> RayNode:
        log = self.root / f"{name}.log"
        env = {**os.environ, **NODE_ENV, **self.env}
        env.pop("RAY_ADDRESS", None)
        if self.python != sys.executable:  # an environment of its own: nothing of the caller's paths
            env.pop("PYTHONPATH", None)
        cmd = [self.python, "-m", "ray.scripts.scripts", "start", "--block", f"--num-cpus={num_cpus}",
               f"--object-store-memory={OBJECT_STORE_BYTES}", f"--temp-dir={self.temp_dir}",
               "--disable-usage-stats", *args]
        with log.open("wb") as out:
            proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, env=env, cwd=self.cwd or self.root,
                                    start_new_session=True, preexec_fn=_die_with_parent)
        node = RayNode(name, proc, log, num_cpus, head)
        self.nodes.append(node)
        deadline = time.monotonic() + timeout
        while b"block forever" not in log.read_bytes():
            if proc.poll() is not None or time.monotonic() > deadline:
                self.kill(node)
                tail = log.read_text(errors="replace")[-2000:]
                raise RuntimeError(f"ray node {name} did not start (exit {proc.poll()}):\n{tail}")
            time.sleep(0.2)
        return node

    def start_head(self, num_cpus: int = 1, timeout: float = 120.0) -> RayNode:
        self.port, self.client_port, agent_port = free_port(), free_port(), free_port()
        args = ["--head", "--node-ip-address=127.0.0.1", f"--port={self.port}",
                f"--ray-client-server-port={self.client_port}", "--include-dashboard=false",
                f"--dashboard-port={free_port()}", f"--dashboard-agent-listen-port={free_port()}",
                f"--runtime-env-agent-port={agent_port}"]
        node = self._start("head", args, num_cpus, True, timeout)
        deadline = time.monotonic() + timeout
        # The Ray Client server comes up last, and it can only serve a client (ray://) once
        # the runtime-env agent answers: before that, a client gets "Starting Ray client
        # server failed".
        ip = _node_ip(node.log)  # where the agent listens: the node's address, not 127.0.0.1
        while not (_listening(self.client_port) and _listening(agent_port, ip)):
            if time.monotonic() > deadline:
                raise RuntimeError("the Ray client server of the head did not start")
            time.sleep(0.2)
        return node

    def add_node(self, num_cpus: int = 1, timeout: float = 120.0) -> RayNode:
        if not self.port:
            raise RuntimeError("start_head() first")
        args = [f"--address={self.address}", f"--dashboard-agent-listen-port={free_port()}",
                f"--runtime-env-agent-port={free_port()}"]
        return self._start(f"node{len(self.nodes)}", args, num_cpus, False, timeout)

    def kill(self, node: RayNode, sig: int = signal.SIGKILL, grace: float = 5.0) -> None:
        """End every process of ``node`` at once (by default as a machine that loses power
        would): the processes of its session, by their ids. Whatever is left of it after
        ``grace`` seconds is killed."""
        _signal(node.pids(), sig)
        try:
            node.process.wait(timeout=grace)
        except subprocess.TimeoutExpired:
            pass
        deadline = time.monotonic() + grace
        while node.pids() and time.monotonic() < deadline:
            time.sleep(0.1)
        _signal(node.pids(), signal.SIGKILL)
        if node.process.poll() is None:
            node.process.wait(timeout=30)

    def stop(self) -> None:
        """Stop every node (workers first, the head last), by its process group id."""
        for node in reversed(self.nodes):
            self.kill(node, signal.SIGTERM)
        self.nodes.clear()
        logs = self.temp_dir / "session_latest" / "logs"
        if logs.is_dir():  # kept beside the nodes' own output, for a failed test to be read
            shutil.copytree(logs, self.root / "ray-logs", dirs_exist_ok=True, ignore_dangling_symlinks=True,
                            ignore=shutil.ignore_patterns("*.sock", "events"))
        shutil.rmtree(self.temp_dir, ignore_errors=True)


def _signal(pids: list[int], sig: int) -> None:
    for pid in pids:
        try:
            os.kill(pid, sig)
        except (ProcessLookupError, PermissionError):
            pass
