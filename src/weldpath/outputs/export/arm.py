"""The robot part of a program, for a plan made with a robot arm (``plan.robot``).

With a robot the program is no longer a list of TCP poses for a robot weldpath does not
know: it is the planned arm motion (docs/robot-programs.md, "Programs for a plan with a
robot").

* **Frame**: the part frame in the robot base is the inverse of ``robot.base`` (the base link
  in the part frame); ``--frame`` is refused with a robot (the plan already places the part).
* **Tool**: ``robot.tool``, the TCP in the flange frame, with a load (:data:`LOAD_MASS`,
  centre of gravity half way from the flange to the TCP: placeholders, said in the header).
* **Welds**: every weld target carries the configuration of ``poses[].configuration``; its
  approach point (or virtual joint) takes the pose and configuration of the legs' joint path
  where it passes there (the weld's without legs).
* **Legs**: joint targets, the rows of ``legs[k].axes_path`` between the end of the retract
  and the start of the next approach. The rows are found by forward kinematics from the plan's
  URDF: the first row whose TCP is at the leg's start stop (approach point, or virtual joint)
  ends the retract, the last one at the next weld's stop starts the approach. Retract and
  approach stay linear moves to and from the weld poses. A leg whose path does not pass
  through those points, or does not start and end at the welds' axes, is refused.
* **Home**: ``robot.home`` (joint space) at the start and the end; legs from and to
  ``"home"`` run from and to it. Without a home the program starts at the first target.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from weldpath.errors import PlanFileError, WeldpathError
from weldpath.model.plan import Plan
from weldpath.robot.rotations import quaternion_to_matrix

#: Placeholder mass of the tool load, kg (a servo spot gun weighs 80-150 kg): the header says
#: to set the real gun's load.
LOAD_MASS = 100.0
#: Into-the-sheet speed, mm/s (at most the plan's TCP speed): the gun closes on the sheet.
SHEET_SPEED = 200.0
#: Retract speed, mm/s (at most the plan's TCP speed).
RETRACT_SPEED = 500.0
#: Joint moves along the legs, percent of the axis speeds (the plan's ``motion_s`` assumes the
#: URDF's full axis speeds).
LEG_PERCENT = 100
#: The ROS-Industrial link with x out of the flange: KUKA's FLANGE frame.
KUKA_FLANGE = "flange"
#: How close (mm) a path row's TCP must be to a stop to end the retract / start the approach.
STOP_TOL = 0.05
#: How close (deg) a leg's first and last rows must be to the welds' axes (or home).
AXES_TOL = 1e-3


@dataclass(frozen=True)
class JointTarget:
    """A joint-space target: the arm's six axes, degrees, in the URDF's order and sign."""

    name: str
    axes: np.ndarray  #: (6,) degrees
    comment: str = ""


@dataclass(frozen=True)
class ArmProgram:
    """What the renderers need of the robot: its name, tool and load, home, the welds left
    out, and the speeds by move type."""

    name: str
    urdf: str  #: the URDF file name
    base: np.ndarray  #: (7,) the base link in the part frame
    tool: np.ndarray  #: (7,) the TCP in the flange frame, [x, y, z, qw, qx, qy, qz] mm
    load_mass: float  #: kg
    load_cog: np.ndarray  #: (3,) mm in the flange frame
    home: bool  #: the program starts and ends at joint target ``jHome``
    home_planned: bool  #: legs from and to home are planned joint paths
    unreachable: tuple[tuple[str, str], ...]  #: (joint id, reason) of the welds left out
    margin: float  #: the joint-limit margin of the plan's reach rule, degrees
    kuka_tool: np.ndarray  #: (4, 4) the TCP in the frame KRL's TOOL_DATA is relative to
    kuka_flange: str  #: that frame's URDF link
    sheet_speed: float  #: mm/s
    retract_speed: float  #: mm/s
    leg_percent: int = LEG_PERCENT


def frame_matrix(row: Any) -> np.ndarray:
    """4 x 4 of ``[x, y, z, qw, qx, qy, qz]``."""
    r = np.asarray(row, dtype=np.float64)
    t = np.eye(4)
    t[:3, :3] = quaternion_to_matrix(r[3:])
    t[:3, 3] = r[:3]
    return t


def part_in_base(plan: Plan) -> np.ndarray:
    """4 x 4: the part frame in the robot base, the inverse of ``robot.base``."""
    assert plan.robot is not None
    b = frame_matrix(plan.robot.base)
    out = np.eye(4)
    out[:3, :3] = b[:3, :3].T
    out[:3, 3] = -b[:3, :3].T @ b[:3, 3]
    return out


class TcpOf:
    """The TCP position (part frame, mm) of joint vectors (degrees) by the plan's URDF."""

    def __init__(self, plan: Plan) -> None:
        from weldpath.inputs.robot import load_robot

        r = plan.robot
        assert r is not None
        try:
            self.model = load_robot(r.urdf.path, flange=r.flange, base_link=r.base_link)
        except (WeldpathError, OSError) as exc:
            raise PlanFileError(f"robot: cannot load the URDF {r.urdf.path}: {exc}") from None
        self.plan_robot = r
        self.base = frame_matrix(r.base)
        self.tool = frame_matrix(r.tool)

    def kuka_tool(self) -> tuple[np.ndarray, str]:
        """(4 x 4, link): the TCP in the URDF's ``flange`` link, the ROS-Industrial frame with x
        out of the flange that is KUKA's FLANGE frame (KRL's ``TOOL_DATA`` is relative to it);
        the plan's own flange frame when the URDF has no such link."""
        from weldpath.inputs.robot import load_robot

        r = self.plan_robot
        if r.flange == KUKA_FLANGE:
            return self.tool, r.flange
        try:
            other = load_robot(r.urdf.path, flange=KUKA_FLANGE, base_link=r.base_link)
        except (WeldpathError, OSError):
            return self.tool, r.flange
        zero = np.zeros(6)
        offset = np.linalg.inv(other.fk(zero)) @ self.model.fk(zero)
        return offset @ self.tool, KUKA_FLANGE

    def pose(self, axes: np.ndarray) -> np.ndarray:
        """TCP poses (..., 4, 4) in the part frame."""
        q = np.radians(np.asarray(axes, dtype=np.float64))
        return np.asarray(self.base @ self.model.fk(q) @ self.tool)

    def __call__(self, axes: np.ndarray) -> np.ndarray:
        return np.asarray(self.pose(axes)[..., :3, 3])

    def labels(self, axes: np.ndarray) -> dict[str, Any]:
        """The configuration labels (``poses[].configuration`` form) of one joint vector."""
        from weldpath.robot.configuration import arm_labels

        return arm_labels(self.model, np.radians(np.asarray(axes, dtype=np.float64)))[0].as_dict()


