"""The five actions as closed-loop controllers, each run to completion or to its time limit.

The wheels are velocity servos with a torque limit, so a controller only sets wheel
speeds; how far the robot really gets is up to the physics (a heavy box stalls the
wheels). The drive controllers close the loop on the *encoders*, as a real robot does:
on free ground odometry is exact and the robot ends 40 cm ahead or 45 deg round; when a
box deflects the body the encoders do not see it, so neither does the controller
(thesis 5.5, "if the move is not obstructed").

Per physics step the Python work is a handful of scalar reads and writes; contacts are
never iterated (one ``inCollision`` query on the body says whether it touched anything),
and the stability check runs every ``stability.check_every`` steps.
"""

from __future__ import annotations

from collections.abc import Callable

from affexp.simulators.spec import RobotSpec
from affexp_dart.crane import Magnet
from affexp_dart.params import Physics
from affexp_dart.truth import instability
from affexp_dart.world import DartWorld


class Unstable(Exception):
    """Raised inside a controller to abandon an action whose physics blew up."""


class Stepper:
    """Steps the world while watching for touches and blow-ups."""

    def __init__(self, w: DartWorld, physics: Physics):
        self.w = w
        self.physics = physics
        self.touched = False
        self.steps = 0           # physics steps taken so far
        self.rope_target = 0.0   # the rope position the crane holds between crane moves
        #: Called every ``tick_every`` steps while recording (None: no per-step Python work).
        self.on_tick: Callable[[], None] | None = None
        self.tick_every = 1

    def step(self, left: float, right: float, rope: float | None = None) -> None:
        """One physics step with wheel rim speeds ``left``/``right`` (m/s) and rope speed."""
        robot = self.w.robot
        r = self.physics.drive.wheel_radius
        robot.wheels[0].setCommand(0, left / r)
        robot.wheels[1].setCommand(0, right / r)
        if rope is None:   # hold the rope where it is meant to be
            rope = self.physics.crane.hold_gain * (self.rope_target - robot.rope.getPosition(0))
        robot.rope.setCommand(0, rope)
        self.w.world.step(False)
        if not self.touched and self.w.world.getLastCollisionResult().inCollision(robot.chassis):
            self.touched = True
        self.steps += 1
        if self.steps % self.physics.stability.check_every == 0:
            self.check()
        if self.on_tick is not None and self.steps % self.tick_every == 0:
            self.on_tick()

    def check(self) -> None:
        reason = instability(self.w, self.physics)
        if reason:
            raise Unstable(reason)

    def hold(self, seconds: float) -> None:
        """Brake the wheels and hold the rope for ``seconds``."""
        for _ in range(self.physics.steps(seconds)):
            self.step(0.0, 0.0)


class Odometry:
    """Wheel encoders: mean travel and heading change since ``zero`` was taken."""

    def __init__(self, w: DartWorld, physics: Physics):
        self._w = w
        self._r = physics.drive.wheel_radius
        self._track = physics.drive.track

    def wheels(self) -> tuple[float, float]:
        left, right = self._w.robot.wheels
        return left.getPosition(0) * self._r, right.getPosition(0) * self._r

    def read(self, zero: tuple[float, float]) -> tuple[float, float]:
        """``(translation m, rotation rad)`` relative to the wheel travels ``zero``."""
        left, right = self.wheels()
        dl, dr = left - zero[0], right - zero[1]
        return (dl + dr) / 2, (dr - dl) / self._track


def _ramp(remaining: float, cruise: float, physics: Physics, t: float) -> float:
    """Speed command: accelerate, cruise, slow down linearly over the last ``slow_down``."""
    d = physics.drive
    v = min(cruise, d.accel * t + d.min_speed, cruise * remaining / d.slow_down)
    return max(v, d.min_speed)


