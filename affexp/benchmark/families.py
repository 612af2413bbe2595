"""Scene families of the benchmark: how each solvable scene is drawn from its witness plan,
and how each unsolvable one is drawn so that no plan can exist.

A *positive* draw first picks a witness plan, then puts the goal's object where the plan
needs it (:mod:`affexp.benchmark.geometry`), then scatters distractors away from the
plan's path; :mod:`affexp.benchmark.verify` runs the witness in the simulator and keeps
the scene only if it really reaches the goal. A *negative* draw leaves out what the goal
physically needs, whatever the robot does:

* lift - no box at all (spheres only; often one right under the magnet);
* stack - no two boxes (a loaded crane over spheres, or one box and an empty crane);
* approach - nothing on the floor within reach of five actions, and nothing on the crane;
* advance - the world is open, so there are no negatives.

Every draw takes its randomness from the generator it is given, in a fixed order.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from affexp.errors import ConfigError
from affexp.simulators import placement as geo
from affexp.simulators.spec import RobotSpec
from affexp.types import Scene, SceneObject

F, L, R, U, D = "move-forward", "turn-left", "turn-right", "lift", "drop"


@dataclass(frozen=True)
class Candidate:
    """A drawn scene before verification."""

    goal: str
    kind: str                   # "positive" or "negative"
    family: str
    scene: Scene
    witness: tuple[str, ...] = ()                  # positives: the plan that should work
    alternatives: tuple[tuple[str, ...], ...] = ()  # further plans to try when it does not
    distractors: int = 0                           # objects the goal does not need


@dataclass(frozen=True)
class Objects:
    """Object size and mass ranges of the benchmark (``execute.generators.benchmark.objects``)."""

    box_xy: tuple[float, float]
    box_z: tuple[float, float]
    box_mass: tuple[float, float]
    sphere_diameter: tuple[float, float]
    sphere_mass: tuple[float, float]
    load_xy: tuple[float, float]
    load_z: tuple[float, float]

    @classmethod
    def from_config(cls, d: Mapping[str, Any]) -> "Objects":
        names = [f for f in cls.__dataclass_fields__]
        extra, missing = set(d) - set(names), set(names) - set(d)
        if extra or missing:
            raise ConfigError(f"execute.generators.benchmark.objects needs exactly {names}; "
                              f"unknown {sorted(extra)}, missing {sorted(missing)}")
        out = {}
        for k in names:
            try:
                lo, hi = (float(v) for v in d[k])
            except (TypeError, ValueError):
                raise ConfigError(f"execute.generators.benchmark.objects.{k} must be [low, high], got {d[k]!r}") from None
            if not 0 < lo <= hi:
                raise ConfigError(f"execute.generators.benchmark.objects.{k} must be 0 < low <= high, got {d[k]!r}")
            out[k] = (lo, hi)
        return cls(**out)

    def box(self, rng: np.random.Generator, at: tuple[float, float], yaw: float) -> SceneObject:
        size = (rng.uniform(*self.box_xy), rng.uniform(*self.box_xy), rng.uniform(*self.box_z))
        return SceneObject("box", tuple(float(s) for s in size), at, yaw=float(yaw), mass=float(rng.uniform(*self.box_mass)))

    def sphere(self, rng: np.random.Generator, at: tuple[float, float]) -> SceneObject:
        return SceneObject("sphere", (float(rng.uniform(*self.sphere_diameter)),), at,
                           mass=float(rng.uniform(*self.sphere_mass)))

    def load(self, rng: np.random.Generator) -> SceneObject:
        size = (rng.uniform(*self.load_xy), rng.uniform(*self.load_xy), rng.uniform(*self.load_z))
        return SceneObject("box", tuple(float(s) for s in size), (0.0, 0.0), mass=float(rng.uniform(*self.box_mass)))


@dataclass(frozen=True)
class Draw:
    """What a family needs: the robot, the object ranges, the distractor settings."""

    robot: RobotSpec
    objects: Objects
    max_distractors: int
    distractor_area: tuple[tuple[float, float], tuple[float, float]]   # x range, y range (start frame)
    path_clearance: float     # distractor footprint to the witness' body-centre path, metres

    # ------------------------------------------------------------ helpers
    def prefix(self, rng: np.random.Generator, lengths: Sequence[int], weights: Sequence[float],
               moves: Sequence[str] = (F, L, R), need_forward: bool = False) -> tuple[str, ...]:
        """A random motion prefix; never a turn undone by the next action."""
        n = int(rng.choice(lengths, p=np.asarray(weights) / np.sum(weights)))
        for _ in range(100):
            seq = tuple(str(rng.choice(moves)) for _ in range(n))
            undo = any({a, b} == {L, R} for a, b in zip(seq, seq[1:]))
            if not undo and (not need_forward or F in seq or n == 0):
                return seq
        return (F,) * n

    def box_under_magnet(self, rng: np.random.Generator, pose: geo.Pose, max_yaw: float = math.pi / 6) -> SceneObject:
        """A box whose top face holds the magnet's axis at ``pose`` and whose near side clears
        the body's front face by 1-3 cm (a box that overlapped the body could not be there)."""
        yaw = float(rng.uniform(-max_yaw, max_yaw))
        sx, sy, sz = (float(rng.uniform(*self.objects.box_xy)), float(rng.uniform(*self.objects.box_xy)),
                      float(rng.uniform(*self.objects.box_z)))
        at = geo.under_magnet(pose, self.robot, geo.half_extent(sx, sy, yaw), float(rng.uniform(0.0, 0.02)),
                              float(rng.uniform(-0.015, 0.015)))
        return SceneObject("box", (sx, sy, sz), at, yaw=pose[2] + yaw, mass=float(rng.uniform(*self.objects.box_mass)))

    def sphere_under_magnet(self, rng: np.random.Generator, pose: geo.Pose) -> SceneObject:
        """A ball right where the magnet would find a box's top, clear of the body's front face."""
        d = float(rng.uniform(*self.objects.sphere_diameter))
        at = geo.under_magnet(pose, self.robot, d / 2, float(rng.uniform(0.0, 0.02)), float(rng.uniform(-0.015, 0.015)))
        return SceneObject("sphere", (d,), at, mass=float(rng.uniform(*self.objects.sphere_mass)))

    def distractors(self, rng: np.random.Generator, placed: Sequence[SceneObject], path: Sequence[str],
                    shapes: Sequence[str] = ("box", "sphere"), n: int | None = None) -> tuple[SceneObject, ...]:
        """Up to ``max_distractors`` objects in the distractor area, clear of the robot's
        path, of each other and of ``placed``."""
        n = int(rng.integers(0, self.max_distractors + 1)) if n is None else n
        pts = geo.swept_points(path, self.robot)
        out: list[SceneObject] = []
        (x0, x1), (y0, y1) = self.distractor_area
        for _ in range(n):
            for _try in range(50):
                at = (float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1)))
                shape = str(rng.choice(shapes))
                obj = self.objects.box(rng, at, rng.uniform(-math.pi / 4, math.pi / 4)) if shape == "box" \
                    else self.objects.sphere(rng, at)
                if geo.clearance(obj, pts) < self.path_clearance + geo.body_radius(self.robot):
                    continue
                if all(geo.footprints_apart(obj, o, 0.05) for o in (*placed, *out)):
                    out.append(obj)
                    break
        return tuple(out)


