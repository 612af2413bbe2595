"""Convert a model file of affexp's first (pickle) format to the current one.

::

    python -m affexp.learning.legacy OLD.affexp [NEW.affexp]

The old format was a JSON header and a pickle; unpickling runs whatever code the file
names, so affexp no longer loads it (:mod:`affexp.learning.persistence`). This tool does
unpickle it, once, on request: **only convert files you or your own pipeline wrote**. It
checks the old header's size and SHA-256 first (which catches accidents, not attackers),
then writes the same model in the current format (default: ``OLD.v2.affexp`` beside it).
"""

from __future__ import annotations

import hashlib
import json
import pickle
import sys
from pathlib import Path
from typing import Any

from affexp.errors import AffexpError, DataError
from affexp.learning.persistence import LEGACY_MAGIC


def read_legacy(path: str | Path) -> dict[str, Any]:
    """The unpickled state of an old-format file. **Runs the file's pickle.**"""
    path = Path(path)
    blob = path.read_bytes()
    if not blob.startswith(LEGACY_MAGIC):
        raise DataError(f"{path} is not an old-format affexp model file")
    end = blob.find(b"\n", len(LEGACY_MAGIC))
    try:
        header = json.loads(blob[len(LEGACY_MAGIC):end])
        expected_hash, expected_size = str(header["sha256"]), int(header["size"])
    except (ValueError, TypeError, KeyError):
        raise DataError(f"{path} has a damaged header") from None
    payload = blob[end + 1:]
    if len(payload) != expected_size or hashlib.sha256(payload).hexdigest() != expected_hash:
        raise DataError(f"{path} is truncated or altered (size or content hash mismatch)")
    state = pickle.loads(payload)  # noqa: S301 - the documented, explicit purpose of this tool
    return {"header": header, "state": state}


def convert(old: str | Path, new: str | Path | None = None) -> Path:
    """Rewrite ``old`` (an affordance model or a macro set) in the current format."""
    from affexp.features.layout import FeatureLayout
    from affexp.learning.model import AffordanceModel
    from affexp.sequences.macros import MacroSet

    old = Path(old)
    new = Path(new) if new else old.with_suffix(".v2.affexp")
    loaded = read_legacy(old)
    state, header = loaded["state"], loaded["header"]
    layout = FeatureLayout.from_dict(state["layout"])
    if header.get("kind") == "macros":
        return MacroSet(layout, state["macros"]).save(new)
    model = AffordanceModel(layout, {m.action: m for m in state["models"]}, state["report"])
    return model.save(new)


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if not 1 <= len(args) <= 2 or args[0].startswith("-"):
        print(__doc__.strip().splitlines()[0] + "\nusage: python -m affexp.learning.legacy OLD.affexp [NEW.affexp]",
              file=sys.stderr)
        return 2
    try:
        out = convert(*args)
    except (AffexpError, OSError) as exc:
        print(f"affexp: error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
