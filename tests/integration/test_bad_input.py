"""Bad input through the real CLI: each is one line on stderr, a non-zero exit, nothing written over."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from cli_job import AFFEXP, MEMORY_LIMIT_MB, one_line_error, run_affexp


def test_a_job_s_peak_memory_is_its_own_not_the_test_process_s(tmp_path):
    """The memory limits below mean something only if a job's peak leaves out pytest's own."""
    ballast = b"x" * (1500 * 2**20)   # every page written: 1.5 GB resident in this process
    out = run_affexp(["--help"], tmp_path)
    del ballast
    assert out.returncode == 0 and "affexp" in out.stdout
    assert 10 < out.peak_mb < MEMORY_LIMIT_MB, out.peak_mb


CONFIG_MISTAKES = [
    (["clusterer=kmeens"], ["unknown clusterer 'kmeens'", "kmeans", "agglomerative"]),
    (["simulator=bullet"], ["unknown simulator 'bullet'", "dart", "kinematic"]),
    (["clusterer.nclusters=3"], ["unknown config key 'clusterer.nclusters'"]),
    (["clusterer.n_clusters=abc"], ["clusterer.n_clusters must be a positive integer", "'abc'"]),
    (["clusterer.n_clusters=-3"], ["clusterer.n_clusters must be a positive integer", "-3"]),
    (["planner.max_depth=0"], ["planner.max_depth must be an integer >= 1"]),
    (["goal=fly"], ["unknown goal 'fly'", "advance", "lift"]),
    (["goal.effect=[{feature:encoder.translation,target:1.2,tolerance:0}]"], ["tolerance", "> 0"]),
    (["goal.effect=[{feature:encoder.speed,target:1.0}]"], ["unknown feature 'encoder.speed'", "encoder.translation"]),
    (["goal.effect=[]"], ["goal"]),
    (["stages=[collect,dream]"], ["unknown stage", "dream"]),
    (["hydra/launcher=submitit_slurm"], ["unknown hydra/launcher 'submitit_slurm'", "affexp[submitit]"]),
    (["tracking.uri=http://127.0.0.1:9", "stages=[collect]"], ["MLflow server http://127.0.0.1:9 is unreachable"]),
    (["tracking.uri=foo://bar", "stages=[collect]"], ["tracking.uri=foo://bar is not an MLflow tracking store"]),
    # Absurd sizes are refused before anything is allocated (the first one used to build its
    # chunk plan until the kernel killed it; `true` collected one setting).
    (["collect.settings=1000000000000"], ["collect.settings=1000000000000 is above 100000", "collect.max_settings"]),
    (["collect.settings=true"], ["collect.settings must be an integer", "True"]),
    (["collect.settings=90000", "collect.sampler.sequences=[move-forward+move-forward,turn-left+move-forward]"],
     ["collect.settings=90000 with 7 actions and sequences per setting is 630000 instances", "collect.max_settings"]),
    (["collect.sampler.sequences=[lift+fly]"], ["collect.sampler.sequences: 'lift+fly' must be two or more of"]),
    (["collect.workers=100000"], ["collect.workers=100000 is above", "CPU cores"]),
    (["collect.chunk_size=10000000"], ["collect.chunk_size=10000000 is above"]),
    (["seed=true"], ["seed must be a non-negative integer"]),
    (["learn.relieff.n_features=-1"], ["learn.relieff"]),
    (["goal=../../../../tmp/x"], ["is a path", "config name", "advance"]),
    (["goal.effect=[{feature:'scan.mean[-3:,0:1]',target:1.0}]"], ["range '-3:' is not within 0:30"]),
    (["goal.effect=[{feature:'scan.mean[0:99,0:1]',target:1.0}]"], ["range '0:99' is not within 0:30"]),
    # Sizes whose arrays would not fit: a scan, a feature vector, a planner budget.
    (["simulator.scanner.rows=100000"], ["scanner has 100000 x 90 rays, more than 1000000"]),
    (["features.phi_bins=2000"], ["the feature layout would have", "more than 1000000", "bins"]),
    (["planner.max_memory_mb=100000000"], ["planner.max_memory_mb=100000000 is more than this machine's"]),
]


@pytest.mark.parametrize("args,needles", CONFIG_MISTAKES, ids=[a[0].split("=")[0] + "=" + a[0].split("=")[1][:12]
                                                                for a, _ in CONFIG_MISTAKES])
def test_config_mistakes_are_one_line_errors_and_write_nothing(tmp_path, args, needles):
    out = run_affexp(["debug=kinematic", *args], tmp_path)
    one_line_error(out, *needles)
    assert not (tmp_path / "cache").exists()
    assert not list(tmp_path.glob("runs/*.db"))  # no MLflow run was started
    assert out.peak_mb < MEMORY_LIMIT_MB, out.peak_mb


@pytest.fixture(scope="module")
def learned(tmp_path_factory):
    """A small dataset and model from the kinematic world, and the folder they were made in."""
    cwd = tmp_path_factory.mktemp("learned")
    out = run_affexp(["debug=kinematic", "stages=[collect,learn]", "recording.enabled=false"], cwd)
    assert out.returncode == 0, out.stderr[-3000:]
    dataset = next((cwd / "cache" / "collect").glob("*/manifest.json")).parent
    model = next((cwd / "cache" / "learn").glob("*/model.affexp"))
    return cwd, dataset, model


def test_a_search_too_deep_for_memory_ends_at_its_budget(learned, tmp_path):
    """`planner.max_depth=100` used to be killed by the kernel's OOM killer: the search stops
    at the planner's memory budget with a plan message, and the job ends normally. A dozen
    settings make a model whose trees can grow by as few as two nodes a level (most states
    merge), so the depth asked for is far beyond what 4 MB hold (about 560 nodes)."""
    _, _, model = learned
    out = run_affexp(["debug=kinematic", "stages=[plan]", f"inputs.model={model}", "recording.enabled=false",
                     "planner.max_depth=2000", "planner.max_memory_mb=4"], tmp_path, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    assert "Traceback" not in out.stderr
    results = next(ln.split(": ", 1)[1] for ln in out.stdout.splitlines() if ln.startswith("results: "))
    lines = [json.loads(ln) for ln in Path(results).read_text().splitlines()]
    assert lines and {r["plan_status"] for r in lines} <= {"found", "no_plan", "budget_exhausted"}, lines
    stopped = [r["plan_message"] for r in lines if r["plan_status"] == "budget_exhausted"]
    assert stopped and all("planner.max_memory_mb=4 holds" in m for m in stopped), [r["plan_message"] for r in lines]
    assert out.peak_mb < MEMORY_LIMIT_MB, out.peak_mb


def _scenario_file(path: Path, objects: str) -> Path:
    path.write_text(f"scenarios:\n  - name: bad\n    goal: advance\n    scene: {{objects: [{objects}]}}\n")
    return path


@pytest.mark.parametrize("objects,needle", [
    ("{shape: box, size: [0.3, 0.3, 0.3], position: [0.0, 0.0]}", "overlap"),
    ("{shape: box, size: [0.2, 0.2, 0.2], position: [9.0, 0.0]}", "outside"),
    ("{shape: cone, size: [0.2], position: [0.8, 0.0]}", "unknown object shape 'cone'"),
    ("{shape: sphere, size: [-0.2], position: [0.8, 0.0]}", "must be positive"),
])
def test_bad_scenarios_are_one_line_errors(learned, tmp_path, objects, needle):
    _, _, model = learned
    scen = _scenario_file(tmp_path / "scen.yaml", objects)
    out = run_affexp(["debug=kinematic", "stages=[execute]", f"inputs.model={model}", f"execute.scenarios={scen}"],
                     tmp_path)
    line = one_line_error(out, needle)
    assert "scen" in line or "object" in line
    assert not list(tmp_path.glob("runs/20*/*/results.jsonl"))


def test_a_truncated_model_file_is_reported_and_left_alone(learned, tmp_path):
    _, _, model = learned
    bad = tmp_path / "model.affexp"
    data = model.read_bytes()
    bad.write_bytes(data[: len(data) // 2])
    before = bad.read_bytes()
    out = run_affexp(["debug=kinematic", "stages=[plan]", f"inputs.model={bad}"], tmp_path)
    one_line_error(out, "model.affexp")
    assert bad.read_bytes() == before


def test_an_altered_model_file_is_reported(learned, tmp_path):
    _, _, model = learned
    bad = tmp_path / "model.affexp"
    data = bytearray(model.read_bytes())
    data[-100] ^= 0xFF
    bad.write_bytes(bytes(data))
    out = run_affexp(["debug=kinematic", "stages=[plan]", f"inputs.model={bad}"], tmp_path)
    one_line_error(out, "model.affexp")


def test_a_model_whose_layout_does_not_match_the_extractor(learned, tmp_path):
    _, _, model = learned
    out = run_affexp(["debug=kinematic", "stages=[plan]", f"inputs.model={model}", "features.grid=[15,15]"], tmp_path)
    one_line_error(out, "layout")


def test_a_truncated_or_altered_dataset_is_reported_by_name(learned, tmp_path):
    _, dataset, _ = learned
    copy = tmp_path / "dataset"
    shutil.copytree(dataset, copy)
    manifest = copy / "manifest.json"
    manifest.write_text(manifest.read_text().replace('"settings"', '"settingz"', 1))
    out = run_affexp(["debug=kinematic", "stages=[collect]", f"inputs.dataset={copy}"], tmp_path)
    one_line_error(out, "manifest.json")

    shutil.rmtree(copy)
    shutil.copytree(dataset, copy)
    entities = copy / "store.zarr" / "entities" / "c" / "0" / "0"  # the first block's shard
    entities.write_bytes(entities.read_bytes()[:-100])
    out = run_affexp(["debug=kinematic", "stages=[collect]", f"inputs.dataset={copy}"], tmp_path)
    one_line_error(out, "entities/c/0/0")

    shutil.rmtree(copy)
    shutil.copytree(dataset, copy)
    effects = copy / "store.zarr" / "effects" / "c" / "0" / "0" / "0"
    data = bytearray(effects.read_bytes())
    data[len(data) // 3] ^= 0xFF  # same size: only the chunk checksums can tell, when learning reads it
    effects.write_bytes(bytes(data))
    out = run_affexp(["debug=kinematic", "stages=[collect,learn]", f"inputs.dataset={copy}"], tmp_path)
    one_line_error(out, "effects")


# ------------------------------------------------------------ scenario files
ALIAS_BOMB = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"{b}: &{b} [{', '.join([f'*{a}'] * 9)}]\n" for a, b in zip("abcdefgh", "bcdefghi")) + "scenarios: *i\n"
META_BOMB = ALIAS_BOMB.replace("scenarios: *i\n", "scenarios: [{name: m, goal: advance, scene: {objects: []}, "
                                                  "meta: {laughs: *i}}]\n")


def _scenario(objects: str = "", **fields: str) -> str:
    extra = "".join(f"    {k}: {v}\n" for k, v in fields.items())
    return f"scenarios:\n  - name: s0\n    goal: advance\n{extra}    scene: {{objects: [{objects}]}}\n"


BAD_SCENARIO_FILES = [
    ("alias-bomb", ALIAS_BOMB, ["line 2", "alias *a", "not allowed"]),
    ("alias-in-meta", META_BOMB, ["alias *a", "not allowed"]),
    ("binary", b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\xff\xfe", ["not UTF-8 text"]),
    ("size-text", _scenario("{shape: box, size: abc, position: [0.8, 0.0]}"),
     ["scenario 0 ('s0')", "scene.objects[0].size must be a list of numbers", "'abc'"]),
    ("size-scalar", _scenario("{shape: sphere, size: 0.2, position: [0.8, 0.0]}"),
     ["scene.objects[0].size must be a list of numbers", "0.2"]),
    ("position-scalar", _scenario("{shape: sphere, size: [0.2], position: 0.8}"),
     ["scene.objects[0].position must be a list of numbers"]),
    ("position-text", _scenario("{shape: sphere, size: [0.2], position: [a, 0.0]}"),
     ["scene.objects[0].position[0] must be a number", "'a'"]),
    ("no-shape", _scenario("{size: [0.2], position: [0.8, 0.0]}"), ["scene.objects[0] is missing shape"]),
    ("z-nan", _scenario("{shape: box, size: [0.2, 0.2, 0.2], position: [0.8, 0.0], z: .nan}"),
     ["scene.objects[0].z must be a finite number", "nan"]),
    ("mass-bool", _scenario("{shape: box, size: [0.2, 0.2, 0.2], position: [0.8, 0.0], mass: true}"),
     ["scene.objects[0].mass must be a number", "True"]),
    ("goal-path", _scenario().replace("goal: advance", "goal: ../../../../tmp/x"),
     ["scenario 0 ('s0'): goal must be a goal config name", "not a path"]),
    ("name-list", _scenario().replace("name: s0", "name: [1, 2]"), ["scenario 0: name must be a non-empty string"]),
    ("objects-mapping", "scenarios:\n  - {name: s0, scene: {objects: {shape: box}}}\n",
     ["scenario 0 ('s0'): scene.objects must be a list of objects"]),
    ("deep", "scenarios: " + "[" * 20000 + "]" * 20000 + "\n", ["scenario file"]),
    ("too-large", "# " + "x" * (8 * 2**20) + "\n", ["larger than 8 MiB"]),
]


@pytest.mark.parametrize("content,needles", [c[1:] for c in BAD_SCENARIO_FILES], ids=[c[0] for c in BAD_SCENARIO_FILES])
def test_bad_scenario_files_are_one_line_errors_naming_file_scenario_and_field(learned, tmp_path, content, needles):
    """Not a traceback, not gigabytes: an alias bomb of 500 bytes used to expand for 46 s to 3.3 GB."""
    _, _, model = learned
    scen = tmp_path / "scen.yaml"
    scen.write_bytes(content if isinstance(content, bytes) else content.encode())
    out = run_affexp(["debug=kinematic", "stages=[plan]", f"inputs.model={model}", f"execute.scenarios={scen}"],
                     tmp_path, timeout=120)
    line = one_line_error(out, *needles)
    assert str(scen) in line
    assert out.peak_mb < MEMORY_LIMIT_MB, out.peak_mb
    assert not list(tmp_path.glob("runs/20*/*/results.jsonl"))


def test_a_goal_file_that_is_a_path_is_not_read(learned, tmp_path):
    """`goal: ../../x` in a scenario file used to read x.yaml from outside conf/goal."""
    _, _, model = learned
    outside = tmp_path / "x.yaml"
    outside.write_text("name: x\neffect: [{feature: encoder.translation, target: 1.0}]\n")
    scen = tmp_path / "scen.yaml"
    rel = os.path.relpath(outside.with_suffix(""), Path(__import__("affexp.conf").conf.__file__).parent / "goal")
    scen.write_text(_scenario().replace("goal: advance", f"goal: {rel}"))
    out = run_affexp(["debug=kinematic", "stages=[plan]", f"inputs.model={model}", f"execute.scenarios={scen}"],
                     tmp_path)
    one_line_error(out, "goal config name", "not a path")


def test_a_tracking_uri_that_is_no_mlflow_server_is_one_line(tmp_path):
    """An HTTP server that is not MLflow (here a plain file server on the loopback)."""
    import functools
    import http.server
    import threading

    handler = functools.partial(http.server.SimpleHTTPRequestHandler, directory=str(tmp_path))
    handler.log_message = lambda *a, **k: None  # type: ignore[attr-defined]
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        uri = f"http://127.0.0.1:{server.server_address[1]}"
        out = run_affexp(["debug=kinematic", "stages=[collect]", f"tracking.uri={uri}"], tmp_path, timeout=120)
    finally:
        server.shutdown()
        server.server_close()
    one_line_error(out, f"tracking.uri={uri} is not an MLflow tracking store")
    assert not (tmp_path / "cache").exists()


# --------------------------------------------------------- output folders
def test_jobs_started_together_get_their_own_folders_and_results(learned, tmp_path):
    """Jobs that start in the same second (forced here: the same folder name for all) each
    write their own results.jsonl and recording.rrd, whole."""
    _, _, model = learned
    env = {**os.environ, "AFFEXP_CACHE": str(tmp_path / "cache")}
    env.pop("MLFLOW_TRACKING_URI", None)
    args = ["debug=kinematic", "stages=[plan]", f"inputs.model={model}", "hydra.run.dir=${affexp.unique_dir:runs/same}"]
    jobs = [subprocess.Popen([str(AFFEXP), *args], cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True) for _ in range(3)]
    outs = [j.communicate(timeout=600) for j in jobs]
    assert all(j.returncode == 0 for j in jobs), [o[1][-2000:] for o in outs]
    results = [next(ln.split(": ", 1)[1] for ln in o[0].splitlines() if ln.startswith("results: ")) for o in outs]
    assert len(set(results)) == 3 and sorted(Path(r).parent.name for r in results) == ["same", "same-1", "same-2"]
    n = len(Path(results[0]).read_text().splitlines())
    assert n > 1 and all(len(Path(r).read_text().splitlines()) == n for r in results)
    rerun = Path(sys.executable).with_name("rerun")
    for r in results:
        check = subprocess.run([str(rerun), "rrd", "verify", str(Path(r).parent / "recording.rrd")],
                               capture_output=True, text=True, timeout=300)
        assert check.returncode == 0, check.stderr[-2000:]


def test_default_output_folders_and_sweep_folders_are_claimed_not_shared(tmp_path):
    """The defaults go through the same resolver: two sweeps started together get two folders."""
    env = {**os.environ, "AFFEXP_CACHE": str(tmp_path / "cache")}
    env.pop("MLFLOW_TRACKING_URI", None)
    import yaml

    hydra_cfg = yaml.safe_load((Path(__file__).parents[2] / "conf" / "config.yaml").read_text())["hydra"]
    assert hydra_cfg["run"]["dir"] == "${affexp.unique_dir:runs/${now:%Y-%m-%d}/${now:%H-%M-%S}}"
    assert hydra_cfg["sweep"]["dir"] == "${affexp.unique_dir:runs/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}}"
    args = ["-m", "debug=kinematic", "stages=[collect]", "recording.enabled=false", "collect.settings=2,3",
            "hydra.sweep.dir=${affexp.unique_dir:runs/multirun/same}"]
    jobs = [subprocess.Popen([str(AFFEXP), *args], cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True) for _ in range(2)]
    outs = [j.communicate(timeout=600) for j in jobs]
    assert all(j.returncode == 0 for j in jobs), [o[1][-2000:] for o in outs]
    sweeps = sorted(p.name for p in (tmp_path / "runs" / "multirun").iterdir())
    assert sweeps == ["same", "same-1"]
    for name in sweeps:
        assert sorted(p.name for p in (tmp_path / "runs" / "multirun" / name).iterdir() if p.is_dir()) == ["0", "1"]


# ------------------------------------------------------- stale, foreign, damaged
def test_a_dataset_collected_with_other_features_is_refused_naming_the_keys(learned, tmp_path):
    _, dataset, _ = learned
    out = run_affexp(["debug=kinematic", "stages=[collect,learn]", f"inputs.dataset={dataset}", "features.smooth=1"],
                     tmp_path)
    one_line_error(out, f"inputs.dataset={dataset} was collected with features.smooth=5 (this job: 1)")
    out = run_affexp(["debug=kinematic", "stages=[collect]", f"inputs.dataset={dataset}", "simulator.scanner.rows=60"],
                     tmp_path)
    one_line_error(out, "simulator.scanner.rows=90 (this job: 60)")
    out = run_affexp(["debug=kinematic", "stages=[collect]", f"inputs.dataset={dataset}",
                      "collect/sampler=single_object"], tmp_path)
    one_line_error(out, "sampler.name=coverage (this job: single_object)", "more")


def _shard(root: Path, name: str) -> Path:
    return next(p for p in sorted((root / "store.zarr" / name / "c").rglob("*")) if p.is_file())


def test_a_damaged_cached_dataset_and_model_are_recomputed_not_reported_forever(tmp_path):
    args = ["debug=kinematic", "stages=[collect,learn]", "recording.enabled=false"]
    first = run_affexp(args, tmp_path)
    assert first.returncode == 0, first.stderr[-3000:]
    dataset = next((tmp_path / "cache" / "collect").glob("*/manifest.json")).parent
    model = next((tmp_path / "cache" / "learn").glob("*/model.affexp"))
    hashes = [ln.split()[1] for ln in first.stdout.splitlines() if ln.startswith(("dataset ", "model "))]

    shard = _shard(dataset, "entities")  # altered in place: same size, only the CRC-32 can tell
    data = bytearray(shard.read_bytes())
    data[len(data) // 2] ^= 0x55
    shard.write_bytes(bytes(data))
    model.write_bytes(model.read_bytes()[:-200])  # a truncated model inside a complete learn folder
    again = run_affexp(args, tmp_path)
    assert again.returncode == 0, again.stderr[-3000:]
    assert "the cached dataset is damaged" in again.stderr and "entities/c/" in again.stderr
    assert "the cached model is damaged" in again.stderr
    assert [ln.split()[1] for ln in again.stdout.splitlines() if ln.startswith(("dataset ", "model "))] == hashes
    third = run_affexp(args, tmp_path)  # and now it is simply loaded
    assert third.returncode == 0 and "is damaged" not in third.stderr, third.stderr[-3000:]


def test_a_config_error_inside_a_stage_leaves_no_run_and_no_cache_folder(tmp_path):
    """The feature grid must divide the scan: only the extractor can tell, inside collect."""
    out = run_affexp(["debug=kinematic", "stages=[collect,learn]", "features.grid=[7,7]"], tmp_path)
    one_line_error(out, "features.grid=[7, 7]")
    assert not list((tmp_path / "cache").glob("*/*"))
    from mlflow.entities import ViewType
    from mlflow.tracking import MlflowClient

    client = MlflowClient(f"sqlite:///{tmp_path / 'runs' / 'mlflow.db'}")
    exp = client.get_experiment_by_name("affexp")
    assert client.search_runs([exp.experiment_id]) == []  # none is marked as a real attempt
    (trashed,) = client.search_runs([exp.experiment_id], run_view_type=ViewType.DELETED_ONLY)
    assert "features.grid" in trashed.data.tags["affexp.config_error"]
