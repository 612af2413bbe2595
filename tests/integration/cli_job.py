"""Running the real ``affexp`` command in tests: its output, exit code and peak memory."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

AFFEXP = Path(sys.executable).with_name("affexp")


#: The most memory a job stopped by a bad input may take (peak RSS of the process and the
#: workers it waited for): a `debug=kinematic` job that learns a model peaks near 600 MB.
MEMORY_LIMIT_MB = 1000


#: Runs a command as its own child and writes the child's peak RSS (kB, ``os.wait4``: the
#: child and the workers it waited for) to the file named first. Measured from this small
#: process, not from pytest's: Linux carries the parent's peak RSS into a child across fork
#: and exec, so a job started by a pytest worker of 1.2 GB "peaks" at 1.2 GB whatever it did.
#: The job gets SIGKILL when this process dies (PR_SET_PDEATHSIG), so a timeout kills both.
_MEASURE = """
import ctypes, os, signal, sys
peak_file, argv = sys.argv[1], sys.argv[2:]
pid = os.fork()
if pid == 0:
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)
        os.execv(argv[0], argv)
    finally:
        os._exit(127)
_, status, usage = os.wait4(pid, 0)
with open(peak_file, "w") as f:
    f.write(str(usage.ru_maxrss))
if os.WIFSIGNALED(status):
    signal.signal(os.WTERMSIG(status), signal.SIG_DFL)
    os.kill(os.getpid(), os.WTERMSIG(status))
sys.exit(os.waitstatus_to_exitcode(status))
"""


def run_affexp(args: list[str], cwd: Path, timeout: float = 600, env: dict[str, str] | None = None
               ) -> subprocess.CompletedProcess:
    """Run the CLI; the result also carries ``peak_mb``, the peak RSS of the job and the
    workers it waited for (see ``_MEASURE``)."""
    env = {**os.environ, "AFFEXP_CACHE": str(cwd / "cache"), **(env or {})}
    env.pop("MLFLOW_TRACKING_URI", None)
    cmd = [str(AFFEXP), *args]
    with tempfile.TemporaryDirectory() as tmp, tempfile.TemporaryFile("w+") as out, \
            tempfile.TemporaryFile("w+") as err:
        peak_file = Path(tmp) / "peak_kb"
        proc = subprocess.Popen([sys.executable, "-c", _MEASURE, str(peak_file), *cmd], cwd=cwd, stdout=out,
                                stderr=err, text=True, env=env)
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
            raise subprocess.TimeoutExpired(cmd, timeout) from None
        out.seek(0)
        err.seek(0)
        done = subprocess.CompletedProcess(cmd, proc.returncode, out.read(), err.read())
        done.peak_mb = int(peak_file.read_text()) / 1024  # type: ignore[attr-defined]
    return done


#: Progress lines a stage may print before it meets the problem (affexp/progress.py).
PROGRESS = ("collect:", "learn:", "plan:", "execute:", "benchmark:", "sequences:")


def one_line_error(out: subprocess.CompletedProcess, *needles: str) -> str:
    """One ``affexp: error:`` line, last on stderr; before it at most the stages' progress lines."""
    assert out.returncode != 0, out.stdout[-2000:]
    lines = [ln for ln in out.stderr.splitlines() if ln.strip()]
    assert lines and "Traceback" not in out.stderr, out.stderr[-3000:]
    assert lines[-1].startswith("affexp: error: "), out.stderr[-3000:]
    assert all(ln.startswith(PROGRESS) for ln in lines[:-1]), out.stderr[-3000:]
    for needle in needles:
        assert needle in lines[-1], lines[-1]
    return lines[-1]
