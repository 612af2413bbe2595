"""The metric names the README's "Metrics" table names (used by the tests that check them)."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parents[2] / "README.md"
_STAGES = ("collect", "learn", "plan", "execute", "sequences", "sweep")


def readme_metrics(row: str | None = None) -> list[str]:
    """Metric names the README's "Metrics" table names (in its row ``row``, or all rows)."""
    text = README.read_text()
    table = text[text.index("### Metrics"):]
    table = table[: table.index("\n### ", 1)]
    names: list[str] = []
    for line in table.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) < 2 or (row is not None and cells[0] != row):
            continue
        names += [n for n in re.findall(r"`([^`]+)`", cells[1])
                  if re.fullmatch(rf"({'|'.join(_STAGES)})/[\w<>/\-.]+", n)]
    return names


def pattern(name: str) -> re.Pattern[str]:
    """``execute/<goal>/replans`` -> a regex in which each ``<...>`` is one path segment."""
    return re.compile("^" + re.sub(r"<[^>]+>", "[^/]+", re.escape(name)) + "$")


def missing_metrics(names: list[str], logged: set[str]) -> list[str]:
    return [n for n in names if not any(pattern(n).match(k) for k in logged)]
