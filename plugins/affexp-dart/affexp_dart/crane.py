"""The magnet: rope tension, when a box may attach, and the run-time weld that carries it.

Attaching is a ``WeldJointConstraint`` between the magnet and the box made when the
magnet is switched on over a suitable box (thesis 5.2: "forming a fixed joint between
the object and the magnet"), plus collision blacklist entries between the load and every
robot body, so that the solver does not fight the weld with contact forces and a load
brushing the body does not count as the robot touching an object. The weld's relative transform is
kept (``rel``) so that :meth:`Magnet.restore` can recreate exactly the same constraint,
which keeps ``save_state``/``restore_state`` bit-exact while loaded.
"""

from __future__ import annotations

import math

import dartpy as dart
import numpy as np

from affexp_dart.params import Physics
from affexp_dart.world import DartWorld, ObjectBody


class Magnet:
    """The crane's magnet in one DART world: what it holds and how hard the rope pulls."""

    def __init__(self, world: DartWorld, physics: Physics):
        self._w = world
        self._physics = physics
        self._constraint: dart.constraint.WeldJointConstraint | None = None
        self.held: int | None = None
        self.rel: np.ndarray | None = None   # inv(T_box) @ T_magnet when the weld was made

    # ------------------------------------------------------------------ tension
    def rope_force(self) -> float:
        """Upward force the rope exerted on the magnet during the last step (N).

        The rope is a ``SERVO`` joint, so its force is the joint's constraint impulse over
        the time step.
        """
        return self._w.robot.rope.getConstraintImpulse(0) / self._physics.time_step

    def tension(self) -> float:
        """The load on the magnet (N): the rope force less the magnet's own weight.

        A real load cell on the crane is zeroed with the magnet hanging empty, so an empty
        magnet reads ~0 and a loaded one ~ the load's weight (thesis figure 5.4).
        """
        return self.rope_force() - self._physics.crane.magnet_mass * self._physics.gravity

    def hanging_weight(self) -> float:
        """What the rope carries while the magnet hangs free: magnet plus any load (N).

        The lowering controller compares the live rope force against this. It is taken
        from the model rather than from the last step's impulse, which after a
        ``restore_state`` would still describe the state before the restore.
        """
        mass = self._physics.crane.magnet_mass
        if self.held is not None:
            mass += self._w.objects[self.held].spec.mass
        return mass * self._physics.gravity

    # ------------------------------------------------------------------ attach
    def attachable(self) -> int | None:
        """Index of the box whose flat top is right under the magnet, if any."""
        crane = self._physics.crane
        t_mag = self._w.robot.magnet.getWorldTransform()
        p_mag = t_mag.translation()
        bottom = p_mag[2] - crane.magnet_size[2] / 2
        cos_tilt = math.cos(math.radians(crane.attach_tilt_deg))
        best: tuple[float, int] | None = None
        for i, ob in enumerate(self._w.objects):
            if ob.spec.shape != "box":
                continue
            t_box = ob.body.getWorldTransform()
            rot = t_box.rotation()
            # The face pointing up: the box axis most aligned with +z, and its sign.
            axis = int(np.argmax(np.abs(rot[2, :])))
            if abs(rot[2, axis]) < cos_tilt:
                continue
            half = np.asarray(ob.spec.size) / 2
            top = t_box.translation()[2] + half[axis] * abs(rot[2, axis])
            gap = bottom - top
            if abs(gap) > crane.attach_gap:
                continue
            local = rot.T @ (p_mag - t_box.translation())
            others = [k for k in range(3) if k != axis]
            inside = all(abs(local[k]) <= half[k] - crane.attach_margin for k in others)
            if inside and (best is None or abs(gap) < best[0]):
                best = (abs(gap), i)
        return None if best is None else best[1]

    def attach(self, index: int) -> None:
        ob = self._w.objects[index]
        rel = np.linalg.inv(ob.body.getWorldTransform().matrix()) @ self._w.robot.magnet.getWorldTransform().matrix()
        self._weld(index, rel)

    def detach(self) -> None:
        if self._constraint is not None:
            solver = self._w.world.getConstraintSolver()
            solver.removeConstraint(self._constraint)
            blacklist = solver.getCollisionOption().collisionFilter
            for body in self._robot_bodies():
                blacklist.removeBodyNodePairFromBlackList(body, self._w.objects[self.held].body)
        self._constraint = None
        self.held = None
        self.rel = None

    def restore(self, held: int | None, rel: np.ndarray | None) -> None:
        """Recreate the saved weld (or none), bit-exact, after the poses were restored."""
        if held == self.held and (held is None or np.array_equal(rel, self.rel)):
            return
        self.detach()
        if held is not None and rel is not None:
            self._weld(held, rel)

    def _weld(self, index: int, rel: np.ndarray) -> None:
        self.detach()
        ob: ObjectBody = self._w.objects[index]
        constraint = dart.constraint.WeldJointConstraint(self._w.robot.magnet, ob.body)
        t = dart.math.Isometry3()
        t.set_matrix(np.asarray(rel, dtype=float))
        constraint.setRelativeTransform(t)
        solver = self._w.world.getConstraintSolver()
        solver.addConstraint(constraint)
        blacklist = solver.getCollisionOption().collisionFilter
        for body in self._robot_bodies():
            blacklist.addBodyNodePairToBlackList(body, ob.body)
        self._constraint = constraint
        self.held = index
        self.rel = np.array(rel, dtype=float)

    def _robot_bodies(self) -> list[dart.dynamics.BodyNode]:
        skel = self._w.robot.skeleton
        return [skel.getBodyNode(i) for i in range(skel.getNumBodyNodes())]
