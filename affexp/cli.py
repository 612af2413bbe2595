"""The ``affexp`` command (also ``python -m affexp``).

``affexp [overrides]`` is the Hydra app itself: every Hydra flag and feature works as Hydra
documents it (``-m`` sweeps with ``glob()``, ``range()``, ``interval()``, ``choice()``,
external sweepers, ``-cd``/``--config-dir``, ``hydra.searchpath``, ``--info``, ``--cfg``).
``affexp plugins`` lists every registered component.

Hydra composes the config before any job runs; when that fails, its exception (a
structured ``MissingConfigException``, a parse error, an override of a missing key) is
reported here on one line instead of Hydra's multi-line message::

    affexp: error: unknown clusterer 'kmeens'; available: agglomerative, gaussian_mixture, kmeans, ...

Mistakes in values (``seed=-1``) are caught by the job before it starts its MLflow run.
"""

from __future__ import annotations

import gc
import os
import signal
import sys
from collections.abc import Sequence
from typing import Any

from affexp import registry
from affexp.errors import AffexpError, Interrupted


def main(argv: Sequence[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    # A job imports ~4 000 modules whose millions of objects live to its end, and Python's
    # default thresholds (700, 10, 10) walk them in nine full collections a small job:
    # 1.9 s of a 17 s `debug=kinematic` job. mypy's thresholds leave 0.4 s for 14 MB more
    # peak memory (tests/benchmarks/bench_job_overhead.py); big arrays are freed by
    # reference counting either way.
    gc.set_threshold(200_000, 30, 30)
    if args and args[0] == "plugins":
        from affexp.plugins_table import print_plugins

        return print_plugins()
    previous = _raise_on_sigterm()
    try:
        return _run_hydra(args)
    except (KeyboardInterrupt, Interrupted) as exc:
        signum = exc.signum if isinstance(exc, Interrupted) else signal.SIGINT
        print(f"affexp: error: stopped by {signal.Signals(signum).name}; the job's MLflow run is KILLED, finished "
              f"stage outputs and blocks are kept: the same command resumes", file=sys.stderr)
        return 128 + int(signum)
    except MemoryError:
        from affexp.errors import OUT_OF_MEMORY

        print(f"affexp: error: {OUT_OF_MEMORY}", file=sys.stderr)
        return 2
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
        # The job is over; what is left is the interpreter's exit, whose module teardown runs
        # full garbage collections over the millions of objects of ~4 000 imported modules
        # (MLflow, scikit-learn, Hydra): 1.5-2.5 s a job, measured. Frozen objects are left to
        # the OS instead. Files and runs are closed by then, and atexit handlers still run.
        gc.freeze()


def _run_hydra(args: list[str]) -> int:
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    from affexp.app import hydra_entry

    sys.argv = [sys.argv[0] if sys.argv and sys.argv[0] else "affexp", *args]
    # Hydra's own switch for raising its errors instead of printing them (several lines
    # and a hint about this very variable); we print them on one line below.
    before = os.environ.get("HYDRA_FULL_ERROR")
    os.environ["HYDRA_FULL_ERROR"] = "1"
    try:
        hydra_entry()
    except AffexpError as exc:
        print(f"affexp: error: {exc}", file=sys.stderr)
        return 2
    except (HydraException, OmegaConfBaseException) as exc:
        print(f"affexp: error: {explain_hydra_error(exc)}", file=sys.stderr)
        return 2
    finally:
        if before is None:
            os.environ.pop("HYDRA_FULL_ERROR", None)
        else:
            os.environ["HYDRA_FULL_ERROR"] = before
    return 0


def _raise_on_sigterm() -> Any:
    """SIGTERM (``kill``, a scheduler's time limit) unwinds the job like Ctrl-C does, so it
    ends its MLflow run; returns the previous handler (None outside the main thread)."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        return None

    def handler(signum: int, frame: Any) -> None:
        signal.signal(signal.SIGTERM, signal.SIG_IGN)  # one is enough: the job is unwinding
        raise Interrupted(signum)

    return signal.signal(signal.SIGTERM, handler)


def explain_hydra_error(exc: BaseException) -> str:
    """One line for a Hydra or OmegaConf error, from the exception's fields."""
    from hydra.errors import MissingConfigException, OverrideParseException

    if isinstance(exc, MissingConfigException) and exc.missing_cfg_file and exc.options is not None:
        group, _, option = exc.missing_cfg_file.rpartition("/")
        if ".." in exc.missing_cfg_file.split("/"):
            top = exc.missing_cfg_file.split("/")[0]
            return (f"{top}={exc.missing_cfg_file[len(top) + 1:]!r} is a path; {top} takes a config name, one of "
                    f"{', '.join(exc.options) or '(none)'}")
        if group:
            registered = registry.missing_config_message(group, option)
            if registered:
                return registered
            hint = registry.install_hint(group, option)
            options = ", ".join(exc.options) or "(none)"
            return f"unknown {group} {option!r}; available: {options}" + (f"; {hint}" if hint else "")
    if isinstance(exc, OverrideParseException):
        return f"cannot parse override {exc.override!r}: {_first_line(exc.message)}"
    key = getattr(exc.__cause__, "full_key", None) or getattr(exc, "full_key", None)
    if key and type(exc.__cause__ or exc).__name__ in ("ConfigAttributeError", "ConfigKeyError"):
        return f"unknown config key {key!r}; check the spelling (or add a new key with +{key}=...)"
    text = _first_line(str(exc))
    if "does not support sweep type" in text:  # Hydra's basic sweeper and interval()
        text += ("; interval() needs a sweeper that samples, e.g. hydra/sweeper=optuna "
                 "(pip install 'affexp[tune]')")
    cause = exc.__cause__
    if cause is not None and str(cause).strip() and _first_line(str(cause)) not in text:
        text += f" ({_first_line(str(cause))})"
    return text


def _first_line(text: str) -> str:
    lines = [ln.strip() for ln in str(text).splitlines() if ln.strip()]
    return lines[0] if lines else "error"


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