# ---------------------------------------------------------------- lift
def lift_positive(rng: np.random.Generator, d: Draw) -> Candidate:
    pre = d.prefix(rng, (0, 1, 2, 3), (0.2, 0.35, 0.3, 0.15))
    pose = geo.poses(pre, d.robot)[-1]
    box = d.box_under_magnet(rng, pose)
    ds = d.distractors(rng, [box], pre)
    return Candidate("lift", "positive", f"lift/{len(pre)}-moves", Scene((box, *ds)), (*pre, U), distractors=len(ds))


def lift_negative(rng: np.random.Generator, d: Draw) -> Candidate:
    """Spheres only: one where a box would be liftable after a few moves, maybe more around."""
    pre = d.prefix(rng, (0, 1, 2), (0.4, 0.4, 0.2))
    pose = geo.poses(pre, d.robot)[-1]
    ball = d.sphere_under_magnet(rng, pose)
    ds = d.distractors(rng, [ball], pre, shapes=("sphere",))
    family = "lift/sphere-under-magnet" if not pre else "lift/sphere-ahead"
    return Candidate("lift", "negative", family, Scene((ball, *ds)), distractors=len(ds))


# ---------------------------------------------------------------- stack
def stack_positive(rng: np.random.Generator, d: Draw) -> Candidate:
    if rng.random() < 0.6:   # thesis figure 7.3 a: a box on the crane, another on the floor
        pre = d.prefix(rng, (0, 1, 2), (0.35, 0.45, 0.2))
        pose = geo.poses(pre, d.robot)[-1]
        box = d.box_under_magnet(rng, pose)
        ds = d.distractors(rng, [box], pre, shapes=("sphere",))
        scene = Scene((box, *ds), crane_load=d.objects.load(rng))
        return Candidate("stack", "positive", f"stack/loaded-{len(pre)}-moves", scene, (*pre, D), distractors=len(ds))
    # thesis figure 7.3 b: the crane is empty; lift the box in front, turn towards the other, drop
    first = d.prefix(rng, (0, 1), (0.6, 0.4), moves=(F,))
    turn = str(rng.choice((L, R)))
    then = d.prefix(rng, (0, 1), (0.5, 0.5), moves=(F,)) if len(first) == 0 else ()
    path = (*first, U, turn, *then)
    ps = geo.poses(path, d.robot)
    pose_a, pose_b = ps[len(first)], ps[-1]
    box_a = d.box_under_magnet(rng, pose_a, max_yaw=math.pi / 12)
    box_b = d.box_under_magnet(rng, pose_b)
    ds = d.distractors(rng, [box_a, box_b], path, shapes=("sphere",))
    scene = Scene((box_a, box_b, *ds))
    return Candidate("stack", "positive", "stack/lift-turn-drop", scene, (*path, D), distractors=len(ds))


