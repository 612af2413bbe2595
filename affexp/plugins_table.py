"""``affexp plugins``: every registered component, who provides it and whether it works.

A component works when its entry point imports and a config package ships its option
file (``clusterer/<name>.yaml``): without the file ``clusterer=<name>`` cannot select it.
"""

from __future__ import annotations

from affexp import registry
from affexp.tables import format_table


def print_plugins() -> int:
    rows = []
    for info in registry.describe():
        problem = registry.check_component(info)
        rows.append((info.group, info.name, info.distribution, info.version,
                     "ok" if not problem else f"BROKEN ({problem})", info.value))
    print(format_table(("group", "name", "distribution", "version", "status", "entry point"), rows))
    return 0
