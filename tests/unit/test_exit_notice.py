"""The exit notice (affexp.exit_notice): one line if a process dies in the block, else silence."""

from __future__ import annotations

import os
import signal
import subprocess
import sys

import pytest

LINE = "affexp: error: the job ended in the block"
#: A process that enters the block, then ends as told: ``python -c JOB <how>``.
JOB = f"""
import os, sys, time
from affexp.exit_notice import exit_notice
with exit_notice({LINE!r}):
    print("in the block", flush=True)
    how = sys.argv[1]
    if how == "hard-exit":  # as Ray's core worker ends a driver: no Python runs after it
        os._exit(1)
    if how == "killed":
        os.kill(os.getpid(), 9)
    if how == "error":
        raise SystemExit("affexp: error: an ordinary error, reported by the job itself")
    if how == "ctrl-c":
        time.sleep(30)
print("left the block", flush=True)
"""


def _interactive_sigint() -> None:
    """In the child before exec: Ctrl-C as in a terminal. A test runner started in the
    background (``cmd &``, as CI does) has SIGINT ignored, and an ignored signal stays
    ignored across exec."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _job(how: str) -> subprocess.Popen[str]:
    # A process group of its own, as a command started from a shell's prompt.
    return subprocess.Popen([sys.executable, "-c", JOB, how], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True, preexec_fn=_interactive_sigint)


@pytest.mark.parametrize("how", ["hard-exit", "killed"])
def test_a_process_that_dies_in_the_block_ends_with_the_line(how: str) -> None:
    out, err = _job(how).communicate(timeout=30)  # returns once the watcher, too, has closed stderr
    assert out == "in the block\n"
    assert err == LINE + "\n"


@pytest.mark.parametrize("how", ["normal", "error", "ctrl-c"])
def test_a_process_that_leaves_the_block_says_nothing_more(how: str) -> None:
    job = _job(how)
    assert job.stdout is not None and job.stdout.readline() == "in the block\n"
    if how == "ctrl-c":  # as a terminal sends it: to the whole foreground process group
        os.killpg(job.pid, signal.SIGINT)
    job.wait(timeout=30)
    # read() through the same buffered pipe as readline(): communicate() reads the raw pipe
    # and would miss a second line that readline() had already buffered (a busy machine
    # runs both prints before the first is read); read() returns at EOF, once the watcher
    # too has closed its copy of the pipe
    out, err = job.stdout.read(), job.stderr.read()
    assert LINE not in err
    if how == "normal":
        assert (out, err, job.returncode) == ("left the block\n", "", 0)
    elif how == "error":
        assert err == "affexp: error: an ordinary error, reported by the job itself\n"
    else:
        assert err.rstrip().endswith("KeyboardInterrupt") and err.count("Traceback") == 1  # the job's, not the watcher's