def stack_negative(rng: np.random.Generator, d: Draw) -> Candidate:
    u = rng.random()
    if u < 0.5:   # a loaded crane and nothing but spheres to drop on (one maybe under the magnet)
        pre = d.prefix(rng, (0, 1), (0.5, 0.5), moves=(F,))
        pose = geo.poses(pre, d.robot)[-1]
        ball = d.sphere_under_magnet(rng, pose)
        ds = d.distractors(rng, [ball], pre, shapes=("sphere",))
        scene = Scene((ball, *ds), crane_load=d.objects.load(rng))
        return Candidate("stack", "negative", "stack/loaded-over-sphere", scene, distractors=len(ds))
    # an empty crane and a single box: it can be lifted, but there is nothing to put it on
    pre = d.prefix(rng, (0, 1), (0.5, 0.5), moves=(F,))
    pose = geo.poses(pre, d.robot)[-1]
    box = d.box_under_magnet(rng, pose)
    ds = d.distractors(rng, [box], pre, shapes=("sphere",))
    return Candidate("stack", "negative", "stack/one-box", Scene((box, *ds)), distractors=len(ds))


# ---------------------------------------------------------------- approach
def approach_positive(rng: np.random.Generator, d: Draw) -> Candidate:
    pre = d.prefix(rng, (1, 2, 3), (0.35, 0.4, 0.25))
    pose = geo.poses(pre, d.robot)[-1]
    gap = rng.uniform(0.10, 0.25)
    lateral = rng.uniform(-0.04, 0.04)
    if rng.random() < 0.8:
        half = 0.5 * rng.uniform(*d.objects.box_xy)
        obj = d.objects.box(rng, geo.ahead(pose, d.robot.length / 2 + gap + half, lateral), pose[2])
    else:
        r = 0.5 * rng.uniform(*d.objects.sphere_diameter)
        obj = d.objects.sphere(rng, geo.ahead(pose, d.robot.length / 2 + gap + r, lateral))
    ds = d.distractors(rng, [obj], pre)
    return Candidate("approach", "positive", f"approach/{len(pre)}-moves", Scene((obj, *ds)), pre, distractors=len(ds))


