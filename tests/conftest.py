"""Test order for ``./run.sh test`` (pytest-xdist, one file per worker).

xdist hands the workers whole files in the order pytest collected them (run.sh turns off its
own reordering by test count, which put the one-test files such as ``test_chaos.py`` last).
The longest files go first, so the run does not end with one worker busy on a long file
while the other has nothing left: longest-first is the classic greedy schedule. The names
and times below are measured (seconds of work with two workers on the 2-core CI machine);
a file not listed keeps its place after them, so a stale list costs time, never a test.
"""

from __future__ import annotations

import pytest

#: File name -> measured seconds (``--junitxml`` of a full run), longest first.
LONGEST_FILES = {
    "test_bad_input.py": 452, "test_execute_dart.py": 380, "test_ray_cluster.py": 295, "test_cli_hydra.py": 294,
    "test_collect.py": 138, "test_bad_input_properties.py": 109, "test_mlflow_run.py": 99, "test_chaos.py": 92,
    "test_sweep.py": 65, "test_plugin_recipe.py": 62, "test_determinism.py": 55, "test_third_party_plugin.py": 53,
    "test_recording.py": 46, "test_execute.py": 39, "test_macros.py": 39, "test_app.py": 39, "test_copy_safety.py": 33,
}


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    rank = {name: i for i, name in enumerate(sorted(LONGEST_FILES, key=lambda n: -LONGEST_FILES[n]))}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))  # stable: a file's tests keep their order
