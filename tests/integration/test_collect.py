"""The collect stage end to end, on the kinematic simulator with a small scanner."""

from __future__ import annotations

import logging
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from affexp import registry
from affexp.data import Dataset, effect_of
from affexp.data.records import as_features
from affexp.errors import DataError, MissingExtraError
from affexp.recording import Recorder
from affexp.stages.cache import stage_lock
from affexp.stages.collect import collect, collect_settings_hash_parts, reextract_features
from affexp.tracking import Tracker

CONF = Path(__file__).parents[2] / "conf"


def load(path: Path) -> dict[str, Any]:
    node = yaml.safe_load(path.read_text())
    node.pop("defaults", None)
    return node


def collect_cfg(**changes: Any) -> dict[str, Any]:
    cfg = load(CONF / "collect" / "default.yaml")
    cfg["sampler"] = load(CONF / "collect" / "sampler" / "single_object.yaml")
    cfg.update(load(CONF / "collect" / "debug.yaml"))
    cfg.update(changes)
    return cfg


def simulator_cfg() -> dict[str, Any]:
    cfg = load(CONF / "simulator" / "kinematic.yaml")
    cfg["scanner"].update(rows=24, cols=24)
    return cfg


def features_cfg(cells: int = 4) -> dict[str, Any]:
    cfg = load(CONF / "features" / "range_grid.yaml")
    cfg["grid"] = [cells, cells]
    return cfg


def run(out: Path, settings: dict[str, Any] | None = None, features: dict[str, Any] | None = None,
        **kwargs: Any) -> Dataset:
    kwargs.setdefault("tracker", Tracker.disabled())
    kwargs.setdefault("recorder", Recorder.disabled())
    return collect(settings or collect_cfg(), simulator_cfg(), features or features_cfg(), 0, out,
                   progress=False, **kwargs)


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> Dataset:
    """An uninterrupted single-worker collection of 8 settings."""
    return run(tmp_path_factory.mktemp("ref") / "d", collect_cfg(settings=8, chunk_size=3))


def test_manifest_counts_match_the_data(reference: Dataset) -> None:
    ds, m = reference, reference.manifest
    assert m["n_settings"] == len(ds.scenes) == 8
    assert m["n_instances"] == len(ds) == ds.entities.shape[0] == ds.effects.shape[0]
    for action in registry.load("simulator", "kinematic").actions:
        assert m["counts"][action] + m["dropped"].get(action, 0) == 8
        assert len(ds.indices(action)) == m["counts"][action] == int((ds.actions == action).sum())
    assert set(ds.setting.tolist()) == set(range(8))
    assert ds.entities.shape[1] == ds.layout.n_features == m["n_features"]
    assert m["seed"] == 0 and m["config"]["settings"] == 8
    ds.verify()


def test_effect_is_after_minus_before_exactly(reference: Dataset) -> None:
    extractor = registry.build("features", features_cfg()).fit([reference.raw(0)[0]])
    for i in range(len(reference)):
        before, after = reference.raw(i)
        f_before, f_after = as_features(extractor.transform([before, after]))
        assert np.array_equal(reference.entities[i], f_before)
        assert np.array_equal(reference.effects[i], effect_of(f_before, f_after))
        assert np.array_equal(reference.effects[i], f_after - f_before)
    # one entity per setting: every action starts from the same perception
    for s in range(len(reference.scenes)):
        rows = reference.entities[reference.setting == s]
        assert np.all(rows == rows[0])


def test_instances_carry_raw_data_and_ground_truth(reference: Dataset) -> None:
    before, after = reference.raw(int(reference.indices("move-forward")[0]))
    assert before.ranges.shape == after.ranges.shape == (24, 24) and before.ranges.dtype == np.float32
    assert after.translation > 0 or reference.outcomes[0]["touched"]
    lifts = [reference.outcomes[i] for i in reference.indices("lift")]
    assert all({"robot", "objects", "held", "unstable"} <= set(o) for o in lifts)
    assert not any(o["unstable"] for o in reference.outcomes)


def test_one_and_two_workers_give_the_same_dataset(reference: Dataset, tmp_path: Path) -> None:
    two = run(tmp_path / "two", collect_cfg(settings=8, chunk_size=2, workers=2))
    assert two.hash == reference.hash
    assert np.array_equal(two.effects, reference.effects)


def test_ray_backend_gives_the_same_dataset(reference: Dataset, tmp_path: Path) -> None:
    pytest.importorskip("ray")
    ds = run(tmp_path / "ray", collect_cfg(settings=8, chunk_size=3, workers=2, backend="ray"))
    assert ds.hash == reference.hash


