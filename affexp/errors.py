"""Errors a user can act on.

Every error affexp raises on purpose derives from :class:`AffexpError`; the command line
prints ``affexp: error: <message>`` on one line and exits with status 2 instead of a
traceback. Messages name the thing that is wrong and what to do about it.
"""

from __future__ import annotations


class AffexpError(Exception):
    """Base class of errors whose message alone tells the user what to fix."""


class ConfigError(AffexpError):
    """A configuration value is missing, of the wrong type or out of range."""


class UnknownComponentError(ConfigError):
    """A config selects a component name that no installed plugin provides."""


class DataError(AffexpError):
    """A stored dataset, model or results file is missing, truncated or altered."""


class PhysicsError(AffexpError):
    """The simulation became unstable (NaN, exploding velocity, object left the world)."""


class MissingExtraError(AffexpError):
    """An optional dependency is needed for the selected feature but not installed."""


#: What the command says when memory ran out all the same (every size in the config has a
#: budget; this is the last line of defence, still one line).
OUT_OF_MEMORY = ("out of memory; lower the sizes in the config (collect.chunk_size, collect.workers, "
                 "planner.max_memory_mb, the scanner's rays, the features' grid)")


class Interrupted(BaseException):
    """SIGTERM, raised in the main thread like SIGINT's ``KeyboardInterrupt`` (and, like it,
    not an ``Exception``): the job unwinds, ends its MLflow run as KILLED and the command
    says so in one line."""

    def __init__(self, signum: int):
        import signal

        super().__init__(signal.Signals(signum).name)
        self.signum = signum
