"""``affexp plugins``: every registered component, who provides it and whether it imports."""

from __future__ import annotations

from affexp import registry


def print_plugins() -> int:
    rows = registry.describe()
    header = ("group", "name", "distribution", "version", "status", "entry point")
    table = [header]
    for info in rows:
        problem = registry.check_importable(info)
        table.append((info.group, info.name, info.distribution, info.version,
                      "ok" if not problem else f"BROKEN ({problem})", info.value))
    widths = [max(len(r[i]) for r in table) for i in range(len(header) - 1)]
    for r in table:
        print("  ".join(c.ljust(w) for c, w in zip(r, widths)) + "  " + r[-1])
    return 0