def test_ray_backend_without_ray_says_what_to_install(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # makes `import ray` fail
    with pytest.raises(MissingExtraError, match=r"pip install 'affexp\[ray\]'"):
        run(tmp_path / "d", collect_cfg(backend="ray", workers=2))


def files(root: Path) -> dict[Path, int]:
    return {p: p.stat().st_mtime_ns for p in root.rglob("*") if p.is_file() and not p.name.startswith(".")}


def test_a_complete_dataset_is_loaded_not_recollected(reference: Dataset) -> None:
    before = files(reference.root)
    with stage_lock(reference.root):  # as the pipeline calls it
        again = run(reference.root, collect_cfg(settings=8, chunk_size=3))
    assert again.hash == reference.hash
    assert files(reference.root) == before


def test_a_truncated_chunk_is_reported_and_recollected(reference: Dataset, tmp_path: Path,
                                                       caplog: pytest.LogCaptureFixture) -> None:
    first = run(tmp_path / "d", collect_cfg(settings=8, chunk_size=3))
    victim = first.root / "store.zarr" / "after_ranges" / "c" / "0" / "1" / "0" / "0"  # block 1: settings 3-5
    victim.write_bytes(victim.read_bytes()[:1000])
    (first.root / "COMPLETE").unlink()
    with pytest.raises(DataError, match="after_ranges/c/0/1/0/0 is truncated"):
        Dataset.load(first.root)
    with caplog.at_level(logging.WARNING, logger="affexp.stages.collect"):
        again = run(first.root, collect_cfg(settings=8, chunk_size=3))
    assert "block-0000003" in caplog.text and "truncated" in caplog.text
    assert again.hash == reference.hash
    again.verify()


def test_a_different_chunk_size_resumes_into_the_same_dataset(reference: Dataset, tmp_path: Path) -> None:
    part = run(tmp_path / "d", collect_cfg(settings=8, chunk_size=4))
    (part.root / "COMPLETE").unlink()
    (part.root / "blocks" / "block-0000004.json").unlink()  # as if killed before the second block was done
    kept = files(part.root / "blocks")
    resumed = run(part.root, collect_cfg(settings=8, chunk_size=3))
    assert resumed.hash == reference.hash and resumed.manifest["store"]["block_settings"] == 4
    assert files(part.root / "blocks").items() >= kept.items()  # the finished block was not redone


_CHILD = textwrap.dedent("""
    import sys, yaml
    from pathlib import Path
    from affexp.stages.collect import collect
    from affexp.tracking import Tracker
    from affexp.recording import Recorder
    args = yaml.safe_load(sys.argv[1])
    collect(args["collect"], args["simulator"], args["features"], 0, Path(args["out"]),
            tracker=Tracker.disabled(), recorder=Recorder.disabled(), progress=False)
""")


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGINT], ids=["kill-9", "ctrl-c"])
def test_resume_after_an_interruption_gives_the_same_hash(reference: Dataset, tmp_path: Path, sig: int) -> None:
    out = tmp_path / "d"
    settings = collect_cfg(settings=8, chunk_size=1)
    args = yaml.safe_dump({"collect": settings, "simulator": simulator_cfg(), "features": features_cfg(),
                           "out": str(out)})
    child = subprocess.Popen([sys.executable, "-c", _CHILD, args], env={**os.environ, "PYTHONHASHSEED": "0"},
                             preexec_fn=interactive_sigint)
    block_dir = out / "blocks"
    # interrupt as soon as some (not all) blocks are on disk
    while child.poll() is None and len(list(block_dir.glob("*.json")) if block_dir.exists() else []) < 2:
        time.sleep(0.005)
    assert child.poll() is None, f"the child exited by itself (status {child.returncode}) before the interruption"
    child.send_signal(sig)
    child.wait()
    assert 0 < len(list(block_dir.glob("*.json"))) < 8
    resumed = run(out, settings)
    assert resumed.hash == reference.hash
    resumed.verify()


