"""Progress of a stage: a bar on a terminal, plain log lines everywhere else.

On a TTY (stderr) a ``tqdm`` bar; otherwise - a CI log, a sweep job, ``affexp ... 2>log`` -
a log line on the ``affexp.progress`` logger every ``interval`` seconds at most (nothing for
work done sooner; every item with ``interval=0``), e.g.
``learn: 2/5 actions  turn-left: 1000 instances, 20 effect classes  (14 s)``. Either way the
stage's end is logged once, so the job's log file holds it.
"""

from __future__ import annotations

import logging
import sys
import time
from types import TracebackType
from typing import Any

log = logging.getLogger("affexp.progress")


def on_terminal() -> bool:
    return bool(getattr(sys.stderr, "isatty", lambda: False)())


class Progress:
    """Counts ``total`` items of ``unit``; use as a context manager."""

    def __init__(self, desc: str, total: int, unit: str = "", *, initial: int = 0, interval: float = 10.0,
                 bar: bool | None = None):
        self.desc, self.total, self.unit, self.interval = desc, int(total), unit, float(interval)
        self.n = int(initial)
        self.start = time.perf_counter()
        self._last_log = self.start  # quick work stays quiet: the first line comes after `interval`
        self._bar: Any = None
        if on_terminal() if bar is None else bar:
            from tqdm.auto import tqdm

            self._bar = tqdm(total=self.total, initial=self.n, unit=unit or "it", desc=desc, file=sys.stderr,
                             dynamic_ncols=True, smoothing=0.1, leave=False)

    def __enter__(self) -> "Progress":
        return self

    def update(self, n: int = 1, detail: str = "") -> None:
        """``n`` more items done; ``detail`` says which (shown on the bar, or logged)."""
        self.n += n
        if self._bar is not None:
            if detail:
                self._bar.set_postfix_str(detail, refresh=False)
            self._bar.update(n)
        else:
            self._log(detail)

    def note(self, detail: str) -> None:
        """What is happening inside the current item (an executed step of a scenario)."""
        if self._bar is not None:
            self._bar.set_postfix_str(detail)
        else:
            self._log(detail)

    def _log(self, detail: str) -> None:
        now = time.perf_counter()
        if now - self._last_log >= self.interval:
            self._last_log = now
            log.info("%s: %d/%d %s%s  (%.0f s)", self.desc, self.n, self.total, self.unit,
                     f"  {detail}" if detail else "", now - self.start)

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if self._bar is not None:
            self._bar.close()
        if exc_type is None:
            seconds = time.perf_counter() - self.start
            log.info("%s: done, %d %s in %.1f s", self.desc, self.n, self.unit, seconds)
