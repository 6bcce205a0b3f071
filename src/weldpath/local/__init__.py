"""Local collision-free path planners between two virtual joints (paper section 4)."""

from weldpath.local.base import PathResult, PathStatus, PlannerSpec, polyline_length
from weldpath.local.registry import DEFAULT_PLANNER, PLANNERS, plan_path

__all__ = [
    "DEFAULT_PLANNER",
    "PLANNERS",
    "PathResult",
    "PathStatus",
    "PlannerSpec",
    "plan_path",
    "polyline_length",
]
