"""Property-based bad input: generated scenario files and overrides, valid and broken.

Whatever a user types or hands over, the job either runs (exit 0, a results line per
scenario) or stops before starting with one line (exit 2) - never a traceback, never more
than a set memory. Most cases go through the checks the CLI runs before a job starts
(:func:`affexp.pipeline.validate_config` on the config Hydra composes), in this process:
300 scenario files and 60 override lists, each asserting either success or one
:class:`~affexp.errors.AffexpError` line, with the rise of this process's peak RSS
measured. Three more go through the real command, end to end (sizes chosen to keep CI
under its 20 minutes; raise max_examples locally to probe harder).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
import yaml
from hydra import compose, initialize_config_module
from hydra.errors import HydraException
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st
from omegaconf.errors import OmegaConfBaseException

from affexp.cli import explain_hydra_error
from affexp.errors import AffexpError
from affexp.pipeline import validate_config

from cli_job import MEMORY_LIMIT_MB, one_line_error, run_affexp

#: The most a rejected (or accepted) input may add to the peak RSS while it is checked, in-process.
CHECK_MEMORY_MB = 64

#: Generated cases run without shrinking a failure: the failing case is printed as drawn, and
#: a failure costs seconds, not the minutes shrinking a scenario file can take.
NO_SHRINK = (Phase.explicit, Phase.generate)

BASE = ["debug=kinematic", "stages=[execute]"]

# ----------------------------------------------------------------- strategies
finite = st.floats(-3.0, 3.0, allow_nan=False)
bad_number = st.one_of(st.sampled_from([float("nan"), float("inf"), -1.0, 0.0, True, "0.2", None, [], {}]),
                       st.text(max_size=5), st.integers(-10**30, 10**30))
size = st.one_of(st.lists(st.floats(0.08, 0.3), min_size=1, max_size=3), st.lists(bad_number, max_size=4),
                 bad_number)
position = st.one_of(st.tuples(st.floats(0.6, 1.6), st.floats(-0.6, 0.6)).map(list),
                     st.lists(st.one_of(finite, bad_number), max_size=3), bad_number)


@st.composite
def objects(draw: Any) -> Any:
    if draw(st.integers(0, 9)) == 0:  # not a mapping at all
        return draw(st.one_of(st.text(max_size=8), st.integers(), st.lists(st.integers(), max_size=3)))
    shape = draw(st.sampled_from(["box", "box", "sphere", "sphere", "cone", "", 3]))
    good_size = [0.15, 0.15, 0.15] if shape == "box" else [0.2]
    obj: dict[str, Any] = {"shape": shape, "size": draw(st.one_of(st.just(good_size), size)),
                           "position": draw(st.one_of(st.tuples(st.floats(0.6, 1.6), st.floats(-0.6, 0.6)).map(list),
                                                      position))}
    for key, value in (("yaw", st.one_of(finite, bad_number)), ("mass", st.one_of(st.floats(0.5, 6.0), bad_number)),
                       ("z", st.one_of(st.none(), st.floats(0.05, 0.5), bad_number)), ("colour", st.just("red"))):
        if draw(st.integers(0, 4)) == 0:
            obj[key] = draw(value)
    for key in ("shape", "size", "position"):
        if draw(st.integers(0, 19)) == 0:
            del obj[key]
    return obj


@st.composite
def scenarios(draw: Any, valid: bool = False) -> list[Any]:
    """A scenario list; with ``valid``, one the job must run (one object well ahead, or none)."""
    n = draw(st.integers(1, 4))
    out = []
    for i in range(n):
        if valid:
            objs = draw(st.lists(st.builds(lambda x, y, s: {"shape": "box", "size": [s, s, s], "position": [x, y]},
                                           st.floats(0.8, 1.4), st.floats(-0.3, 0.3), st.floats(0.1, 0.2)),
                                 max_size=1))
            out.append({"name": f"s{i}", "goal": draw(st.sampled_from(["advance", "lift", "approach", "stack"])),
                        "scene": {"objects": objs}, "meta": {"i": i}})
            continue
        sc: dict[str, Any] = {"name": draw(st.one_of(st.just(f"s{i}"), st.just("dup"), st.integers(), st.none())),
                              "scene": {"objects": draw(st.lists(objects(), max_size=3))}}
        if draw(st.booleans()):
            sc["goal"] = draw(st.sampled_from(["advance", "lift", "fly", "../../../../tmp/x", "/etc/passwd",
                                               "a/b", 7, None, ".."]))
        if draw(st.integers(0, 3)) == 0:
            sc["expect_plan"] = draw(st.sampled_from([True, False, "yes", 1, None]))
        if draw(st.integers(0, 5)) == 0:
            sc["scene"] = draw(st.sampled_from([None, [], "box", 3, {"objects": {"shape": "box"}},
                                                {"objects": [], "crane_load": "x"}, {"robot": 1}]))
        if draw(st.integers(0, 5)) == 0:
            sc["meta"] = draw(st.sampled_from([{"x": 1.0}, "note", [1, 2], {"nested": {"a": [1, 2]}}]))
        if draw(st.integers(0, 9)) == 0:
            sc["extra"] = 1
        out.append(sc)
    return out


ALIAS = "a: &a [x, x, x, x, x, x, x, x, x]\nb: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a]\n"


@st.composite
def scenario_files(draw: Any) -> tuple[str, bytes]:
    """``(suffix, content)``: a scenario file as YAML or JSON, valid or broken at any level."""
    data: Any = draw(scenarios(valid=draw(st.integers(0, 3)) == 0))
    wrap = draw(st.integers(0, 9))
    if wrap < 7:
        data = {"scenarios": data}
    elif wrap == 7:
        data = draw(st.sampled_from([{}, [], None, "scenarios", 3, {"scenarios": "x"}, {"scenarios": {}}]))
    suffix = draw(st.sampled_from([".yaml", ".json"]))
    try:
        text = json.dumps(data) if suffix == ".json" else yaml.safe_dump(data, sort_keys=False)
    except ValueError:  # NaN in JSON: write it the YAML way
        suffix, text = ".yaml", yaml.safe_dump(data, sort_keys=False)
    damage = draw(st.integers(0, 11))
    if damage == 0:
        text = text[: draw(st.integers(0, len(text)))]
    elif damage == 1 and suffix == ".yaml":
        text = ALIAS + text.replace("scenarios:", "scenarios: *b\nignored:", 1)
    elif damage == 2:
        return suffix, draw(st.binary(min_size=1, max_size=64)) + text.encode()
    elif damage == 3:
        depth = draw(st.integers(100, 5000))
        text = "scenarios: " + "[" * depth + "]" * depth
    elif damage == 4 and suffix == ".yaml":
        text = text.replace(": ", ": !!python/object:os.system ", 1)
    return suffix, text.encode()


OVERRIDE_VALUES: dict[str, Any] = {
    "collect.settings": st.one_of(st.integers(-3, 10**13).map(str), st.sampled_from(["true", "1e12", "abc", "null",
                                                                                    "[1]", "1.5", "12"])),
    "collect.workers": st.one_of(st.integers(-2, 10**6).map(str), st.sampled_from(["true", "two", "1"])),
    "collect.chunk_size": st.one_of(st.integers(-2, 10**9).map(str), st.sampled_from(["0.5", "4"])),
    "seed": st.one_of(st.integers(-3, 2**40).map(str), st.sampled_from(["true", "abc", "0"])),
    "planner.max_depth": st.one_of(st.integers(-1, 200).map(str), st.sampled_from(["true", "3"])),
    "planner.max_memory_mb": st.one_of(st.integers(-1, 10**9).map(str), st.sampled_from(["512"])),
    "clusterer.n_clusters": st.one_of(st.integers(-3, 10**6).map(str), st.sampled_from(["abc", "20"])),
    "goal": st.sampled_from(["advance", "lift", "stack", "approach", "fly", "../../../../tmp/x", "/etc/passwd"]),
    "features.grid": st.sampled_from(["[30,30]", "[0,0]", "[7,7]", "[100000,100000]", "abc", "[-1,3]", "[15,15]"]),
    "features.phi_bins": st.one_of(st.integers(-1, 10**9).map(str), st.just("18")),
    "goal.effect": st.sampled_from(["[{feature:'scan.mean[-3:,0:1]',target:1.0}]", "[]",
                                    "[{feature:'scan.mean[0:99,0:1]',target:1.0}]",
                                    "[{feature:encoder.translation,target:1.2}]",
                                    "[{feature:encoder.translation,target:1.2,tolerance:0}]"]),
    "tracking.uri": st.sampled_from(["foo://bar", "http://127.0.0.1:9"]),
    "stages": st.sampled_from(["[collect]", "[plan]", "[collect,dream]", "[]"]),
    "clusterer": st.sampled_from(["kmeans", "kmeens", "agglomerative"]),
    "simulator.scanner.rows": st.one_of(st.integers(-1, 10**7).map(str), st.just("90")),
}
overrides = st.dictionaries(st.sampled_from(sorted(OVERRIDE_VALUES)), st.just(None), min_size=1, max_size=4).flatmap(
    lambda keys: st.tuples(*[OVERRIDE_VALUES[k].map(lambda v, k=k: f"{k}={v}") for k in keys]))


# --------------------------------------------------------------------- checks
def _check(overrides: list[str], cache: Path) -> str | None:
    """What the CLI does before a job starts: compose, then validate. None if the job would
    start; else the one-line message. Anything else (a traceback) fails the test."""
    try:
        cfg = compose("config", overrides=[f"cache_dir={cache}", *overrides])
    except (HydraException, OmegaConfBaseException) as exc:
        return explain_hydra_error(exc)
    try:
        validate_config(cfg)
    except AffexpError as exc:
        return str(exc)
    return None


def _peak_rss_mb() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    raise AssertionError("no VmHWM in /proc/self/status")


def _measured(fn: Any, *args: Any) -> tuple[Any, float]:
    """``fn(*args)`` and how far it raised this process's peak RSS (Linux resets the peak on
    writing 5 to clear_refs: far cheaper per call than tracemalloc, used where that is refused)."""
    try:
        Path("/proc/self/clear_refs").write_text("5")
    except OSError:
        import tracemalloc

        tracemalloc.start()
        try:
            return fn(*args), tracemalloc.get_traced_memory()[1] / 2**20
        finally:
            tracemalloc.stop()
    before = _peak_rss_mb()
    result = fn(*args)
    return result, _peak_rss_mb() - before


def _assert_one_line(message: str | None) -> None:
    if message is not None:
        assert "\n" not in message and 0 < len(message) < 2000, message


@pytest.fixture(scope="module")
def hydra_config(tmp_path_factory):
    """The cache folder the checks see: outside a Hydra run ``cache_dir``'s default (under
    ``${hydra:runtime.cwd}``) cannot resolve, so it is given; nothing may be written there."""
    with initialize_config_module("affexp.conf", version_base="1.3"):
        cache = tmp_path_factory.mktemp("check") / "cache"
        assert _check(BASE, cache) is None  # imports the components: not a case's memory
        yield cache
        assert not cache.exists()  # checking writes nothing


@pytest.fixture(scope="module")
def scenario_configs(hydra_config, tmp_path_factory):
    """``{suffix: (path, config)}``: composed once, the file at ``path`` rewritten per case
    (composing is the slow part and does not read the file)."""
    folder = tmp_path_factory.mktemp("scenario-files")
    out = {}
    for suffix in (".yaml", ".json"):
        path = folder / f"scenarios{suffix}"
        out[suffix] = path, compose("config", overrides=[f"cache_dir={hydra_config}", *BASE,
                                                          f"execute.scenarios={path}"])
    out[".yaml"][0].write_text("scenarios: [{name: s0, goal: lift, scene: {objects: [{shape: box, size: [0.15, 0.15, 0.15], "
                    "position: [1.0, 0.0]}]}}]\n")
    assert _validate(out[".yaml"][1]) is None  # warms up what a first check imports
    return out


def _validate(cfg: Any) -> str | None:
    try:
        validate_config(cfg)
    except AffexpError as exc:
        return str(exc)
    return None


@settings(max_examples=300, deadline=None, database=None, derandomize=True, phases=NO_SHRINK,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                 HealthCheck.function_scoped_fixture])
@given(scenario_files())
def test_generated_scenario_files_pass_or_stop_in_one_line(scenario_configs, file):
    suffix, content = file
    path, cfg = scenario_configs[suffix]
    path.write_bytes(content)
    message, peak = _measured(_validate, cfg)
    _assert_one_line(message)
    if message is not None:
        assert str(path) in message, message  # it names the file
    assert peak < CHECK_MEMORY_MB, (peak, content[:200])


@settings(max_examples=60, deadline=None, database=None, derandomize=True, phases=NO_SHRINK,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(overrides)
def test_generated_overrides_pass_or_stop_in_one_line(hydra_config, values):
    message, peak = _measured(_check, [*BASE, *values], hydra_config)
    _assert_one_line(message)
    assert peak < CHECK_MEMORY_MB, (peak, values)
    assert not hydra_config.exists()  # checking writes nothing


# ------------------------------------------------------------ the real command
@pytest.fixture(scope="module")
def model(tmp_path_factory):
    cwd = tmp_path_factory.mktemp("model")
    out = run_affexp(["debug=kinematic", "stages=[collect,learn]", "recording.enabled=false"], cwd)
    assert out.returncode == 0, out.stderr[-3000:]
    return next((cwd / "cache" / "learn").glob("*/model.affexp"))


@st.composite
def cli_cases(draw: Any) -> tuple[bytes, list[Any] | None, list[str]]:
    """A scenario file (with its scenarios if it must run) and extra overrides."""
    if draw(st.booleans()):
        data = draw(scenarios(valid=True))
        extra = draw(st.sampled_from([[], ["planner.max_depth=2"], ["seed=3"]]))
        return yaml.safe_dump({"scenarios": data}).encode(), data, extra
    _, content = draw(scenario_files())
    extra = draw(st.sampled_from([[], ["collect.settings=1000000000000"], ["goal=../x"], ["planner.max_depth=0"]]))
    return content, None, extra


@settings(max_examples=3, deadline=None, database=None, derandomize=True, phases=NO_SHRINK,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(cli_cases())
def test_the_command_runs_with_a_results_line_per_scenario_or_stops_in_one_line(model, tmp_path_factory, case):
    content, valid, extra = case
    cwd = tmp_path_factory.mktemp("cli")
    scen = cwd / "scen.yaml"
    scen.write_bytes(content)
    out = run_affexp(["debug=kinematic", "stages=[execute]", f"inputs.model={model}", "recording.enabled=false",
                     f"execute.scenarios={scen}", *extra], cwd, timeout=300)
    assert out.peak_mb < MEMORY_LIMIT_MB, out.peak_mb
    assert "Traceback" not in out.stderr, out.stderr[-3000:]
    if out.returncode == 0:
        results = next(ln.split(": ", 1)[1] for ln in out.stdout.splitlines() if ln.startswith("results: "))
        lines = Path(results).read_text().splitlines()
        parsed = yaml.safe_load(content)
        assert len(lines) == len(parsed["scenarios"] if isinstance(parsed, dict) else parsed)
        assert [json.loads(ln)["name"] for ln in lines] == [s["name"] for s in parsed["scenarios"]]
    else:
        assert out.returncode == 2, out.stderr[-3000:]
        one_line_error(out)
    if valid is not None:
        assert out.returncode == 0, out.stderr[-3000:]
