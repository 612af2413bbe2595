"""Reading files a user hands to affexp (scenario files, goal files) without trusting them.

:func:`read_data_file` parses a YAML or JSON file into plain data, refusing - each with a
one-line :class:`~affexp.errors.ConfigError` naming the file - what could take the host
down or smuggle in more than the file shows:

* a file larger than ``max_bytes`` (read no further than that);
* bytes that are not UTF-8 text (a binary file, an image, a model);
* YAML aliases (``*name``, also in merge keys ``<<: *name``): a 500-byte file of nested
  aliases ("billion laughs") expands to gigabytes, and an alias makes one value stand for
  another; a scenario file writes every value out;
* nesting deeper than Python's recursion allows, and YAML tags beyond plain data
  (``yaml.SafeLoader`` constructs only mappings, lists, strings, numbers, booleans, null).

Field types are the business of each format's reader (:mod:`affexp.execution.scenarios`).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from affexp.errors import ConfigError

#: The largest scenario or goal file read: 8 MiB holds some 30 000 scenarios (a YAML
#: scenario with one object is about 250 bytes), far more than a job plans in a day.
MAX_BYTES = 8 * 2**20


def _yaml_loader() -> Any:
    import yaml

    return getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml when available: fast


def read_data_file(path: str | Path, what: str, max_bytes: int = MAX_BYTES) -> Any:
    """The parsed content of the ``.json`` (else YAML) file ``path``; ``what`` names the
    kind of file in the messages (``"scenario file"``)."""
    path = Path(path)
    try:
        with open(path, "rb") as f:
            raw = f.read(max_bytes + 1)
    except OSError as exc:
        raise ConfigError(f"{what} {path} cannot be read ({exc.strerror or exc})") from None
    if len(raw) > max_bytes:
        raise ConfigError(f"{what} {path} is larger than {max_bytes // 2**20} MiB; split it into smaller files")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{what} {path} is not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start}); "
                          f"give a YAML or JSON file") from None
    if "\x00" in text:
        raise ConfigError(f"{what} {path} is not text (it holds NUL bytes); give a YAML or JSON file")
    kind = "JSON" if path.suffix == ".json" else "YAML"
    try:
        return json.loads(text) if kind == "JSON" else _load_yaml(text, path, what)
    except RecursionError:
        raise ConfigError(f"{what} {path} is nested too deeply to read") from None
    except ValueError as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ConfigError(f"{what} {path} is not valid {kind}: {first}") from None


def _load_yaml(text: str, path: Path, what: str) -> Any:
    import yaml

    loader = _yaml_loader()
    try:
        for event in yaml.parse(text, Loader=loader):  # libyaml's events: cheap, nothing expanded yet
            if isinstance(event, yaml.AliasEvent):
                line = event.start_mark.line + 1 if event.start_mark is not None else "?"
                raise ConfigError(f"{what} {path}: line {line} uses the YAML alias *{event.anchor}; aliases are "
                                  f"not allowed in a {what}: write the value out")
        return yaml.load(text, Loader=loader)  # noqa: S506 - a safe loader: plain data only
    except yaml.YAMLError as exc:
        lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
        detail = " ".join(lines[:2]) if lines else type(exc).__name__
        raise ConfigError(f"{what} {path} is not valid YAML: {detail}") from None