def approach_negative(rng: np.random.Generator, d: Draw) -> Candidate:
    """Nothing within reach: five actions get the front at most 2.0 m from where it starts.
    The crane is empty: a dropped load lands right in front, where it can be approached."""
    if rng.random() < 0.4:
        return Candidate("approach", "negative", "approach/empty", Scene(()))
    objs: list[SceneObject] = []
    for _ in range(int(rng.integers(1, 3))):
        for _try in range(50):
            dist, bearing = rng.uniform(3.2, 4.2), rng.uniform(-math.pi / 2, math.pi / 2)
            at = (dist * math.cos(bearing), dist * math.sin(bearing))
            obj = d.objects.box(rng, at, rng.uniform(-math.pi / 4, math.pi / 4)) if rng.random() < 0.5 \
                else d.objects.sphere(rng, at)
            if all(geo.footprints_apart(obj, o, 0.05) for o in objs):
                objs.append(obj)
                break
    return Candidate("approach", "negative", "approach/out-of-reach", Scene(tuple(objs)), distractors=len(objs))


# ---------------------------------------------------------------- advance
def _detours() -> tuple[tuple[str, ...], ...]:
    """Three forward moves with one turn each way (the heading ends where it started)."""
    out = []
    for i in range(5):
        for j in range(5):
            if i != j:
                seq = [F] * 5
                seq[i], seq[j] = L, R
                if seq.count(F) == 3:
                    out.append(tuple(seq))
    return tuple(sorted(set(out), key=lambda s: (abs(s.index(L) - s.index(R)) != 4, s)))


DETOURS = _detours()


def advance_positive(rng: np.random.Generator, d: Draw) -> Candidate:
    u = rng.random()
    straight = (F, F, F)
    if u < 0.3:      # the way ahead is clear
        ds = d.distractors(rng, [], straight)
        return Candidate("advance", "positive", "advance/clear", Scene(ds), straight, DETOURS, distractors=len(ds))
    if u < 0.55:     # a sphere on the way: pushed aside, it does not stop the robot
        ball = d.objects.sphere(rng, (rng.uniform(0.5, 1.3), rng.uniform(-0.12, 0.12)))
        ds = d.distractors(rng, [ball], (F,))
        return Candidate("advance", "positive", "advance/sphere-ahead", Scene((ball, *ds)), straight, DETOURS,
                         distractors=len(ds))
    # a box in the way: go round it (or lift it when it is under the magnet)
    box = d.objects.box(rng, (rng.uniform(0.40, 1.20), rng.uniform(-0.15, 0.15)),
                        rng.uniform(-math.pi / 4, math.pi / 4))
    ds = d.distractors(rng, [box], ())
    lifts = ((U, F, F, F), (F, U, F, F), (F, F, U, F))
    return Candidate("advance", "positive", "advance/box-ahead", Scene((box, *ds)), straight, (*lifts, *DETOURS),
                     distractors=len(ds))


#: goal -> (positive draw, negative draw or None)
FAMILIES: dict[str, tuple[Callable[[np.random.Generator, Draw], Candidate],
                          Callable[[np.random.Generator, Draw], Candidate] | None]] = {
    "advance": (advance_positive, None),
    "approach": (approach_positive, approach_negative),
    "lift": (lift_positive, lift_negative),
    "stack": (stack_positive, stack_negative),
}
