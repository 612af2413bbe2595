"""``python -m affexp [overrides]``: the same as the ``affexp`` command."""

from affexp.cli import main

raise SystemExit(main())
