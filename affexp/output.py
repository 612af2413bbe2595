"""What a job prints for its user: tables and the summary, on stdout and in the job's log.

Through the ``affexp.out`` logger, which affexp's Hydra job logging
(``conf/hydra/job_logging/affexp.yaml``) sends to stdout and ``<output dir>/affexp.log``.
Where that logging is not set up (a library call, another ``hydra/job_logging``) the text
is printed as it is.
"""

from __future__ import annotations

import logging

OUT = logging.getLogger("affexp.out")


def emit(text: str) -> None:
    """Show ``text`` (one block, written at once so parallel jobs' outputs do not interleave)."""
    if OUT.handlers:
        OUT.info(text)
    else:
        print(text, flush=True)
