"""The one way affexp prints a table: plain text through ``tabulate``.

Plain text (no box drawing, no terminal-width wrapping) so tables read the same in a
terminal, in a job's log file and in a CI log.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

from tabulate import tabulate


def format_table(header: Sequence[str], rows: Iterable[Sequence[Any]], title: str | None = None) -> str:
    """``header`` over a dashed rule over ``rows``, columns left-aligned, cells as given."""
    text = tabulate([[str(c) for c in r] for r in rows], headers=list(header), tablefmt="simple",
                    disable_numparse=True, stralign="left")
    return f"{title}\n{text}" if title else text
