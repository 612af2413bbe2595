"""A non-editable install of affexp carries its configs, scenarios and Hydra plugin, and Hydra
finds the plugin config folders from it (editable installs can hide namespace packages)."""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_the_wheel_works_without_the_source_tree(tmp_path):
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", str(ROOT), "-w", str(tmp_path)],
                   check=True, capture_output=True, timeout=600)
    wheel = next(tmp_path.glob("affexp-*.whl"))
    names = set(zipfile.ZipFile(wheel).namelist())
    assert {"affexp/conf/config.yaml", "affexp/conf/goal/stack.yaml", "affexp/scenarios/sample_plans.yaml",
            "hydra_plugins/affexp_searchpath/affexp_searchpath.py",
            "hydra_plugins/affexp_ray_launcher/ray_cluster_launcher.py"} <= names
    assert "hydra_plugins/__init__.py" not in names  # a namespace package, or other Hydra plugins break

    site = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(site), str(wheel)],
                   check=True, capture_output=True, timeout=600)
    env = {**os.environ, "PYTHONPATH": str(site)}
    code = "import affexp, sys; print(affexp.__file__); sys.argv = ['affexp', '--info', 'searchpath']; " \
           "from affexp.cli import main; main()"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=tmp_path,
                         timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.splitlines()[0].startswith(str(site))  # the installed copy, not the checkout
    assert "pkg://affexp.conf" in out.stdout and "pkg://affexp_dart.conf" in out.stdout
