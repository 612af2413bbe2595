"""The setting sampler: seeded, within its configured ranges, and resampled on rejection."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from affexp.collection.interaction import Timings, build_setting, interact
from affexp.collection.sampler import SamplerConfig, sample_scene, setting_streams
from affexp.errors import ConfigError
from affexp.types import GroundTruth, Observation, Scene

DEFAULT = Path(__file__).parents[2] / "conf" / "collect" / "sampler" / "single_object.yaml"


def sampler_node(**changes: object) -> dict:
    node = yaml.safe_load(DEFAULT.read_text())
    node.update(changes)
    return node


@pytest.fixture(scope="module")
def cfg() -> SamplerConfig:
    return SamplerConfig.from_config(sampler_node())


def scenes(cfg: SamplerConfig, n: int, seed: int = 0) -> list[Scene]:
    return [sample_scene(setting_streams(seed, i)[0], cfg) for i in range(n)]


def test_a_setting_depends_only_on_seed_and_index(cfg: SamplerConfig) -> None:
    a = scenes(cfg, 20)
    b = [sample_scene(setting_streams(0, i)[0], cfg) for i in reversed(range(20))][::-1]
    assert [s.to_json() for s in a] == [s.to_json() for s in b]
    assert len({s.to_json() for s in a}) == 20
    assert scenes(cfg, 5, seed=1)[0].to_json() != a[0].to_json()
    assert setting_streams(0, 3)[1] == setting_streams(0, 3)[1] != setting_streams(0, 4)[1]
    assert 0 <= setting_streams(7, 9)[1] < 2**31


def test_objects_follow_the_configured_shares_and_ranges(cfg: SamplerConfig) -> None:
    sample = scenes(cfg, 3000)
    empty = sum(not s.objects for s in sample) / len(sample)
    boxes = [s.objects[0] for s in sample if s.objects and s.objects[0].shape == "box"]
    spheres = [s.objects[0] for s in sample if s.objects and s.objects[0].shape == "sphere"]
    loaded = [s.crane_load for s in sample if s.crane_load is not None]
    assert abs(empty - cfg.p_empty) < 0.03
    assert abs(len(boxes) / len(sample) - cfg.p_box) < 0.04
    assert abs(len(loaded) / len(sample) - cfg.p_crane_loaded) < 0.04
    assert all(len(s.objects) <= 1 for s in sample)

    zone = cfg.magnet_zone
    in_zone = [b for b in boxes if zone.x[0] <= b.position[0] <= zone.x[1] and zone.y[0] <= b.position[1] <= zone.y[1]]
    # the zone is a sliver of the area, so almost all its boxes were put there on purpose
    assert abs(len(in_zone) / len(boxes) - cfg.p_under_magnet) < 0.05
    for b in boxes:
        assert all(lo <= v <= hi for v, (lo, hi) in zip(b.size, cfg.box_size))
        assert cfg.box_mass[0] <= b.mass <= cfg.box_mass[1]
        assert math.radians(cfg.area.yaw_deg[0]) <= b.yaw <= math.radians(cfg.area.yaw_deg[1])
    for s in spheres:
        assert cfg.area.x[0] <= s.position[0] <= cfg.area.x[1] and cfg.area.y[0] <= s.position[1] <= cfg.area.y[1]
        assert cfg.sphere_diameter[0] <= s.size[0] <= cfg.sphere_diameter[1]
    assert all(load.shape == "box" and load.yaw == 0.0 for load in loaded)
    # the area is the thesis' 1.2 m square in front of the robot
    assert cfg.area.x[1] - cfg.area.x[0] == pytest.approx(1.2) and cfg.area.y[1] - cfg.area.y[0] == pytest.approx(1.2)


@pytest.mark.parametrize("changes, message", [
    ({"p_box": 0.9}, "must be 1"),
    ({"p_crane_loaded": 1.5}, "p_crane_loaded"),
    ({"colour": "red"}, "unknown key"),
    ({"area": {"x": [1.0, 0.5], "y": [0, 1], "yaw_deg": [0, 0]}}, "area.x"),
    ({"box": {"size": {"x": [0, 0.1], "y": [0.1, 0.2], "z": [0.1, 0.2]}, "mass": [1, 2]}}, "box.size.x"),
])
def test_bad_sampler_config_is_a_one_line_error(changes: dict, message: str) -> None:
    with pytest.raises(ConfigError, match=message) as info:
        SamplerConfig.from_config(sampler_node(**changes))
    assert "\n" not in str(info.value)


class RejectingSimulator:
    """Rejects its first ``rejections`` scenes, like a simulator refusing an overlap."""

    actions = ("move-forward",)

    def __init__(self, rejections: int):
        self.rejections = rejections
        self.seen: list[Scene] = []

    def reset(self, scene: Scene, seed: int = 0) -> None:
        self.seen.append(scene)
        if len(self.seen) <= self.rejections:
            raise ConfigError("object 0 overlaps the robot")


def test_rejected_scenes_are_resampled_deterministically(cfg: SamplerConfig) -> None:
    sim = RejectingSimulator(rejections=3)
    scene, sim_seed, resamples = build_setting(sim, cfg, seed=0, index=5, timings=Timings())
    assert resamples == 3 and scene is sim.seen[-1] and len(sim.seen) == 4
    assert len({s.to_json() for s in sim.seen}) == 4
    again = RejectingSimulator(rejections=3)
    assert build_setting(again, cfg, seed=0, index=5, timings=Timings())[0].to_json() == scene.to_json()
    assert sim_seed == setting_streams(0, 5)[1]


def test_endless_rejection_is_a_config_error() -> None:
    cfg = SamplerConfig.from_config(sampler_node(max_resample=4))
    sim = RejectingSimulator(rejections=10**6)
    with pytest.raises(ConfigError, match="rejected 5 sampled scenes .*overlaps the robot"):
        build_setting(sim, cfg, seed=0, index=0, timings=Timings())
    assert len(sim.seen) == 5


def test_sampled_scenes_round_trip_through_their_dict(cfg: SamplerConfig) -> None:
    for s in scenes(cfg, 50):
        assert Scene.from_dict(s.to_dict()) == s
    assert np.isfinite([o.mass for s in scenes(cfg, 50) for o in s.objects]).all()


class WobblySimulator:
    """Accepts every scene; ``lift`` blows up, the other actions change the tension."""

    actions = ("move-forward", "lift", "drop")

    def __init__(self) -> None:
        self.tension = 0.0
        self.restores = 0

    def reset(self, scene: Scene, seed: int = 0) -> None:
        self.tension = 0.0

    def save_state(self) -> float:
        return self.tension

    def restore_state(self, state: float) -> None:
        self.tension = state
        self.restores += 1

    def act(self, action: str) -> GroundTruth:
        self.tension += 1.0 + self.actions.index(action)
        return GroundTruth((0.0, 0.0, 0.0), (), unstable=action == "lift",
                           unstable_reason="velocity exploded" if action == "lift" else "")

    def observe(self) -> Observation:
        return Observation(np.full((2, 2), 8.0), np.zeros(2), np.zeros(2), 8.0, 0.0, 0.0, self.tension)


def test_unstable_instances_are_dropped_and_every_action_starts_from_the_same_state(cfg: SamplerConfig) -> None:
    sim = WobblySimulator()
    raw = interact(sim, cfg, seed=0, index=2, actions=sim.actions, timings=Timings())
    assert [a for a, _, _ in raw.afters] == ["move-forward", "drop"]
    assert raw.dropped == [{"action": "lift", "reason": "velocity exploded"}]
    assert [obs.tension for _, obs, _ in raw.afters] == [1.0, 3.0]  # each from tension 0, not accumulated
    assert sim.restores == 3 and raw.before.tension == 0.0
    assert raw.before.ranges.dtype == np.float32  # stored form


# ------------------------------------------------------------- collect/sampler=coverage
COVERAGE = DEFAULT.parent / "coverage.yaml"


def coverage(**changes: object):
    from affexp.collection.sampler import build_sampler

    node = yaml.safe_load(COVERAGE.read_text())
    node.update(changes)
    return build_sampler(node)


def test_samplers_are_built_by_name_and_unknown_keys_are_one_line_errors() -> None:
    from affexp.collection.coverage import CoverageSampler
    from affexp.collection.sampler import build_sampler

    assert isinstance(coverage(), CoverageSampler)
    assert isinstance(build_sampler(sampler_node()), SamplerConfig)     # no name: the thesis' sampler
    with pytest.raises(ConfigError, match="unknown sampler 'nope'; available: coverage, single_object"):
        build_sampler({**sampler_node(), "name": "nope"})
    with pytest.raises(ConfigError, match="shares must be >= 0 and sum to 1"):
        coverage(placement={"area": 0.5, "magnet": 0.5, "one_action": 0.5})


def test_coverage_settings_are_seeded_and_put_objects_where_the_magnet_meets_them() -> None:
    from affexp.simulators.spec import RobotSpec

    s = coverage()
    a = [s.sample(setting_streams(0, i)[0]) for i in range(400)]
    assert [x.to_json() for x in a[:20]] == [s.sample(setting_streams(0, i)[0]).to_json() for i in range(20)]
    robot = RobotSpec()
    magnet = coverage(placement={"area": 0.0, "magnet": 1.0, "one_action": 0.0}, n_objects={"none": 0, "one": 1, "two": 0})
    under = [magnet.sample(setting_streams(0, i)[0]).objects[0] for i in range(200)]
    assert {o.shape for o in under} == {"box", "sphere"}      # lift meets boxes and balls under the magnet
    for o in under:   # the magnet's axis (x = 0.325, y = 0) is over the object; its near side clears the body
        half = o.size[0] / 2 if o.shape == "sphere" else \
            0.5 * (o.size[0] * abs(math.cos(o.yaw)) + o.size[1] * abs(math.sin(o.yaw)))
        assert o.position[0] - half >= robot.length / 2 + 0.01 - 1e-9
        assert o.position[0] - half < robot.magnet_x - 0.02 and abs(o.position[1]) <= 0.015
    counts = [len(x.objects) for x in a]
    assert 0.2 < counts.count(2) / len(a) < 0.4 and counts.count(0) < 0.15 * len(a)
    loaded = [x for x in a if x.crane_load is not None]
    assert 0.2 < len(loaded) / len(a) < 0.4
    stacks = [x for x in loaded if x.objects and x.objects[0].shape == "box" and math.hypot(*x.objects[0].position) < 0.45]
    assert len(stacks) >= 0.15 * len(loaded)                  # drop meets a box under the magnet


# ------------------------------------------------- sequence behaviours (collect.sampler.sequences)
SEQUENCES = ["turn-left+move-forward", "move-forward+move-forward"]


def test_without_sequences_the_coverage_draws_are_unchanged_and_bad_names_are_one_line_errors() -> None:
    plain, empty = coverage(), coverage(sequences=[])
    assert [plain.sample(setting_streams(3, i)[0]).to_json() for i in range(50)] == \
        [empty.sample(setting_streams(3, i)[0]).to_json() for i in range(50)]
    for bad, message in [(["lift+fly"], "must be two or more of move-forward, turn-left, turn-right, lift, drop"),
                         (["move-forward"], "must be two or more of"),
                         (["turn-left+move-forward"] * 2, "lists 'turn-left\\+move-forward' twice"),
                         ("turn-left+move-forward", "must be a list of sequences")]:
        with pytest.raises(ConfigError, match=message):
            coverage(sequences=bad)


def test_a_sequence_is_tried_in_every_setting_and_brings_its_placed_box_under_the_magnet() -> None:
    """The one_action placement for a sequence puts the box where running the whole sequence
    leaves it under the magnet: lifting after the sequence lifts it, in the kinematic world."""
    from affexp.simulators.behaviours import perform
    from affexp.simulators.kinematic import KinematicSimulator

    s = coverage(sequences=SEQUENCES, placement={"area": 0.0, "magnet": 0.0, "one_action": 1.0},
                 n_objects={"none": 0, "one": 1, "two": 0}, p_box=1.0, p_crane_loaded=0.0)
    sim = KinematicSimulator(scanner={"rows": 10, "cols": 10})
    lifted = {name: [] for name in ("move-forward", "turn-left", "turn-right", *SEQUENCES)}
    for i in range(60):
        out = interact(sim, s, 0, i, ("move-forward", *SEQUENCES), Timings())
        assert [a for a, _, _ in out.afters] == ["move-forward", *SEQUENCES]
        for name in lifted:
            sim.reset(out.scene)
            perform(sim, name)
            lifted[name].append(perform(sim, "lift").held is not None)
    # each box was placed for one of the starts (a box placed for a bare turn overlaps the
    # body at the start and is drawn again, so few remain): that start lifts it
    counts = {k: sum(v) for k, v in lifted.items()}
    assert counts["move-forward"] >= 10 and all(counts[q] >= 10 for q in SEQUENCES), counts
    assert sum(counts.values()) >= 55, counts


def test_a_sequence_that_ends_in_a_lift_is_placed_where_its_move_ends() -> None:
    """``move-forward+lift``: the box placed for it is one move from the magnet, so running
    the sequence lifts it (kinematic world); lift alone at the start does not reach it."""
    from affexp.simulators.behaviours import perform
    from affexp.simulators.kinematic import KinematicSimulator

    s = coverage(sequences=["move-forward+lift"], placement={"area": 0.0, "magnet": 0.0, "one_action": 1.0},
                 n_objects={"none": 0, "one": 1, "two": 0}, p_box=1.0, p_crane_loaded=0.0)
    sim = KinematicSimulator(scanner={"rows": 10, "cols": 10})
    lifted = started = 0
    for i in range(40):
        out = interact(sim, s, 0, i, ("move-forward+lift",), Timings())
        assert [a for a, _, _ in out.afters] == ["move-forward+lift"]
        sim.reset(out.scene)
        started += perform(sim, "lift").held is not None
        sim.reset(out.scene)
        lifted += perform(sim, "move-forward+lift").held is not None
    assert lifted >= 15 and started == 0, (lifted, started)


# ------------------------------------------ collect.sampler.turn_clearance (objects for a turn)
def _box_corners(o) -> list[tuple[float, float]]:
    c, s = math.cos(o.yaw), math.sin(o.yaw)
    return [(o.position[0] + c * dx - s * dy, o.position[1] + s * dx + c * dy)
            for dx in (-o.size[0] / 2, o.size[0] / 2) for dy in (-o.size[1] / 2, o.size[1] / 2)]


def _distance_from_origin(o) -> float:
    """Distance from the robot's centre (the origin) to the box's footprint."""
    from affexp.simulators.kinematic_geometry import point_rect_distance

    return point_rect_distance(np.zeros(2), np.asarray(o.position[:2]), np.asarray(o.size[:2]) / 2, o.yaw)


def test_clear_of_circle_is_the_nearest_distance_that_keeps_the_footprint_out() -> None:
    from affexp.simulators import placement
    from affexp.types import SceneObject

    assert placement.clear_of_circle(0.3, 0.05) == pytest.approx(0.35)            # a sphere
    for hx, hy, yaw in [(0.06, 0.06, 0.0), (0.10, 0.06, 0.5), (0.07, 0.09, -0.4)]:
        c = placement.clear_of_circle(0.3, hx, hy, yaw)
        def nearest(centre: float) -> float:   # densely sampled edges of the turned box
            box = SceneObject("box", (2 * hx, 2 * hy, 0.1), (centre, 0.0), yaw=yaw)
            pts = _box_corners(box)
            edge = [(a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]))
                    for a, b in zip(pts, [pts[1], pts[3], pts[0], pts[2]]) for t in np.linspace(0, 1, 201)]
            return min(math.hypot(*p) for p in edge + pts)
        assert nearest(c) >= 0.3 - 1e-4 and nearest(c - 0.002) < 0.3, (hx, hy, yaw)


def test_turn_clearance_keeps_boxes_placed_for_a_turn_off_the_swept_circle_and_turning_then_lifting_lifts_them() -> None:
    """Boxes placed for a bare turn stand clear of the circle the body's corners sweep (so no
    setting is drawn again for them) and, in the kinematic world, the turn brings each under
    the magnet; the default keeps the old draws exactly."""
    from affexp.simulators import placement
    from affexp.simulators.behaviours import perform
    from affexp.simulators.kinematic import KinematicSimulator
    from affexp.simulators.spec import RobotSpec

    only = dict(placement={"area": 0.0, "magnet": 0.0, "one_action": 1.0}, n_objects={"none": 0, "one": 1, "two": 0},
                p_box=1.0, p_crane_loaded=0.0)
    assert [coverage(**only).sample(setting_streams(5, i)[0]).to_json() for i in range(40)] == \
        [coverage(**only, turn_clearance=False).sample(setting_streams(5, i)[0]).to_json() for i in range(40)]
    with pytest.raises(ConfigError, match="turn_clearance must be true or false"):
        coverage(turn_clearance="yes")
    radius = placement.body_radius(RobotSpec())
    sim = KinematicSimulator(scanner={"rows": 10, "cols": 10})
    results = {False: [], True: []}
    for clear in (False, True):
        s = coverage(**only, turn_clearance=clear)
        for i in range(90):
            box = s.sample(setting_streams(0, i)[0]).objects[0]
            bearing = math.degrees(math.atan2(box.position[1], box.position[0]))
            if abs(bearing) < 20:
                continue                       # placed for the move forward
            turn = "turn-left" if bearing > 0 else "turn-right"
            clear_of_sweep = _distance_from_origin(box) >= radius
            try:
                sim.reset(Scene(objects=(box,)))
            except ConfigError:
                results[clear].append((clear_of_sweep, "overlaps the body"))
                continue
            perform(sim, turn)
            results[clear].append((clear_of_sweep, perform(sim, "lift").held is not None))
    # kinematic world, 55 boxes each way: default 41 overlap the body and none is lifted;
    # with the clearance none overlaps or is swept and 47 are lifted (in DART, 45 of 46)
    cleared = results[True]
    assert len(cleared) >= 40 and all(c and lifted != "overlaps the body" for c, lifted in cleared), cleared
    assert sum(lifted is True for _, lifted in cleared) >= 0.75 * len(cleared)
    before = results[False]
    assert sum(lifted == "overlaps the body" for _, lifted in before) >= 0.5 * len(before)
    assert sum(lifted is True for _, lifted in before) <= 0.1 * len(before)
