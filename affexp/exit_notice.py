"""One line on stderr if this process dies inside a ``with`` block without unwinding.

Some ends run no Python at all: ``SIGKILL``, or a library's own hard exit - Ray's core worker
ends a driver that lost its head node with a C++ ``_exit(1)`` (its GCS silent for
``gcs_rpc_server_reconnect_timeout_s``, or the plasma store's socket closed), so no
``finally``, ``atexit`` or signal handler of ours runs and the user is left with Ray's own log
lines. Only another process can still speak then.

:func:`exit_notice` starts a tiny watcher child for the block (the standard library alone,
without ``site``: a few milliseconds) that holds the read end of a pipe from this process.
Leaving the block by any Python path - a return or an exception, which the caller reports
itself - writes ``done`` and the watcher exits silently; a process that dies in the block
closes the pipe without it, and the watcher prints the line to the stderr they share and
exits. Either way nothing is left behind. The watcher has a session of its own, so that a
terminal's Ctrl-C (sent to the whole foreground process group) reaches only this process, which
unwinds and says ``done``; and a kill of the group leaves the watcher to say what happened.
"""

from __future__ import annotations

import contextlib
import logging
import subprocess
import sys
from collections.abc import Iterator

log = logging.getLogger(__name__)

#: What the watcher runs (``python -I -S -c``): wait for the pipe to close, speak unless told ``done``.
WATCHER = """\
import sys
if sys.stdin.buffer.read() != b"done":
    try:
        sys.stderr.write(sys.argv[1] + "\\n")
        sys.stderr.flush()
    except OSError:
        pass
"""
DONE = b"done"


@contextlib.contextmanager
def exit_notice(line: str) -> Iterator[None]:
    """Print ``line`` on stderr if this process ends, other than by unwinding, in the block."""
    try:
        watcher = subprocess.Popen([sys.executable, "-I", "-S", "-c", WATCHER, line], stdin=subprocess.PIPE,
                                   stdout=subprocess.DEVNULL, start_new_session=True)
    except OSError as exc:  # no process to spare: the block runs without its notice
        log.debug("no exit notice (%s): %s", exc, line)
        yield
        return
    try:
        yield
    finally:
        _dismiss(watcher)


def _dismiss(watcher: subprocess.Popen[bytes]) -> None:
    assert watcher.stdin is not None
    try:
        watcher.stdin.write(DONE)
        watcher.stdin.close()
    except OSError:  # the watcher is gone already (someone killed it)
        pass
    try:
        watcher.wait(timeout=5)
    except subprocess.TimeoutExpired:
        watcher.kill()
        watcher.wait()
