"""Adds installed affexp plugins' config folders to Hydra's search path.

Hydra discovers this module by scanning the ``hydra_plugins`` namespace package (which
therefore has no ``__init__.py``). A plugin contributes its folder through an
``affexp.hydra_conf`` entry point whose value is a package (``affexp_dart.conf``), so
``simulator=dart`` works the moment the plugin is installed. Other Hydra apps in the same
environment are left alone: the plugin only acts when affexp's own configs are primary.
"""

from __future__ import annotations

from importlib import metadata

from hydra.core.config_search_path import ConfigSearchPath
from hydra.plugins.search_path_plugin import SearchPathPlugin

PRIMARY = "pkg://affexp.conf"


class AffexpSearchPathPlugin(SearchPathPlugin):
    def manipulate_search_path(self, search_path: ConfigSearchPath) -> None:
        if not any(e.path == PRIMARY for e in search_path.get_path()):
            return
        for ep in sorted(metadata.entry_points(group="affexp.hydra_conf"), key=lambda e: e.name):
            path = f"pkg://{ep.value}"
            if path != PRIMARY:
                search_path.append(provider=f"affexp-plugin-{ep.name}", path=path)
