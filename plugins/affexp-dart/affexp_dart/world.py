"""Building the DART world: floor, KURT3D with its crane, and the scene's objects.

The robot is one skeleton rooted at a free joint (the body, never teleported after
``reset``): two sphere wheels on revolute joints driven by torque-limited ``SERVO``
actuators, a frictionless ball caster at the front and one at the rear (each on its own
body node, so that ``inCollision(body)`` means the *body* touched something), and the
magnet on a vertical prismatic joint (the rope). Objects are one free-floating skeleton
each. The robot frame of :mod:`affexp.types` is the body frame moved down to the floor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import dartpy as dart
import numpy as np

from affexp.simulators.spec import RobotSpec
from affexp.types import SceneObject
from affexp_dart.params import Physics

_DETECTORS = {
    "ode": dart.simulation.CollisionDetectorType.ODE,
    "dart": dart.simulation.CollisionDetectorType.DART,
    "bullet": dart.simulation.CollisionDetectorType.BULLET,
    "fcl": dart.simulation.CollisionDetectorType.FCL,
}


def isometry(translation: np.ndarray | tuple[float, ...], rotation: np.ndarray | None = None) -> dart.math.Isometry3:
    t = dart.math.Isometry3()
    t.set_identity()
    if rotation is not None:
        t.set_rotation(np.asarray(rotation, dtype=float))
    t.set_translation(np.asarray(translation, dtype=float))
    return t


def yaw_matrix(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def box_inertia(mass: float, size: tuple[float, float, float]) -> dart.dynamics.Inertia:
    x, y, z = size
    moment = mass / 12.0 * np.diag([y * y + z * z, x * x + z * z, x * x + y * y])
    return dart.dynamics.Inertia(mass, np.zeros(3), moment)


def sphere_inertia(mass: float, radius: float) -> dart.dynamics.Inertia:
    return dart.dynamics.Inertia(mass, np.zeros(3), np.eye(3) * 0.4 * mass * radius * radius)


def add_shape(body: dart.dynamics.BodyNode, shape: dart.dynamics.Shape, friction: float,
              offset: tuple[float, float, float] | None = None) -> dart.dynamics.ShapeNode:
    """A collidable shape with Coulomb friction and no bounce."""
    node = body.createShapeNode(shape)
    node.createVisualAspect()
    node.createCollisionAspect()
    dyn = node.createDynamicsAspect()
    dyn.setFrictionCoeff(float(friction))
    dyn.setRestitutionCoeff(0.0)
    if offset is not None:
        node.setRelativeTranslation(np.asarray(offset, dtype=float))
    return node


@dataclass
class Robot:
    skeleton: dart.dynamics.Skeleton
    root: dart.dynamics.FreeJoint
    chassis: dart.dynamics.BodyNode
    wheels: tuple[dart.dynamics.RevoluteJoint, dart.dynamics.RevoluteJoint]  # left, right
    rope: dart.dynamics.PrismaticJoint
    magnet: dart.dynamics.BodyNode
    chassis_z: float          # body-frame origin above the floor when standing level
    rope_lowest: float        # the rope joint's lower position limit (negative)
    wheel_dofs: tuple[int, int]


@dataclass
class ObjectBody:
    spec: SceneObject
    skeleton: dart.dynamics.Skeleton
    body: dart.dynamics.BodyNode
    shape_node: dart.dynamics.ShapeNode


@dataclass
class DartWorld:
    """Handles to everything the controllers, sensors and ground truth read or drive."""

    world: dart.simulation.World
    floor: dart.dynamics.ShapeNode
    robot: Robot
    objects: list[ObjectBody] = field(default_factory=list)

    @property
    def skeletons(self) -> list[dart.dynamics.Skeleton]:
        return [self.world.getSkeleton(i) for i in range(self.world.getNumSkeletons())]


def make_world(physics: Physics) -> dart.simulation.World:
    world = dart.simulation.World()
    world.setTimeStep(physics.time_step)
    world.setGravity(np.array([0.0, 0.0, -physics.gravity]))
    world.setCollisionDetector(_DETECTORS[physics.detector])
    return world


def build_floor(world: dart.simulation.World, physics: Physics, half_size: float) -> dart.dynamics.ShapeNode:
    """A 10 cm thick slab with its top at z = 0 (a box: every detector and ray caster handles it).

    ``half_size`` should exceed the world bounds by the scanner's range, so that a ray
    which reaches the floor anywhere within range finds it (as on an infinite plane).
    """
    skel = dart.dynamics.Skeleton("floor")
    _, body = skel.createWeldJointAndBodyNodePair()
    side = 2.0 * half_size
    node = add_shape(body, dart.dynamics.BoxShape(np.array([side, side, 0.1])), physics.friction.floor, (0.0, 0.0, -0.05))
    world.addSkeleton(skel)
    return node


def build_robot(world: dart.simulation.World, spec: RobotSpec, physics: Physics) -> Robot:
    drive, crane = physics.drive, physics.crane
    body_h = spec.height - drive.clearance
    zc = drive.clearance + body_h / 2
    chassis_mass = spec.mass - 2 * drive.wheel_mass - 2 * drive.caster_mass - crane.magnet_mass

    skel = dart.dynamics.Skeleton("robot")
    root, chassis = skel.createFreeJointAndBodyNodePair()
    chassis.setName("chassis")
    size = (spec.length, spec.width, body_h)
    add_shape(chassis, dart.dynamics.BoxShape(np.array(size)), physics.friction.body)
    chassis.setInertia(box_inertia(chassis_mass, size))

    wheels = []
    for name, y in (("wheel_left", drive.track / 2), ("wheel_right", -drive.track / 2)):
        props = dart.dynamics.RevoluteJointProperties()
        props.mName = name
        props.mAxis = np.array([0.0, 1.0, 0.0])   # +rotation rolls the wheel forward (+x)
        props.mT_ParentBodyToJoint = isometry((0.0, y, drive.wheel_radius - zc))
        joint, wheel = skel.createRevoluteJointAndBodyNodePair(chassis, props, dart.dynamics.BodyNodeProperties())
        wheel.setName(name)
        add_shape(wheel, dart.dynamics.SphereShape(drive.wheel_radius), physics.friction.wheel)
        wheel.setInertia(sphere_inertia(drive.wheel_mass, drive.wheel_radius))
        joint.setActuatorType(dart.dynamics.ActuatorType.SERVO)
        joint.setForceLowerLimit(0, -drive.wheel_torque)
        joint.setForceUpperLimit(0, drive.wheel_torque)
        wheels.append(joint)

    for name, x in (("caster_front", drive.caster_x), ("caster_rear", -drive.caster_x)):
        joint, caster = skel.createWeldJointAndBodyNodePair(chassis)
        caster.setName(name)
        joint.setTransformFromParentBodyNode(isometry((x, 0.0, drive.caster_radius - zc)))
        add_shape(caster, dart.dynamics.SphereShape(drive.caster_radius), physics.friction.caster)
        caster.setInertia(sphere_inertia(drive.caster_mass, drive.caster_radius))

    mx, my, mz = crane.magnet_size
    props = dart.dynamics.PrismaticJointProperties()
    props.mName = "rope"
    props.mAxis = np.array([0.0, 0.0, 1.0])
    props.mT_ParentBodyToJoint = isometry((spec.magnet_x, 0.0, spec.magnet_raised_z + mz / 2 - zc))
    rope, magnet = skel.createPrismaticJointAndBodyNodePair(chassis, props, dart.dynamics.BodyNodeProperties())
    magnet.setName("magnet")
    add_shape(magnet, dart.dynamics.BoxShape(np.array([mx, my, mz])), physics.friction.magnet)
    magnet.setInertia(box_inertia(crane.magnet_mass, (mx, my, mz)))
    lowest = -(spec.magnet_raised_z + crane.slack)
    rope.setPositionLowerLimit(0, lowest)
    rope.setPositionUpperLimit(0, 0.0)
    rope.setLimitEnforcement(True)
    rope.setActuatorType(dart.dynamics.ActuatorType.SERVO)
    rope.setForceLowerLimit(0, -crane.push_force)
    rope.setForceUpperLimit(0, crane.lift_force)

    root.setPositions(np.array([0.0, 0.0, 0.0, 0.0, 0.0, zc]))
    world.addSkeleton(skel)
    wheel_dofs = (int(wheels[0].getIndexInSkeleton(0)), int(wheels[1].getIndexInSkeleton(0)))
    return Robot(skel, root, chassis, (wheels[0], wheels[1]), rope, magnet, zc, lowest, wheel_dofs)


def build_object(world: dart.simulation.World, obj: SceneObject, index: int, physics: Physics,
                 center: tuple[float, float, float], rotation: np.ndarray) -> ObjectBody:
    skel = dart.dynamics.Skeleton(f"object_{index}")
    joint, body = skel.createFreeJointAndBodyNodePair()
    body.setName(f"object_{index}")
    if obj.shape == "box":
        shape = dart.dynamics.BoxShape(np.array(obj.size))
        body.setInertia(box_inertia(obj.mass, obj.size))
    else:
        r = obj.size[0] / 2
        shape = dart.dynamics.SphereShape(r)
        body.setInertia(sphere_inertia(obj.mass, r))
        # DART has no rolling resistance, so a pushed ball would roll on for ever (and out
        # of the world during a plan's later steps). Damping its spin with a coefficient
        # of (I + m r^2) / rolling_time makes a rolling ball's speed decay with that time
        # constant, so it rolls ~speed x rolling_time beyond where it was let go.
        c = 1.4 * obj.mass * r * r / physics.rolling_time
        for dof in range(3):   # a free joint's first three coordinates are its rotation
            joint.setDampingCoefficient(dof, c)
    node = add_shape(body, shape, physics.friction.object)
    joint.setTransform(isometry(center, rotation))
    world.addSkeleton(skel)
    return ObjectBody(obj, skel, body, node)


def resting_center(obj: SceneObject) -> tuple[float, float, float]:
    """The object's centre: on the floor unless the scene gives ``z``."""
    z = obj.height / 2 if obj.z is None else obj.z
    return (obj.position[0], obj.position[1], z)