def arm_header(program: ArmProgram) -> list[str]:
    """What is checked and what remains the engineer's (every robot program's header), as
    paragraphs (:func:`wrap` them)."""
    t = program.tool
    lines = [
        f"Robot {program.name} (URDF {program.urdf}), base link in the part frame "
        f"{_row(program.base)}, tool (TCP in the flange frame) {_row(t)}.",
        "weldpath planned the arm and `weldpath check` (run by `weldpath export`) verifies: "
        "every weld's axes give its weld pose by the URDF's forward kinematics (0.01 mm, "
        f"0.01 deg), inside the joint limits with a {program.margin:g} deg margin, the "
        "configuration written here is that of those axes, and the legs' joint paths (the "
        "joint targets) as far as the plan's check covers them (arm and gun against the "
        "part's meshes). Joint values are the URDF's (order and sign).",
        "Still the engineer's: the cell (fixtures, other robots, fences) is not modelled, "
        "the collision meshes are simplified envelopes, the URDF's joint zero and sign must "
        "be the controller's, the tool load is a placeholder "
        f"({program.load_mass:g} kg, centre of gravity half way to the TCP), the spot data "
        "and weld schedule are placeholders: run it in simulation and at reduced speed "
        "first.",
        "Every target is an exact stop (no zone, C_PTP or CNT): a blend would leave the "
        "checked joint path. Blending is the engineer's choice, and the engineer's to check.",
    ]
    if not program.home:
        lines.append("No home in the plan: the program starts at the first target.")
    elif not program.home_planned:
        lines.append(
            "The moves between home and the route are not planned (the plan has no home "
            "legs): check them."
        )
    if program.unreachable:
        left = ", ".join(f"{jid} ({why})" for jid, why in program.unreachable)
        lines.append(f"Welds left out ({len(program.unreachable)}): {left}.")
    else:
        lines.append("Welds left out: none.")
    return lines


def wrap(lines: list[str], width: int = 88) -> list[str]:
    """Paragraphs ``lines`` wrapped at ``width`` characters (a program header's comments)."""
    import textwrap

    return [part for line in lines for part in textwrap.wrap(line, width)]


def _row(v: np.ndarray) -> str:
    return "[" + ", ".join(f"{float(x):.6g}" for x in v) + "]"


def leg_rows(
    tcp: TcpOf,
    path: np.ndarray,
    start: np.ndarray | None,
    end: np.ndarray | None,
    what: str,
) -> tuple[int, int]:
    """(a, b): the row where the retract ends (the first at ``start``) and the row where the
    approach starts (the last at ``end``); ``None`` stops: the path's first / last row."""
    pts = tcp(path)
    a, b = 0, len(path) - 1
    if start is not None:
        near = np.flatnonzero(np.linalg.norm(pts - start, axis=1) <= STOP_TOL)
        if not len(near):
            raise PlanFileError(
                f"{what}: axes_path does not pass through the leg's first stop "
                f"{_row(start)} (the linear retract ends there): no program"
            )
        a = int(near[0])
    if end is not None:
        near = np.flatnonzero(np.linalg.norm(pts - end, axis=1) <= STOP_TOL)
        if not len(near):
            raise PlanFileError(
                f"{what}: axes_path does not pass through the leg's last stop "
                f"{_row(end)} (the linear approach starts there): no program"
            )
        b = int(near[-1])
    if b < a:
        raise PlanFileError(f"{what}: axes_path reaches its last stop before its first")
    return a, b


def check_ends(path: np.ndarray, first: np.ndarray, last: np.ndarray, what: str) -> None:
    """A leg's axes path runs from ``first`` to ``last`` (degrees)."""
    for row, want, end in ((path[0], first, "start"), (path[-1], last, "end")):
        err = float(np.max(np.abs(row - want)))
        if not math.isfinite(err) or err > AXES_TOL:
            raise PlanFileError(
                f"{what}: axes_path does not {end} at the axes of its weld (or home): "
                f"{err:.4g} deg off"
            )
