"""affexp: a robot learns affordances from its own interactions and plans with them.

A rebuild of M. Cakmak, *Robot Planning Based on Learned Affordances* (METU, 2007), as a
plugin framework: collect -> learn -> plan -> execute, each stage a function whose typed
output saves and loads.
"""

from affexp.errors import AffexpError
from affexp.types import ACTIONS, GroundTruth, Observation, Plan, PlanStep, Scene, SceneObject

__version__ = "0.1.0"

__all__ = [
    "ACTIONS",
    "AffexpError",
    "GroundTruth",
    "Observation",
    "Plan",
    "PlanStep",
    "Scene",
    "SceneObject",
    "__version__",
]
