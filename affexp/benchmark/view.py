"""Whether the object a benchmark goal needs starts inside the scanner's horizontal field.

A positive scene's witness may start with the object beside or behind the scanner (the
scanner sits 20 cm ahead of the body's centre and sees 180 deg): the robot cannot read a
plan off a scan that does not show the object, whatever it has learned. The benchmark's
families put the objects the goal needs first and the distractors after them (the scene's
``meta.benchmark.distractors`` counts those), so the first object is the one tested; a
scene whose objects are all distractors (advance on a clear floor) has none. This is
geometry on the scene as generated (the object's bounding circle against the field's
sector, from the scanner's origin), not a ray cast: an object counts as in view when any
part of its footprint lies within the field.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from affexp.simulators.spec import ScannerSpec
from affexp.types import SceneObject


def goal_object_in_view(scene: Mapping[str, Any] | None, scanner: ScannerSpec | None = None,
                        distractors: int = 0) -> bool | None:
    """Whether the scene's first object is (at least partly) within the scanner's
    horizontal field at the start; ``None`` when the scene is not given or holds only its
    ``distractors``."""
    objects = (scene or {}).get("objects") or []
    if len(objects) <= distractors:
        return None
    spec = scanner or ScannerSpec()
    obj = SceneObject.from_dict(objects[0])
    dx, dy = obj.position[0] - spec.origin[0], obj.position[1] - spec.origin[1]
    dist = math.hypot(dx, dy)
    r = obj.footprint_radius
    if dist <= r:
        return True
    bearing = math.degrees(math.atan2(dy, dx))
    half = math.degrees(math.asin(r / dist))
    return bearing + half >= spec.azimuth_right_deg and bearing - half <= spec.azimuth_left_deg
