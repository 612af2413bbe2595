"""Ground-truth success per goal, on hand-built ground truths with known answers."""

from __future__ import annotations

import math

import pytest

from affexp.errors import ConfigError
from affexp.execution.outcomes import Execution, SuccessCriteria, judge, surface_gap
from affexp.types import GroundTruth, ObjectState

IDENTITY = (1.0, 0.0, 0.0, 0.0)


def box(x: float, y: float, z: float = 0.075, s: float = 0.15) -> ObjectState:
    return ObjectState("box", (s, s, s), (x, y, z), IDENTITY)


def sphere(x: float, y: float, d: float = 0.2) -> ObjectState:
    return ObjectState("sphere", (d,), (x, y, d / 2), IDENTITY)


def gt(x: float = 0.0, y: float = 0.0, yaw: float = 0.0, objects=(), held=None, touched=False,
       unstable=False) -> GroundTruth:
    return GroundTruth((x, y, yaw), tuple(objects), held=held, touched=touched, unstable=unstable,
                       unstable_reason="nan" if unstable else "")


def crit(goal: str, **params) -> SuccessCriteria:
    return SuccessCriteria.from_config(params, goal)


def test_advance_two_free_moves_succeed():
    ex = Execution(gt(), ("move-forward", "move-forward"), (gt(0.40), gt(0.80)))
    out = judge(crit("advance", min_forward_displacement=0.7, max_heading_change_deg=10), ex)
    assert out.success
    assert out.measures["distance"] == pytest.approx(0.80)
    assert out.measures["forward"] == pytest.approx(0.80)
    assert not out.measures["blocked"]


def test_advance_blocked_move_fails_even_if_distance_reached():
    ex = Execution(gt(), ("move-forward", "move-forward", "move-forward"), (gt(0.40), gt(0.42), gt(0.82)))
    out = judge(crit("advance", min_forward_displacement=0.7), ex)
    assert not out.success
    assert out.measures["blocked_steps"] == [1]


def test_advance_heading_change_fails():
    yaw = math.radians(45)
    ex = Execution(gt(), ("turn-left", "move-forward", "move-forward"),
                   (gt(yaw=yaw), gt(0.28, 0.28, yaw), gt(0.57, 0.57, yaw)))
    out = judge(crit("advance", min_forward_displacement=0.5, max_heading_change_deg=10), ex)
    assert not out.success and "heading" in out.reason
    assert out.measures["heading_change_deg"] == pytest.approx(45.0)
    assert out.measures["forward"] == pytest.approx(0.57)
    assert out.measures["distance"] == pytest.approx(math.hypot(0.57, 0.57), abs=1e-6)


def test_advance_detour_with_compensating_turn_succeeds():
    yaw = math.radians(45)
    ex = Execution(gt(), ("turn-left", "move-forward", "turn-right", "move-forward"),
                   (gt(yaw=yaw), gt(0.283, 0.283, yaw), gt(0.283, 0.283, 0.0), gt(0.683, 0.283, 0.0)))
    out = judge(crit("advance", min_forward_displacement=0.6, max_heading_change_deg=10), ex)
    assert out.success, out.reason
    assert out.measures["distance"] == pytest.approx(0.40 + 0.40, abs=1e-3)
    assert not judge(crit("advance", min_forward_displacement=0.7), ex).success


def test_advance_too_short_fails():
    ex = Execution(gt(), ("move-forward",), (gt(0.40),))
    assert not judge(crit("advance", min_forward_displacement=0.7), ex).success


def test_unstable_physics_is_never_success():
    ex = Execution(gt(), ("move-forward", "move-forward"), (gt(0.40), gt(0.80, unstable=True)))
    out = judge(crit("advance", min_forward_displacement=0.7), ex)
    assert not out.success
    assert "unstable" in out.reason


def test_approach_distance_and_bearing():
    # robot front face at x = 0.225; the box's near face at 0.40 - 0.075 = 0.325: a 10 cm gap
    near = Execution(gt(objects=[box(0.40, 0.0)]), (), ())
    out = judge(crit("approach", max_object_gap=0.15, max_bearing_deg=20), near)
    assert out.success
    assert out.measures["distance"] == pytest.approx(0.10)
    assert out.measures["bearing_deg"] == pytest.approx(0.0)
    far = Execution(gt(objects=[box(1.0, 0.0)]), (), ())
    assert not judge(crit("approach", max_object_gap=0.15, max_bearing_deg=20), far).success
    side = Execution(gt(objects=[box(0.35, 0.30)]), (), ())
    out = judge(crit("approach", max_object_gap=0.5, max_bearing_deg=20), side)
    assert not out.success
    assert out.measures["bearing_deg"] == pytest.approx(math.degrees(math.atan2(0.30, 0.35)))


