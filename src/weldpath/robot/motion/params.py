"""The ``[arm.legs]`` section: how the arm's joint-space legs are found (docs/robot-arm.md,
"Joint-space legs")."""

from __future__ import annotations

import math
from dataclasses import dataclass

from weldpath.errors import ParameterError
from weldpath.robot.motion.rrt import NAME, RRTParams
from weldpath.util.builder import check_types


@dataclass(frozen=True)
class ArmLegParams:
    """How each leg's joint path is found: the TCP guide, then RRT-Connect where it fails.

    Attributes
    ----------
    step_mm, step_deg
        Longest TCP step between guide samples (default 20 mm and 5 degrees: a straight joint
        move over such a step leaves the TCP line by well under a millimetre on a 2.5 m arm).
    max_jump_deg
        Largest change of any axis between consecutive guide samples (default 20 degrees);
        a bigger jump (a wrist flip near the singularity, a gap in the reach) ends the guide.
    merge_mm, merge_deg
        Guide samples are dropped where the straight joint segment over them stays within
        ``merge_mm`` of the TCP samples (FK) and ``merge_deg`` of their joint vectors
        (defaults 1 mm and 0.5 degrees), and only where that longer segment is proven clear.
    refine
        A guide step that is not proven clear is tried again at ``refine`` times finer TCP
        steps (default 10: 2 mm and 0.5 degrees, as the gun stage samples its TCP paths), so
        the joint path keeps to the TCP path the gun stage proved; 1: no second try.
    planner
        The joint-space planner where the guide fails (``rrt-connect``, the only one).
    rrt_step, goal_bias, iterations, time_s, shortcut_iterations, shortcut_checks, shortcut_patience
        RRT-Connect's (:class:`~weldpath.robot.motion.rrt.RRTParams`): step 0.1 rad, goal bias
        0.05, at most 1500 extend-connect iterations per leg, no wall-time limit (``time_s``
        unset: the counts bound every leg, so the same seed gives the same legs on any
        machine; a number of seconds adds a wall-time limit per RRT query), at most 100 random
        shortcuts per leg, ending after 15 in a row without a gain, and at most 100 segment
        checks for the whole shortcut pass (random shortcuts and the greedy pass).
    restart
        RRT-Connect's restart (:class:`~weldpath.robot.motion.rrt.RRTParams`: both trees grown
        again every 2000 iterations, which cuts the heavy tail of its search times; the
        default 1500 iterations per leg never reach it).
    ramp_s
        Seconds to full speed per axis for robots without acceleration limits (0.5,
        :mod:`weldpath.robot.motion.timing`).
    workers
        Processes the legs are planned in (``None``: one per core; 1: in this process). Each
        leg's search is seeded by the run's seed and the leg alone, so the legs do not
        depend on it (with ``time_s`` unset).
    """

    step_mm: float = 20.0
    step_deg: float = 5.0
    max_jump_deg: float = 20.0
    merge_mm: float = 1.0
    merge_deg: float = 0.5
    refine: int = 10
    planner: str = NAME
    rrt_step: float = 0.1
    goal_bias: float = 0.05
    iterations: int = 1500
    time_s: float | None = None
    shortcut_iterations: int = 100
    shortcut_checks: int = 100
    shortcut_patience: int = 15
    ramp_s: float = 0.5
    workers: int | None = None
    restart: int | None = 2000

    def __post_init__(self) -> None:
        check_types(self)
        if self.workers is not None and self.workers < 1:
            raise ParameterError(f"arm legs workers must be >= 1, got {self.workers}")
        for name in ("step_mm", "step_deg", "max_jump_deg", "ramp_s"):
            if not getattr(self, name) > 0:
                raise ParameterError(f"arm legs {name} must be > 0, got {getattr(self, name)}")
        for name in ("merge_mm", "merge_deg"):
            if not getattr(self, name) >= 0:
                raise ParameterError(f"arm legs {name} must be >= 0, got {getattr(self, name)}")
        if not 1 <= self.refine <= 1000:
            raise ParameterError(f"arm legs refine must be in 1..1000, got {self.refine}")
        if self.step_deg > 90 or self.max_jump_deg > 180:
            raise ParameterError("arm legs step_deg must be <= 90 and max_jump_deg <= 180")
        from weldpath.robot.motion import JOINT_PLANNERS

        JOINT_PLANNERS[self.planner]  # (ParameterError naming the known ones)
        _ = self.rrt  # (RRTParams' own checks)

    @property
    def rrt(self) -> RRTParams:
        """RRT-Connect's parameters."""
        return RRTParams(
            self.rrt_step,
            self.goal_bias,
            self.iterations,
            self.time_s,
            self.shortcut_iterations,
            self.shortcut_checks,
            self.shortcut_patience,
            self.restart,
        )

    @property
    def max_jump(self) -> float:
        """``max_jump_deg`` in rad."""
        return math.radians(self.max_jump_deg)
