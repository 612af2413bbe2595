"""The scene benchmark: witnesses that really work, negatives that cannot, a fixed seeded set."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from affexp import registry
from affexp.benchmark.generate import generate_benchmark, load_benchmark
from affexp.benchmark.summary import goal_metrics, wilson
from affexp.execution.goal_files import GoalConfigs
from affexp.execution.outcomes import Execution, SuccessCriteria, judge
from affexp.execution.scenarios import Scenario
from affexp.simulators.spec import RobotSpec
from affexp.types import Scene

EXECUTE = Path(__file__).resolve().parents[2] / "conf" / "execute" / "default.yaml"
SIM = {"name": "kinematic", "scanner": {"rows": 90, "cols": 90}}
FEATURES = {"name": "range_grid"}


def params(**changes: object) -> dict:
    cfg = OmegaConf.to_container(OmegaConf.load(EXECUTE))
    p = dict(cfg["generators"]["benchmark"])
    p.update(positives=3, negatives=2)
    p.update(changes)
    return p


@pytest.fixture(scope="module")
def generated() -> list[dict]:
    scenarios, _ = generate_benchmark(params(), SIM, FEATURES)
    return scenarios


def test_every_positive_witness_reaches_its_goal_by_ground_truth(generated: list[dict]) -> None:
    sim = registry.build("simulator", SIM)
    goals = GoalConfigs()
    robot = RobotSpec()
    positives = [s for s in generated if s["meta"]["benchmark"]["kind"] == "positive"]
    assert {s["goal"] for s in positives} == {"advance", "approach", "lift", "stack"}
    for s in positives:
        witness = s["meta"]["benchmark"]["witness"]
        assert 1 <= len(witness) <= 5 and s["expect_plan"] is True
        start = sim.reset(Scene.from_dict(s["scene"]), seed=0)
        after = [sim.act(a) for a in witness]
        criteria = SuccessCriteria.from_config(goals.get(s["goal"])["success"], s["goal"])
        assert judge(criteria, Execution(start, tuple(witness), tuple(after)), robot).success, s["name"]
        assert not judge(criteria, Execution(start, (), ()), robot).success, f"{s['name']} holds at the start"


def test_negatives_lack_what_their_goal_physically_needs(generated: list[dict]) -> None:
    negatives = [Scenario.from_dict(s) for s in generated if s["meta"]["benchmark"]["kind"] == "negative"]
    assert {s.goal for s in negatives} == {"approach", "lift", "stack"}   # advance has none
    for s in negatives:
        assert s.expect_plan is False
        boxes = [o for o in s.scene.objects if o.shape == "box"] + ([s.scene.crane_load] if s.scene.crane_load else [])
        if s.goal == "lift":
            assert not [o for o in s.scene.objects if o.shape == "box"], s.name
        elif s.goal == "stack":
            assert len(boxes) <= 1, s.name
        else:   # five actions bring the front at most 2.0 m + a 0.35 m gap from the start
            assert s.scene.crane_load is None, s.name   # a dropped load lands in reach
            assert all(math.hypot(*o.position) - o.footprint_radius > 0.225 + 2.0 + 0.35 for o in s.scene.objects)


def test_a_negative_that_one_action_solves_is_rejected() -> None:
    """An empty scene with a loaded crane looks like "nothing to approach", but dropping the
    load puts a box right in front: the probes find that in the simulator."""
    from affexp.benchmark.generate import PROBES
    from affexp.benchmark.verify import Verifier
    from affexp.planning.goals import Goal

    sim = registry.build("simulator", SIM)
    sim.reset(Scene(), seed=0)
    extractor = registry.build("features", FEATURES).fit([sim.observe()])
    cfg = GoalConfigs().get("approach")
    goal = Goal.from_config(cfg, extractor.layout_)
    verifier = Verifier(sim, extractor, goal, SuccessCriteria.from_config(cfg["success"], "approach"), RobotSpec())
    load = Scene.from_dict({"objects": [], "crane_load": {
        "shape": "box", "size": [0.14, 0.14, 0.15], "position": [0.0, 0.0], "mass": 5.0}})
    verdict = verifier.check_negative(load, PROBES)
    assert not verdict.ok and verdict.reason == "drop reaches the goal"
    assert verifier.check_negative(Scene(()), PROBES).ok


def test_the_set_is_a_function_of_its_seed(generated: list[dict]) -> None:
    again, _ = generate_benchmark(params(goals=["lift"]), SIM, FEATURES)
    assert again == [s for s in generated if s["goal"] == "lift"]
    other, _ = generate_benchmark(params(goals=["lift"], seed=7), SIM, FEATURES)
    assert [s["scene"] for s in other] != [s["scene"] for s in again]


def test_the_benchmark_is_generated_once_then_read_from_the_cache(tmp_path) -> None:
    p = params(goals=["approach"], positives=2, negatives=1)
    first = load_benchmark(p, SIM, FEATURES, tmp_path)
    files = list((tmp_path / "benchmark").glob("*/scenarios.yaml"))
    assert len(files) == 1 and len(first) == 3
    stamp = files[0].stat().st_mtime_ns
    assert [s.to_dict() for s in load_benchmark(p, SIM, FEATURES, tmp_path)] == [s.to_dict() for s in first]
    assert files[0].stat().st_mtime_ns == stamp


def test_wilson_interval_matches_known_values() -> None:
    lo, hi = wilson(45, 50)
    assert lo == pytest.approx(0.7864, abs=1e-3) and hi == pytest.approx(0.9565, abs=1e-3)
    assert all(math.isnan(v) for v in wilson(0, 0))
    assert wilson(0, 10)[0] == 0.0 and wilson(10, 10)[1] == pytest.approx(1.0)


def _line(kind: str, found: bool, success: bool | None, plan: list[str], witness: int,
          detections: bool = False) -> dict:
    return {"goal": "lift", "meta": {"benchmark": {"kind": kind, "witness_length": witness}},
            "plan_found": found, "plan": plan, "executed": found, "success": success, "without_replan": None,
            "detections": [{}] if detections else [], "nodes_expanded": 10, "timings": {"plan_s": 0.5},
            "noop_steps": []}


def test_goal_metrics_count_what_they_say() -> None:
    rows = [
        _line("positive", True, True, ["move-forward", "lift"], 2),
        _line("positive", True, False, ["lift"], 2, detections=True),
        _line("positive", False, None, [], 3),
        _line("positive", True, True, ["turn-left", "move-forward", "move-forward", "lift"], 3, detections=True),
        _line("negative", True, False, ["lift"], 0),
        _line("negative", False, None, [], 0),
    ]
    m = goal_metrics(rows)
    assert m["positives"] == 4 and m["negatives"] == 2
    assert m["success"] == 0.5 and m["false_plans"] == 0.5
    assert m["extra_steps"] == 0.0          # +0, -1, +1
    assert m["monitor_precision"] == pytest.approx(1 / 2) and m["monitor_recall"] == pytest.approx(1 / 2)


def _job(root: Path, name: str, method: str, seed: int, scene_set: int, rows: list[dict],
         ablation: str | None = None, extra: tuple[str, ...] = ()) -> Path:
    import json

    import yaml

    job = root / name
    (job / ".hydra").mkdir(parents=True)
    cfg = {"seed": seed, "method": {"name": method}, "ablation": {"name": ablation} if ablation else None,
           "execute": {"generators": {"benchmark": {"seed": scene_set}}}}
    (job / ".hydra" / "config.yaml").write_text(yaml.safe_dump(cfg))
    overrides = [f"seed={seed}", f"method={method}", "experiment=heldout", *extra]
    (job / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump(overrides))
    from affexp.execution.results import ADDED_FIELDS, FIELDS

    full = [{**{f: None for f in (*FIELDS, *ADDED_FIELDS)}, "schema": 1, **r} for r in rows]
    (job / "results.jsonl").write_text("".join(json.dumps(r) + "\n" for r in full))
    return job


def test_the_report_pools_seeds_per_method_and_scene_set(tmp_path: Path, capsys) -> None:
    from affexp.benchmark.report import main

    good = [_line("positive", True, True, ["lift"], 1), _line("negative", False, None, [], 0)]
    bad = [_line("positive", False, None, [], 1), _line("negative", True, False, ["lift"], 0)]
    _job(tmp_path, "a0", "affexp", 0, 4242, good)
    _job(tmp_path, "a1", "affexp", 1, 4242, bad)
    _job(tmp_path, "t0", "thesis", 0, 4242, bad, ablation="sampler")
    _job(tmp_path, "t1", "thesis", 0, 2027, good, extra=("planner.max_depth=4",))
    assert main([str(tmp_path)]) == 0
    out = capsys.readouterr().out.split("**positives whose goal object starts in the scanner's field**")[0]
    rows = [line for line in out.splitlines() if line.startswith("| ") and "method" not in line]
    by_label = {r.split(" | ")[0][2:]: r for r in rows}
    assert set(by_label) == {"affexp (set 4242)", "thesis+sampler (set 4242)",
                             "thesis planner.max_depth=4 (set 2027)"}
    assert "| 2 | 50 % (" in by_label["affexp (set 4242)"]          # one of two positives over two seeds
    assert "| 1 | 0 % (" in by_label["thesis+sampler (set 4242)"]
    assert main([str(tmp_path / "missing")]) == 2


def _box(x: float, y: float, side: float = 0.16) -> dict:
    return {"shape": "box", "size": [side, side, 0.12], "position": [x, y], "yaw": 0.0, "mass": 6.0}


def test_the_goal_object_is_in_view_when_part_of_it_is_within_the_scanner_s_field() -> None:
    from affexp.benchmark.view import goal_object_in_view
    from affexp.simulators.spec import ScannerSpec

    # the scanner sits at x = 0.20 m and sees +-90 deg: a box centred 5 cm behind its plane
    # still shows its front half (half diagonal 11.3 cm), one 15 cm behind does not
    assert goal_object_in_view({"objects": [_box(0.6, 0.3)]}) is True
    assert goal_object_in_view({"objects": [_box(0.15, 0.4)]}) is True
    assert goal_object_in_view({"objects": [_box(0.05, 0.4)]}) is False
    assert goal_object_in_view({"objects": [_box(-0.5, 0.0)]}) is False
    # a narrower field (+-30 deg) loses the box at 45 deg
    narrow = ScannerSpec(azimuth_left_deg=30.0, azimuth_right_deg=-30.0)
    assert goal_object_in_view({"objects": [_box(0.7, 0.5)]}, narrow) is False
    # only distractors (advance on a clear floor), or no scene: nothing to tell
    assert goal_object_in_view({"objects": [_box(0.6, 0.3)]}, distractors=1) is None
    assert goal_object_in_view(None) is None
    # a simulator's scanner config may carry keys of its own; only the geometry is read
    spec = ScannerSpec.geometry_of({"backend": "dart", "ray_detector": "dart", "azimuth_left_deg": 30.0})
    assert spec.azimuth_left_deg == 30.0 and spec.origin == ScannerSpec().origin


def test_the_report_splits_positives_by_whether_the_goal_object_starts_in_view(tmp_path: Path, capsys) -> None:
    from affexp.benchmark.report import main

    def seen(line: dict, x: float) -> dict:
        return {**line, "scene": {"objects": [_box(x, 0.3)], "crane_load": None}}

    rows = [seen(_line("positive", True, True, ["lift"], 1), 0.6), seen(_line("positive", False, None, [], 1), 0.6),
            seen(_line("positive", False, None, [], 2), -0.3), _line("negative", False, None, [], 0)]
    job = _job(tmp_path, "a0", "affexp", 0, 4242, rows)
    # the job's simulator has scanner keys of its own (the DART plugin's backend): not geometry
    import yaml

    cfg = yaml.safe_load((job / ".hydra" / "config.yaml").read_text())
    cfg["simulator"] = {"name": "dart", "scanner": {"backend": "dart", "ray_detector": "dart", "rows": 180}}
    (job / ".hydra" / "config.yaml").write_text(yaml.safe_dump(cfg))
    assert main([str(tmp_path)]) == 0
    table = capsys.readouterr().out.split("**positives whose goal object starts in the scanner's field**")[1]
    assert "| affexp (set 4242) | lift | 2 of 3 | 50 % | 0 % |" in table