def test_approach_uses_the_final_robot_pose():
    yaw = math.radians(90)  # facing +y: the front face is at y = 0.225
    ex = Execution(gt(), ("turn-left",), (gt(yaw=yaw, objects=[sphere(0.0, 0.45)]),))
    out = judge(crit("approach", max_object_gap=0.15, max_bearing_deg=10), ex)
    assert out.success
    assert out.measures["distance"] == pytest.approx(0.45 - 0.225 - 0.10)


def test_lift_needs_a_held_box():
    assert judge(crit("lift"), Execution(gt(), ("lift",), (gt(objects=[box(0.3, 0, 0.5)], held=0),))).success
    assert not judge(crit("lift"), Execution(gt(), ("lift",), (gt(objects=[box(0.3, 0)]),))).success
    held_sphere = Execution(gt(), ("lift",), (gt(objects=[sphere(0.3, 0)], held=0),))
    assert not judge(crit("lift", shapes=["box"]), held_sphere).success
    empty = Execution(gt(), ("lift",), (gt(objects=[sphere(0.3, 0)]),))
    assert judge(crit("lift", holding=False), empty).success


def test_stack_box_resting_on_box():
    lower, upper = box(0.33, 0.0), box(0.34, 0.01, z=0.15 + 0.075)
    assert judge(crit("stack", z_tolerance=0.02), Execution(gt(), ("drop",), (gt(objects=[lower, upper]),))).success


def test_stack_fails_when_beside_held_or_floating():
    lower = box(0.33, 0.0)
    beside = box(0.60, 0.0)
    assert not judge(crit("stack"), Execution(gt(), ("drop",), (gt(objects=[lower, beside]),))).success
    hanging = box(0.33, 0.0, z=0.15 + 0.075)
    held = Execution(gt(), ("drop",), (gt(objects=[lower, hanging], held=1),))
    assert not judge(crit("stack"), held).success
    floating = box(0.33, 0.0, z=0.50)
    assert not judge(crit("stack", z_tolerance=0.02),
                     Execution(gt(), ("drop",), (gt(objects=[lower, floating]),))).success
    assert judge(crit("stack", stacked=False), Execution(gt(), ("drop",), (gt(objects=[lower, beside]),))).success


def test_surface_gap_of_a_rotated_box():
    o = ObjectState("box", (0.2, 0.1, 0.1), (0.0, 0.0, 0.05), (math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)))
    # rotated 90 deg: the 0.2 m extent now lies along y
    assert surface_gap((0.0, 0.5), o) == pytest.approx(0.4)
    assert surface_gap((0.5, 0.0), o) == pytest.approx(0.45)


def test_criteria_config_errors_are_one_line():
    with pytest.raises(ConfigError, match="unknown success.criterion"):
        SuccessCriteria.from_config({"criterion": "fly"}, "advance")
    with pytest.raises(ConfigError, match="unknown success key"):
        SuccessCriteria.from_config({"min_distance": 1.0}, "advance")
    assert SuccessCriteria.from_config(None, "advance") is None
    c = SuccessCriteria.from_config({"criterion": "lift"}, "my_goal")
    assert c.criterion == "lift" and c.params["shapes"] == ["box"]


def test_advance_path_length_counts_a_detour_but_not_a_short_trip():
    yaw = math.radians(45)
    d = 0.4 / math.sqrt(2)
    poses = [gt(yaw=yaw)] + [gt(d * k, d * k, yaw) for k in (1, 2, 3)] + [gt(3 * d, 3 * d, 0.0)]
    ex = Execution(gt(), ("turn-left", "move-forward", "move-forward", "move-forward", "turn-right"), tuple(poses))
    detour = judge(crit("advance", min_distance_travelled=1.0, min_forward_displacement=0.5), ex)
    assert detour.success, detour.reason
    assert detour.measures["distance"] == pytest.approx(1.2, abs=1e-6)
    assert detour.measures["forward"] == pytest.approx(3 * d)
    short = Execution(gt(), ("move-forward", "move-forward"), (gt(0.40), gt(0.80)))
    out = judge(crit("advance", min_distance_travelled=1.0, min_forward_displacement=0.5), short)
    assert not out.success and "travelled 0.80 m" in out.reason
