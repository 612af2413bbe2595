"""Chaos: a collect + learn job killed at random points, again and again, resumes to the
dataset and model hashes of an uninterrupted run.

Through the real command. The kill points come from one seeded generator: a signal
(``kill -9`` of the job alone, SIGTERM, or Ctrl-C to the whole process group) and a moment -
after a random number of collection blocks more are on disk, or a moment in the learn stage (just
after a random one of its progress lines: fitting, each action, saving and logging the model -
points in the stage's work, not in wall time, so they fall inside it at any machine load). Every killed job's MLflow run ends KILLED (the next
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
KILLS_IN_COLLECT = 3
KILLS_IN_LEARN = 2
SETTINGS = 12
CHAOS = ["debug=kinematic", "stages=[collect,learn]", "recording.enabled=false", f"collect.settings={SETTINGS}",
         "collect.chunk_size=1", "collect.workers=2", "simulator.scanner.rows=30", "simulator.scanner.cols=30"]
SIGNALS = [signal.SIGKILL, signal.SIGTERM, signal.SIGINT]


class Job:
    """The command, with its stderr read as it comes (to see the learn stage start)."""

    def __init__(self, cwd: Path) -> None:
        self.proc = _cli(CHAOS, cwd)
        self.err: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self.proc.stderr:
            self.err.append(line)

    def learn_lines(self) -> int:
        """How many progress lines the learn stage has printed so far."""
        return sum(ln.startswith("learn: ") for ln in list(self.err))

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
    code, out, err = ref.finish()
    assert code == 0, err[-3000:]
    reference = _hashes(out)
    learn_lines = ref.learn_lines()
    assert learn_lines >= 3, err[-3000:]

    rng = random.Random(SEED)
    # ``d`` blocks more than the job found on disk (so the kill lands in this job's collection,
    # after its MLflow run began), or at the learn stage's first line if collecting ended first.
    points = [("collect", rng.randint(1, 3)) for _ in range(KILLS_IN_COLLECT)]
    # After learn line j (the last one says the model is being logged), up to 50 ms more.
    points += [("learn", (rng.randint(1, learn_lines), rng.uniform(0, 0.05))) for _ in range(KILLS_IN_LEARN)]
    cwd = tmp_path_factory.mktemp("chaos")
    landed = []
    for stage, at in points:
        sig = rng.choice(SIGNALS)
        job = Job(cwd)
        if stage == "collect":
            target = _blocks(cwd) + at
            reached = job.wait_for(lambda: _blocks(cwd) >= target or job.learn_lines() >= 1)
        else:  # just after learn progress line ``line``
            line, extra = at
            reached = job.wait_for(lambda: job.learn_lines() >= line)
            begun = time.monotonic()
            reached = reached and job.wait_for(lambda: time.monotonic() - begun >= extra)
        assert reached, f"the job ended by itself before the kill at {stage} {at} (status {job.proc.returncode})"
        job.interrupt(sig)
        landed.append((stage, at, signal.Signals(sig).name, _blocks(cwd)))

    code, out, err = Job(cwd).finish()
    assert code == 0, err[-3000:]
    assert _hashes(out) == reference, landed
    statuses = [r.info.status for r in _runs(cwd)]
    assert statuses == ["KILLED"] * len(points) + ["FINISHED"], (statuses, landed)