def test_reextracting_features_equals_collecting_with_them(reference: Dataset, tmp_path: Path) -> None:
    other = features_cfg(cells=2)
    parts = collect_settings_hash_parts(collect_cfg(settings=8), simulator_cfg(), other, 0)
    assert parts != collect_settings_hash_parts(collect_cfg(settings=8), simulator_cfg(), features_cfg(), 0)
    re = reextract_features(reference, other, tmp_path / "re", progress=False)
    fresh = run(tmp_path / "fresh", collect_cfg(settings=8, chunk_size=3), features=other)
    assert re.layout.n_features == fresh.layout.n_features != reference.layout.n_features
    assert re.hash == fresh.hash != reference.hash
    assert np.array_equal(re.effects, fresh.effects)
    assert re.manifest["derived_from"] == reference.hash
    assert np.array_equal(re.raw(3)[1].ranges, reference.raw(3)[1].ranges)


def test_hash_parts_ignore_how_the_data_is_computed() -> None:
    a = collect_settings_hash_parts(collect_cfg(workers=1, chunk_size=2), simulator_cfg(), features_cfg(), 0)
    b = collect_settings_hash_parts(collect_cfg(workers=2, chunk_size=5, backend="ray", record_interactions=0),
                                    simulator_cfg(), features_cfg(), 0)
    assert a == b
    assert a != collect_settings_hash_parts(collect_cfg(), simulator_cfg(), features_cfg(), 1)


def test_a_sampler_option_left_off_keeps_the_dataset_key_of_the_sampler_without_it() -> None:
    """``turn_clearance: false`` draws what the sampler drew before the key existed, so its
    datasets keep their key (and their cache); ``true`` is another dataset."""
    cover = load(CONF / "collect" / "sampler" / "coverage.yaml")
    without = {k: v for k, v in cover.items() if k != "turn_clearance"}
    parts = [collect_settings_hash_parts(collect_cfg(sampler=s), simulator_cfg(), features_cfg(), 0)
             for s in (without, {**without, "turn_clearance": False}, {**without, "turn_clearance": True})]
    assert parts[0] == parts[1] != parts[2]


class FakeClient:
    """Stands in for MlflowClient: records what the tracker sends."""

    def __init__(self) -> None:
        self.metrics: dict[str, float] = {}
        self.artifacts: list[tuple[str, str | None]] = []

    def log_batch(self, run_id: str, metrics: Any = (), params: Any = (), tags: Any = ()) -> None:
        self.metrics.update({m.key: m.value for m in metrics})

    def log_artifact(self, run_id: str, path: str, artifact_path: str | None = None) -> None:
        self.artifacts.append((Path(path).name, artifact_path))


def test_metrics_manifest_and_recording_are_logged(tmp_path: Path) -> None:
    client = FakeClient()
    recorder = Recorder.to_file(tmp_path / "collect.rrd")
    ds = run(tmp_path / "d", collect_cfg(record_interactions=3), tracker=Tracker(client, "run"), recorder=recorder)
    recorder.flush()
    m = client.metrics
    assert m["collect/instances"] == len(ds) and m["collect/dropped"] == ds.manifest["dropped_total"]
    for action, n in ds.manifest["counts"].items():
        assert m[f"collect/instances/{action}"] == n
    assert m["collect/instances_per_s"] > 0 and m["collect/cached"] == 0
    assert ("manifest.json", "collect") in client.artifacts
    assert (tmp_path / "collect.rrd").stat().st_size > 10_000


@pytest.mark.dart
def test_dart_datasets_do_not_depend_on_chunking_or_workers(tmp_path: Path) -> None:
    """DART keeps no state across resets that could leak from one setting into the next."""
    if "dart" not in registry.available("simulator"):
        pytest.skip("the affexp-dart plugin is not installed")
    sim = load(CONF.parent / "plugins" / "affexp-dart" / "affexp_dart" / "conf" / "simulator" / "dart.yaml")
    sim["scanner"].update(backend="analytic", rows=24, cols=24)
    hashes = {collect(collect_cfg(settings=4, chunk_size=cs, workers=w), sim, features_cfg(), 0, tmp_path / f"{cs}-{w}",
                      tracker=Tracker.disabled(), recorder=Recorder.disabled(), progress=False).hash
              for cs, w in [(1, 1), (2, 2), (4, 1)]}
    assert len(hashes) == 1


# ------------------------------------------------- the real CLI, interrupted
AFFEXP = Path(sys.executable).with_name("affexp")
CLI_COLLECT = ["debug=kinematic", "stages=[collect]", "recording.enabled=false", "collect.settings=24",
               "collect.chunk_size=1", "collect.workers=2"]


