"""Chaos: a collect + learn job killed at random points, again and again, resumes to the
dataset and model hashes of an uninterrupted run.

Through the real command. The kill points come from one seeded generator: a signal
(``kill -9`` of the job alone, SIGTERM, or Ctrl-C to the whole process group) and a moment -
after a random number of collection blocks are on disk, or a random time into the learn
stage (a fraction of what learning took uninterrupted, measured here, so the points fall
inside the stage at any machine load). Every killed job's MLflow run ends KILLED (the next
job ends a ``kill -9``-ed one), the last run is FINISHED, and no worker outlives its job.
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import threading
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from test_collect import _cli, _group_alive, _runs

SEED = 16
KILLS_IN_COLLECT = 6
KILLS_IN_LEARN = 4
SETTINGS = 12
CHAOS = ["debug=kinematic", "stages=[collect,learn]", "recording.enabled=false", f"collect.settings={SETTINGS}",
         "collect.chunk_size=1", "collect.workers=2", "simulator.scanner.rows=30", "simulator.scanner.cols=30"]
SIGNALS = [signal.SIGKILL, signal.SIGTERM, signal.SIGINT]


class Job:
    """The command, with its stderr read as it comes (to see the learn stage start)."""

    def __init__(self, cwd: Path) -> None:
        self.proc = _cli(CHAOS, cwd)
        self.learning = threading.Event()
        self.err: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self.proc.stderr:
            self.err.append(line)
            if line.startswith("learn: fitting"):
                self.learning.set()

    def wait_for(self, ready: Callable[[], bool], timeout: float = 300) -> bool:
        """Poll ``ready()`` until it holds (True) or the job ends by itself (False)."""
        deadline = time.monotonic() + timeout
        while self.proc.poll() is None:
            if ready():
                return True
            assert time.monotonic() < deadline, "the job made no progress"
            time.sleep(0.005)
        return False

    def finish(self, timeout: float = 600) -> tuple[int, str, str]:
        out = self.proc.stdout.read()
        self.proc.wait(timeout=timeout)
        self._reader.join(timeout=10)
        return self.proc.returncode, out, "".join(self.err)

    def interrupt(self, sig: int) -> None:
        if sig == signal.SIGINT:
            os.killpg(self.proc.pid, sig)  # a terminal's Ctrl-C reaches the whole foreground group
        else:
            self.proc.send_signal(sig)  # the job alone: its workers must follow it by themselves
        self.finish(timeout=120)
        deadline = time.monotonic() + 15
        while _group_alive(self.proc.pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not _group_alive(self.proc.pid), f"workers outlived their job after {signal.Signals(sig).name}"


def _hashes(stdout: str) -> tuple[str, str]:
    found = {ln.split()[0]: ln.split()[1] for ln in stdout.splitlines() if ln.startswith(("dataset ", "model "))}
    return found["dataset"], found["model"]


def _blocks(cwd: Path) -> int:
    return len(list((cwd / "cache" / "collect").glob("*/blocks/*.json")))


@pytest.mark.slow
def test_a_job_killed_at_random_points_resumes_to_the_same_hashes(tmp_path_factory: pytest.TempPathFactory) -> None:
    ref = Job(tmp_path_factory.mktemp("uninterrupted"))
    assert ref.wait_for(ref.learning.is_set)
    learn_started = time.monotonic()
    code, out, err = ref.finish()
    learn_seconds = time.monotonic() - learn_started
    assert code == 0, err[-3000:]
    reference = _hashes(out)

    rng = random.Random(SEED)
    points = [("collect", k) for k in sorted(rng.sample(range(1, SETTINGS), KILLS_IN_COLLECT))]
    points += [("learn", rng.uniform(0.02, 0.9) * learn_seconds) for _ in range(KILLS_IN_LEARN)]
    cwd = tmp_path_factory.mktemp("chaos")
    landed = []
    for stage, at in points:
        sig = rng.choice(SIGNALS)
        job = Job(cwd)
        if stage == "collect":
            reached = job.wait_for(lambda k=at: _blocks(cwd) >= k)
        else:  # ``at`` seconds into the learn stage
            reached = job.wait_for(job.learning.is_set)
            begun = time.monotonic()
            reached = reached and job.wait_for(lambda: time.monotonic() - begun >= at)
        assert reached, f"the job ended by itself before the kill at {stage} {at:.2f} (status {job.proc.returncode})"
        job.interrupt(sig)
        landed.append((stage, round(at, 2), signal.Signals(sig).name, _blocks(cwd)))

    code, out, err = Job(cwd).finish()
    assert code == 0, err[-3000:]
    assert _hashes(out) == reference, landed
    statuses = [r.info.status for r in _runs(cwd)]
    assert statuses == ["KILLED"] * len(points) + ["FINISHED"], (statuses, landed)
