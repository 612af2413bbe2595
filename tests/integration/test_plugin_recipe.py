"""The README's plugin recipe, followed word for word: its files, its build command, and then
its wheel installed (into a folder of its own, so the test environment stays clean) and used.
Without the recipe's package-data line the component is registered but has no option file:
``affexp plugins`` says so, and selecting it is its own one-line error."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent


def _recipe() -> tuple[dict[str, str], list[str]]:
    """The files (path -> text) and the shell lines of the README's "Writing a plugin" section."""
    text = (ROOT / "README.md").read_text()
    section = text[text.index("### Writing a plugin"):]
    section = section[:section.index("\n## ")]
    files = {m.group(1): m.group(2) for m in re.finditer(r"^`([\w./-]+)`\n\n```\w*\n(.*?)```", section, re.M | re.S)}
    commands = re.search(r"```sh\n(.*?)```", section, re.S).group(1)
    lines = [ln.split("#")[0].strip() for ln in commands.splitlines() if ln.split("#")[0].strip()]
    return files, lines


def _env(site: Path | None = None) -> dict[str, str]:
    env = {**os.environ, "PATH": f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}"}
    env.pop("MLFLOW_TRACKING_URI", None)
    if site is not None:
        env["PYTHONPATH"] = str(site)
    return env


def _build(tmp: Path, files: dict[str, str], build: str) -> Path:
    for rel, body in files.items():
        (tmp / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp / rel).write_text(body)
    out = subprocess.run(build, shell=True, cwd=tmp, capture_output=True, text=True, env=_env(), timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    return next((tmp / "dist").glob("affexp_halfsplit-*.whl"))


def _install(wheel: Path, site: Path) -> None:
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(site), str(wheel)],
                   check=True, capture_output=True, timeout=600)


def test_the_readme_recipe_builds_a_working_plugin(tmp_path):
    files, lines = _recipe()
    assert {"affexp-halfsplit/pyproject.toml", "affexp-halfsplit/affexp_halfsplit/__init__.py",
            "affexp-halfsplit/affexp_halfsplit/conf/clusterer/halfsplit.yaml"} <= set(files)
    build, install, plugins, job = lines
    assert build.startswith("pip wheel") and install.startswith("pip install dist/")
    wheel = _build(tmp_path, files, build)
    assert wheel.name == install.split("/")[-1]  # the README names the wheel it builds
    assert "affexp_halfsplit/conf/clusterer/halfsplit.yaml" in zipfile.ZipFile(wheel).namelist()

    site = tmp_path / "site"
    _install(wheel, site)
    out = subprocess.run(plugins, shell=True, cwd=tmp_path, capture_output=True, text=True, env=_env(site),
                         timeout=300)
    assert out.returncode == 0, out.stderr
    row = next(ln for ln in out.stdout.splitlines() if ln.split()[:2] == ["clusterer", "halfsplit"])
    assert row.split()[2:5] == ["affexp-halfsplit", "0.1.0", "ok"], row

    out = subprocess.run(job, shell=True, cwd=tmp_path, capture_output=True, text=True,
                         env={**_env(site), "AFFEXP_CACHE": str(tmp_path / "cache")}, timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    assert "clusterer=halfsplit" in out.stdout  # the learned-model table names the plugin's clusterer
    # The plugin did the clustering: at most its two classes per action (plus the default
    # method's "nothing happened" class), where k-means would have made up to a dozen.
    classes = [int(m.group(1)) for m in re.finditer(r"^(?:move-forward|turn-left|turn-right|lift|drop)\s+\d+\s+\S+ %"
                                                    r"\s+\S+ %\s+\S+\s+(\d+)\s", out.stdout, re.M)]
    assert len(classes) == 5 and max(classes) <= 3 and max(classes) >= 2, out.stdout


@pytest.fixture(scope="module")
def without_config(tmp_path_factory) -> Path:
    """The recipe minus its package-data line: the wheel registers the clusterer, ships no yaml."""
    tmp = tmp_path_factory.mktemp("noconf")
    files, lines = _recipe()
    key = "affexp-halfsplit/pyproject.toml"
    files[key] = "\n".join(ln for ln in files[key].splitlines() if "package-data" not in ln and "**/*.yaml" not in ln)
    wheel = _build(tmp, files, lines[0])
    assert not any(n.endswith(".yaml") for n in zipfile.ZipFile(wheel).namelist())
    _install(wheel, tmp / "site")
    return tmp / "site"


def test_a_registered_component_without_its_config_is_broken_in_the_listing(without_config):
    out = subprocess.run([str(BIN / "affexp"), "plugins"], capture_output=True, text=True, env=_env(without_config),
                         timeout=300)
    row = next(ln for ln in out.stdout.splitlines() if ln.split()[:2] == ["clusterer", "halfsplit"])
    assert "BROKEN" in row and "clusterer/halfsplit.yaml" in row, row


def test_selecting_it_says_the_config_is_missing_not_that_the_name_is_unknown(without_config, tmp_path):
    out = subprocess.run([str(BIN / "affexp"), "debug=kinematic", "clusterer=halfsplit"], cwd=tmp_path,
                         capture_output=True, text=True, env=_env(without_config), timeout=300)
    assert out.returncode == 2
    lines = [ln for ln in out.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, out.stderr
    assert lines[0].startswith("affexp: error: clusterer 'halfsplit' is registered (by affexp-halfsplit 0.1.0)")
    assert "clusterer/halfsplit.yaml" in lines[0] and "unknown" not in lines[0]
