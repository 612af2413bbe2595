#!/usr/bin/env sh
# affexp's two commands (see README):
#   ./run.sh [hydra overrides...]   run the main job end to end (collect -> learn -> plan -> execute)
#   ./run.sh test [pytest args...]  run the test suite
# On first use (and whenever a pyproject.toml changes) it creates .venv and installs affexp,
# the DART plugin and the test tools into it.
set -eu
cd "$(dirname "$0")"
PY="${PYTHON:-python3}"
VENV=.venv
STAMP="$VENV/.affexp-installed"
want=$(cat pyproject.toml plugins/*/pyproject.toml | cksum | cut -d' ' -f1)
if [ ! -x "$VENV/bin/python" ]; then
    echo "run.sh: creating $VENV with $($PY --version)" >&2
    "$PY" -m venv "$VENV"
fi
if [ ! -f "$STAMP" ] || [ "$(cat "$STAMP")" != "$want" ]; then
    echo "run.sh: installing affexp, the DART plugin and test tools into $VENV (first use takes a few minutes)" >&2
    "$VENV/bin/python" -m pip install -q --upgrade pip >/dev/null
    # Editable installs (package-dir "." in the pyproject files makes them plain .pth entries,
    # so Hydra's scan of the hydra_plugins namespace finds affexp's search-path plugin).
    # (Not --no-compile, though it halves the install: where PYTHONDONTWRITEBYTECODE is set,
    # as on the CI machine, every process would then compile its ~4 000 modules anew.)
    "$VENV/bin/python" -m pip install -q -e ".[test,joblib,ray,tune]"
    "$VENV/bin/python" -m pip install -q -e plugins/affexp-dart
    echo "$want" > "$STAMP"
fi
if [ "${1:-}" = "test" ]; then
    shift
    # One worker per core; a test file stays on one worker, so its module fixtures (a
    # learned model, a Ray cluster) are built once. "./run.sh test -n 0" runs in one process.
    exec "$VENV/bin/python" -m pytest -n "${AFFEXP_TEST_WORKERS:-auto}" --dist loadfile --no-loadscope-reorder "$@"
fi
exec "$VENV/bin/affexp" "$@"