def interactive_sigint() -> None:
    """In the child before exec: Ctrl-C as in a terminal. A test runner started in the
    background (``cmd &``) has SIGINT ignored, and an ignored signal stays ignored across exec."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _cli(args: list[str], cwd: Path, **kwargs: Any) -> subprocess.Popen:
    env = {**os.environ, "AFFEXP_CACHE": str(cwd / "cache")}
    env.pop("MLFLOW_TRACKING_URI", None)
    return subprocess.Popen([str(AFFEXP), *args], cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True, preexec_fn=interactive_sigint, **kwargs)


def _blocks(cwd: Path) -> int:
    return len(list((cwd / "cache" / "collect").glob("*/blocks/*.json")))


def _group_alive(pgid: int) -> list[int]:
    """Processes still in process group ``pgid`` (the job and the workers it started)."""
    import psutil

    alive = []
    for p in psutil.process_iter(["pid", "status"]):
        try:
            if os.getpgid(p.pid) == pgid and p.info["status"] != psutil.STATUS_ZOMBIE:
                alive.append(p.pid)
        except (ProcessLookupError, psutil.Error):
            pass
    return alive


def _runs(cwd: Path) -> list[Any]:
    from mlflow.tracking import MlflowClient

    client = MlflowClient(f"sqlite:///{cwd / 'runs' / 'mlflow.db'}")
    exp = client.get_experiment_by_name("affexp")
    return client.search_runs([exp.experiment_id], order_by=["attributes.start_time ASC"])


@pytest.fixture(scope="module")
def cli_reference(tmp_path_factory: pytest.TempPathFactory) -> str:
    """The dataset hash of CLI_COLLECT, uninterrupted."""
    cwd = tmp_path_factory.mktemp("cli-ref")
    out, err = _cli(CLI_COLLECT, cwd).communicate(timeout=600)
    assert "dataset " in out, err[-3000:]
    return next(ln.split()[1] for ln in out.splitlines() if ln.startswith("dataset "))


def _start_and_wait_for_blocks(cwd: Path, n: int = 2) -> subprocess.Popen:
    job = _cli(CLI_COLLECT, cwd)
    while job.poll() is None and _blocks(cwd) < n:
        time.sleep(0.01)
    assert job.poll() is None, f"the job ended (status {job.returncode}) before it could be interrupted"
    return job


def test_kill_9_of_the_driver_takes_its_workers_and_the_next_job_ends_its_run(cli_reference: str,
                                                                              tmp_path: Path) -> None:
    """loky's workers used to live on for minutes after `kill -9` of the driver, writing blocks."""
    job = _start_and_wait_for_blocks(tmp_path)
    job.kill()
    job.wait()
    deadline = time.monotonic() + 10
    while _group_alive(job.pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _group_alive(job.pid), "workers outlived their driver"
    written = _blocks(tmp_path)
    time.sleep(1.0)
    assert _blocks(tmp_path) == written < 24
    (orphan,) = _runs(tmp_path)
    assert orphan.info.status == "RUNNING"  # nothing in a killed process can end its run...
    out, err = _cli(CLI_COLLECT, tmp_path).communicate(timeout=600)
    assert next(ln.split()[1] for ln in out.splitlines() if ln.startswith("dataset ")) == cli_reference, err[-3000:]
    old, new = _runs(tmp_path)
    assert old.info.status == "KILLED" and "had died" in old.data.tags["affexp.ended_by"]  # ...the next job does
    assert new.info.status == "FINISHED"


@pytest.mark.parametrize("sig,code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)], ids=["sigterm", "ctrl-c"])
def test_sigterm_and_ctrl_c_end_the_run_killed_in_one_line(cli_reference: str, tmp_path: Path, sig: int,
                                                           code: int) -> None:
    job = _start_and_wait_for_blocks(tmp_path)
    if sig == signal.SIGINT:
        os.killpg(job.pid, sig)  # what a terminal's Ctrl-C does: the whole foreground group
    else:
        job.send_signal(sig)
    out, err = job.communicate(timeout=120)
    assert job.returncode == code, err[-3000:]
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err[-3000:]
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert lines[-1].startswith(f"affexp: error: stopped by {signal.Signals(sig).name}"), err[-3000:]
    assert all(ln.startswith("collect:") for ln in lines[:-1]), err[-3000:]
    (run,) = _runs(tmp_path)
    assert run.info.status == "KILLED"
    deadline = time.monotonic() + 10
    while _group_alive(job.pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _group_alive(job.pid)
    out, err = _cli(CLI_COLLECT, tmp_path).communicate(timeout=600)
    assert f"dataset  {cli_reference}" in out, err[-3000:]