def move_forward(s: Stepper, spec: RobotSpec) -> None:
    physics, drive = s.physics, s.physics.drive
    odo = Odometry(s.w, physics)
    zero = odo.wheels()
    dt = physics.time_step
    stall_steps = physics.steps(drive.stall_time)
    history: list[float] = []
    for k in range(physics.steps(drive.move_time_limit)):
        dist, heading = odo.read(zero)
        remaining = spec.forward_distance - dist
        if remaining <= drive.stop_tolerance:
            break
        history.append(dist)
        if len(history) > stall_steps and history[-1] - history[-1 - stall_steps] < drive.stall_distance:
            break   # blocked: the wheels stalled against something
        v = _ramp(remaining, drive.speed, physics, k * dt)
        w = -drive.heading_gain * heading * drive.track / 2
        s.step(v - w, v + w)
    s.hold(physics.settle_time)


def turn(s: Stepper, spec: RobotSpec, direction: int) -> None:
    """Turn in place by ``spec.turn_angle``; ``direction`` +1 is left (counter-clockwise)."""
    physics, drive = s.physics, s.physics.drive
    odo = Odometry(s.w, physics)
    zero = odo.wheels()
    dt = physics.time_step
    half_track = drive.track / 2
    stall_steps = physics.steps(drive.stall_time)
    history: list[float] = []
    for k in range(physics.steps(drive.turn_time_limit)):
        dist, heading = odo.read(zero)
        remaining = (spec.turn_angle - direction * heading) * half_track   # rim metres to go
        if remaining <= drive.stop_tolerance:
            break
        history.append(remaining)
        if len(history) > stall_steps and history[-1 - stall_steps] - history[-1] < drive.stall_distance:
            break   # a corner is pressed against a box: the wheels stalled
        u = _ramp(remaining, drive.turn_wheel_speed, physics, k * dt)
        v = -drive.heading_gain * dist   # keep the centre in place
        s.step(v - direction * u, v + direction * u)
    s.hold(physics.settle_time)


def lower(s: Stepper, magnet: Magnet) -> None:
    """Pay out rope until the tension falls (the magnet, or its load, sits on something)."""
    physics, crane = s.physics, s.physics.crane
    robot = s.w.robot
    hanging = magnet.hanging_weight()
    dt = physics.time_step
    for k in range(physics.steps(crane.time_limit)):
        v = min(crane.lower_speed, crane.accel * (k + 1) * dt)   # ease in: the tension stays up until contact
        s.step(0.0, 0.0, -v)
        if magnet.rope_force() < crane.touch_ratio * hanging:
            break
        if robot.rope.getPosition(0) <= robot.rope_lowest + 1e-4:
            break
    s.rope_target = robot.rope.getPosition(0)


def raise_rope(s: Stepper) -> None:
    physics, crane = s.physics, s.physics.crane
    robot = s.w.robot
    dt = physics.time_step
    s.rope_target = 0.0
    for k in range(physics.steps(crane.time_limit)):
        q = robot.rope.getPosition(0)
        if q >= -crane.stop_tolerance:
            break
        v = min(crane.raise_speed, crane.accel * (k + 1) * dt, crane.hold_gain * -q + crane.stop_tolerance * crane.hold_gain)
        s.step(0.0, 0.0, v)


def lift(s: Stepper, magnet: Magnet) -> None:
    """Lower until touching, switch the magnet on, raise. Loaded: nothing to do."""
    if magnet.held is not None:
        return
    lower(s, magnet)
    target = magnet.attachable()
    if target is not None:
        magnet.attach(target)
    raise_rope(s)
    s.hold(s.physics.settle_time)


def drop(s: Stepper, magnet: Magnet) -> None:
    """Lower until touching, switch the magnet off, raise."""
    lower(s, magnet)
    magnet.detach()
    raise_rope(s)
    s.hold(s.physics.settle_time)


def run(action: str, s: Stepper, spec: RobotSpec, magnet: Magnet) -> None:
    """Run ``action`` to completion; raises :class:`Unstable` on a blow-up."""
    if action == "move-forward":
        move_forward(s, spec)
    elif action == "turn-left":
        turn(s, spec, +1)
    elif action == "turn-right":
        turn(s, spec, -1)
    elif action == "lift":
        lift(s, magnet)
    elif action == "drop":
        drop(s, magnet)
    s.check()
