"""The robot-independent program every exporter writes: targets and the moves between them.

For each joint in sequence order the torch arrives at the joint's approach point (planned with
an approach distance) or else its virtual joint (the free cell the legs were planned to),
moves straight in to the weld point (``linear``), welds, moves straight back out to the same
point (``linear``), then follows the next leg's waypoints
(``joint`` moves, or ``linear`` with ``linear_legs``). Waypoints inside a leg get the
orientation interpolated (slerp, by arc length) between the poses of the leg's two joints; the
home position takes the pose of the joint next to it.

The part frame is placed in the robot base by :class:`Frame` (``--frame x,y,z,rx,ry,rz``):
``p_base = R @ p_part + t`` with ``R = Rz(rz) @ Ry(ry) @ Rx(rx)`` (fixed axes X, Y, Z; degrees).

A plan made with a robot (``plan.robot``) becomes the planned arm motion instead
(:func:`build_arm_program`, :mod:`~weldpath.outputs.export.arm`): joint-space home, legs as
joint targets along ``axes_path``, linear into the sheet and out, every Cartesian target with
its configuration.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from weldpath.errors import ParameterError, PlanFileError
from weldpath.inputs.ids import comment
from weldpath.model.plan import Plan, PlanJoint, WeldPose
from weldpath.outputs.export.arm import (
    LOAD_MASS,
    RETRACT_SPEED,
    SHEET_SPEED,
    ArmProgram,
    JointTarget,
    TcpOf,
    check_ends,
    leg_rows,
)
from weldpath.outputs.export.safety import check_name, check_template, format_weld
from weldpath.robot.params import RobotParams
from weldpath.robot.rotations import (
    matrix_to_quaternion,
    matrix_to_wpr,
    matrix_to_zyx,
    quaternion_to_matrix,
    slerp,
    zyx_to_matrix,
)
from weldpath.util.builder import check_types

log = logging.getLogger(__name__)

#: What weldpath cannot know of a plan without a robot; every such program's header says so.
UNKNOWNS = (
    "The plan has no robot (it was made without --robot).",
    "weldpath knows the part, not the robot: it did not check the robot's kinematics,",
    "axis configuration (confdata / Status-Turn / CONFIG) or reach, nor the gun body",
    "(only the tool centre point's path is collision-free). Check every target and",
    "move in simulation before running. Joint moves between leg waypoints do not follow",
    "the straight collision-free segments exactly (export with --linear-legs for that).",
)


#: Largest frame translation, mm (the coordinate limit of the inputs, 10 km).
MAX_FRAME_OFFSET = 1e7


def normalise_angle(deg: float) -> float:
    """``deg`` in (-180, 180] (the same rotation; what every controller accepts)."""
    out = math.remainder(deg, 360.0)
    return 180.0 if out == -180.0 else out + 0.0  # (+0.0: no negative zero)


@dataclass(frozen=True)
class Frame:
    """The part frame in the robot base: translation (mm, within +-10 km) and fixed-axis X-Y-Z
    angles (deg, within +-360, kept normalised to (-180, 180])."""

    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    rx: float = 0.0
    ry: float = 0.0
    rz: float = 0.0

    def __post_init__(self) -> None:
        check_types(self)
        for name in ("x", "y", "z"):
            if abs(getattr(self, name)) > MAX_FRAME_OFFSET:
                raise ParameterError(
                    f"frame {name} = {getattr(self, name):g} mm is beyond "
                    f"+-{MAX_FRAME_OFFSET:g} mm (10 km)"
                )
        for name in ("rx", "ry", "rz"):
            if abs(getattr(self, name)) > 360:
                raise ParameterError(
                    f"frame {name} = {getattr(self, name):g} deg: give an angle within +-360 deg"
                )
            object.__setattr__(self, name, normalise_angle(getattr(self, name)))

    @classmethod
    def parse(cls, text: str) -> Frame:
        """``"x,y,z,rx,ry,rz"``; raises :class:`ParameterError` naming the problem."""
        try:
            vals = [float(v) for v in text.split(",")]
        except ValueError:
            raise ParameterError(
                f"frame must be six numbers x,y,z,rx,ry,rz, got {text!r}"
            ) from None
        if len(vals) != 6 or not all(math.isfinite(v) for v in vals):
            raise ParameterError(f"frame must be six finite numbers x,y,z,rx,ry,rz, got {text!r}")
        return cls(*vals)

    @property
    def rotation(self) -> np.ndarray:
        return zyx_to_matrix(self.rz, self.ry, self.rx)

    @property
    def translation(self) -> np.ndarray:
        return np.array([self.x, self.y, self.z])

    @property
    def identity(self) -> bool:
        return not any((self.x, self.y, self.z, self.rx, self.ry, self.rz))


@dataclass(frozen=True)
class ExportOptions:
    """Options shared by every exporter.

    Attributes
    ----------
    name
        Program / module name (sanitised per format).
    frame
        The part frame in the robot base (see the module docstring); for a plan with a robot
        it must be left at the identity (``render_plan`` sets it from ``robot.base``).
    weld_template
        The line written at every weld, with ``{target}`` (the weld target's name), ``{id}``
        (the joint id) and ``{n}`` (1-based position in the sequence); ``None``: a marked
        comment line.
    linear_legs
        Linear moves along the legs instead of joint moves.
    """

    name: str = "weldpath"
    frame: Frame = field(default_factory=Frame)
    weld_template: str | None = None
    linear_legs: bool = False

    def __post_init__(self) -> None:
        check_types(self)
        check_name(self.name)
        if self.weld_template is not None:
            check_template(self.weld_template)


@dataclass(frozen=True)
class Target:
    """A TCP pose of the program, in the part frame."""

    name: str
    position: np.ndarray  #: (3,) mm
    rotation: np.ndarray  #: (3, 3), columns = tool x, y, z
    comment: str = ""
    #: with a robot: the arm's configuration labels at this target (``poses[].configuration``)
    configuration: dict[str, Any] | None = None

    def in_base(self, frame: Frame) -> tuple[np.ndarray, np.ndarray]:
        """(position, rotation) in the robot base."""
        r = frame.rotation
        return r @ self.position + frame.translation, r @ self.rotation

    def quaternion(self, frame: Frame | None = None) -> np.ndarray:
        rot = self.rotation if frame is None else self.in_base(frame)[1]
        return matrix_to_quaternion(rot)

    def zyx(self, frame: Frame | None = None) -> tuple[float, float, float]:
        rot = self.rotation if frame is None else self.in_base(frame)[1]
        return matrix_to_zyx(rot)

    def wpr(self, frame: Frame | None = None) -> tuple[float, float, float]:
        rot = self.rotation if frame is None else self.in_base(frame)[1]
        return matrix_to_wpr(rot)


@dataclass(frozen=True)
class Step:
    """One instruction: ``joint``/``linear`` move to ``target``, ``axes`` (a joint-space move
    to the joint target ``target``), or ``weld`` at it.

    ``zone``: the move may blend into the next (leg waypoints), else it stops exactly.
    ``speed`` (with a robot): ``"leg"``, ``"sheet"`` (into the sheet) or ``"retract"``.
    """

    kind: str
    target: str
    joint_id: str = ""
    n: int = 0
    zone: bool = False
    comment: str = ""
    speed: str = ""


@dataclass(frozen=True)
class Program:
    """Targets (by name, in first-use order) and steps, with the speeds to use."""

    targets: dict[str, Target]
    steps: tuple[Step, ...]
    robot: RobotParams
    welds: tuple[tuple[str, WeldPose], ...]  #: (weld target name, pose) in sequence order
    source: str = ""  #: one line describing the plan
    #: with a robot: the joint targets (by name, in first-use order) and the arm's data
    joints: dict[str, JointTarget] = field(default_factory=dict)
    arm: ArmProgram | None = None

    def weld_line(self, step: Step, options: ExportOptions, default: str, fmt: str) -> str:
        """The weld instruction of ``step``: the user's template (checked, with safe values,
        :mod:`~weldpath.outputs.export.safety`) or the comment ``default`` (the id made safe
        for a comment of ``fmt``)."""
        if options.weld_template is not None:
            return format_weld(options.weld_template, step.target, step.joint_id, step.n)
        return default.format(target=step.target, id=comment(step.joint_id, fmt), n=step.n)


def robot_params(plan: Plan) -> RobotParams:
    """The robot parameters recorded in the plan (``parameters.config.robot``), or defaults."""
    raw = (
        plan.parameters.get("config", {}).get("robot")
        if isinstance(plan.parameters.get("config"), dict)
        else None
    )
    if not isinstance(raw, dict):
        return RobotParams()
    known = {f.name for f in dataclasses.fields(RobotParams)}
    values: dict[str, Any] = {
        k: (tuple(v) if isinstance(v, list) else v)
        for k, v in raw.items()
        if k in known and v is not None
    }
    try:
        return RobotParams(**values)
    except (ParameterError, TypeError) as exc:
        raise PlanFileError(f"parameters.config.robot: {exc}") from None


def build_program(plan: Plan, options: ExportOptions | None = None) -> Program:
    """The program of ``plan`` (annotated with poses first if it has none)."""
    from weldpath.robot import annotate

    opts = options or ExportOptions()
    params = robot_params(plan)
    if not plan.poses:
        plan = annotate(plan, params)
    poses = {p.id: p for p in plan.poses}
    missing = [j for j in plan.sequence if j not in poses]
    if missing:
        raise PlanFileError(f"poses: no pose for joint(s) {', '.join(missing)}")
    index = {jid: k + 1 for k, jid in enumerate(plan.sequence)}
    if plan.robot is not None:
        return build_arm_program(plan, params, poses, index)
    targets: dict[str, Target] = {}
    steps: list[Step] = []
    welds: list[tuple[str, WeldPose]] = []
    leg_move = "linear" if opts.linear_legs else "joint"

    def rot(pose: WeldPose) -> np.ndarray:
        return quaternion_to_matrix(pose.quaternion)

    def add(t: Target) -> str:
        targets[t.name] = t
        return t.name

    def stop(jid: str) -> str:
        """The target the legs reach at ``jid``: its approach point or virtual joint, or the
        weld point itself when they coincide (no mesh, no approach)."""
        joint = plan.joint(jid)
        k = index[jid]
        return f"pW{k}" if np.linalg.norm(_stop(joint) - joint.position) < 1e-9 else f"pA{k}"

    def visit(jid: str, first: bool) -> None:
        k, pose, joint = index[jid], poses[jid], plan.joint(jid)
        weld = add(Target(f"pW{k}", pose.position.copy(), rot(pose), f"weld joint {jid}"))
        above = stop(jid)
        if above != weld:
            what = "approach point" if joint.approach is not None else "virtual joint"
            add(Target(above, _stop(joint), rot(pose), f"{what} of {jid}"))
        if first:
            steps.append(Step(leg_move, above, jid, k, comment=f"to joint {jid}"))
        if above != weld:
            steps.append(Step("linear", weld, jid, k, comment=f"approach joint {jid}"))
        steps.append(Step("weld", weld, jid, k))
        if above != weld:
            steps.append(Step("linear", above, jid, k, comment=f"retract from joint {jid}"))
        welds.append((weld, pose))

    first = True
    for m, leg in enumerate(plan.legs, start=1):
        a = poses.get(leg.from_id) or poses[leg.to_id]  # home takes its neighbour's pose
        b = poses.get(leg.to_id) or poses[leg.from_id]
        wp = np.asarray(leg.waypoints, dtype=np.float64)
        if leg.from_id in poses and first:
            visit(leg.from_id, True)
        elif first:  # from home
            steps.append(
                Step(leg_move, add(Target("pHome", wp[0].copy(), rot(b), "home")), comment="home")
            )
        first = False
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(wp, axis=0), axis=1))])
        total = float(s[-1]) if s[-1] > 0 else 1.0
        for i in range(1, len(wp) - 1):
            q = slerp(a.quaternion, b.quaternion, float(s[i]) / total)
            name = add(
                Target(
                    f"pL{m}_{i}",
                    wp[i].copy(),
                    quaternion_to_matrix(q),
                    f"leg {leg.from_id}-{leg.to_id}",
                )
            )
            steps.append(Step(leg_move, name, zone=True))
        if leg.to_id in poses:
            closing = plan.closed and m == len(plan.legs)
            k = index[leg.to_id]
            steps.append(
                Step(
                    leg_move,
                    stop(leg.to_id),
                    leg.to_id,
                    k,
                    comment=("back to" if closing else "to") + f" joint {leg.to_id}",
                )
            )
            if not closing:
                visit(leg.to_id, False)
        else:
            steps.append(Step(leg_move, "pHome", comment="home"))
    if not plan.legs and plan.sequence:  # a single joint
        visit(plan.sequence[0], True)
    return Program(targets, tuple(steps), params, tuple(welds), describe(plan))


def describe(plan: Plan) -> str:
    """The program's one-line description of the plan."""
    return f"{len(plan.sequence)} welds, route {plan.total_length:.1f} mm" + (
        f", cycle time {plan.cycle_time.total:.2f} s" if plan.cycle_time else ""
    )


def _stop(joint: PlanJoint) -> np.ndarray:
    """Where the legs reach a sequenced joint (a copy); a plan file whose sequence names a
    joint without a virtual joint is refused."""
    if joint.stop is None:
        raise PlanFileError(f"joint {joint.id} is in the sequence but has no virtual joint")
    return np.array(joint.stop, dtype=np.float64)


def build_arm_program(
    plan: Plan, params: RobotParams, poses: dict[str, WeldPose], index: dict[str, int]
) -> Program:
    """The program of a plan with a robot (:mod:`~weldpath.outputs.export.arm`): weld and stop
    targets with their configurations, legs as joint targets along ``axes_path``, joint-space
    home at both ends. Every target is an exact stop whatever ``params.blend`` says: a
    controller's blend (zone, ``C_PTP``, ``CNT``) would leave the joint path the plan's check
    proved, and no controller documents where its blend curve runs in joint space."""
    r = plan.robot
    assert r is not None
    if params.blend > 0:
        log.warning(
            "the program of a plan with a robot stops exactly at every joint target: blend "
            "%g mm is not used (a blend would leave the checked joint path)",
            params.blend,
        )
        params = dataclasses.replace(params, blend=0.0)
    tcp = TcpOf(plan)
    targets: dict[str, Target] = {}
    joints: dict[str, JointTarget] = {}
    steps: list[Step] = []
    welds: list[tuple[str, WeldPose]] = []
    axes: dict[str, np.ndarray] = {}
    for jid in plan.sequence:
        pose = poses[jid]
        if pose.axes is None or not pose.configuration:
            raise PlanFileError(f"joint {jid}: the plan has a robot but no axes or configuration")
        axes[jid] = np.asarray(pose.axes, dtype=np.float64)
    home = None if r.home is None else np.asarray(r.home, dtype=np.float64)
    home_legs = any("home" in (leg.from_id, leg.to_id) for leg in plan.legs)
    if home is None and home_legs:  # (the legs' own home, their first or last row)
        hleg = next(leg for leg in plan.legs if "home" in (leg.from_id, leg.to_id))
        if hleg.axes_path is not None:
            hpath = np.asarray(hleg.axes_path, dtype=np.float64)
            home = hpath[0] if hleg.from_id == "home" else hpath[-1]
    if home is not None:
        joints["jHome"] = JointTarget("jHome", home, "home")

    def stop_name(jid: str) -> str:
        joint, k = plan.joint(jid), index[jid]
        return f"pW{k}" if np.linalg.norm(_stop(joint) - joint.position) < 1e-9 else f"pA{k}"

    def visit(jid: str) -> None:
        k, pose, joint = index[jid], poses[jid], plan.joint(jid)
        rot = quaternion_to_matrix(pose.quaternion)
        conf = dict(pose.configuration or {})
        weld = f"pW{k}"
        targets[weld] = Target(weld, pose.position.copy(), rot, f"weld joint {jid}", conf)
        above = stop_name(jid)
        if above != weld:
            what = "approach point" if joint.approach is not None else "virtual joint"
            targets[above] = Target(above, _stop(joint), rot, f"{what} of {jid}", conf)
        steps.append(Step("linear", weld, jid, k, comment=f"into joint {jid}", speed="sheet"))
        steps.append(Step("weld", weld, jid, k))
        if above != weld:
            steps.append(
                Step("linear", above, jid, k, comment=f"retract from {jid}", speed="retract")
            )
        welds.append((weld, pose))

    def ends(jid: str) -> np.ndarray | None:
        """Where the joint path of a leg meets ``jid``'s retract or approach (None: home)."""
        if jid == "home":
            return None
        joint = plan.joint(jid)
        stop = _stop(joint)
        return None if np.linalg.norm(stop - joint.position) < 1e-9 else stop

    placed: dict[str, tuple[np.ndarray, dict[str, Any]]] = {}
    stop_rows: list[tuple[str, np.ndarray, str]] = []

    def place_stop(jid: str, row: np.ndarray, what: str) -> None:
        """The stop target of ``jid`` takes the pose and configuration of the path's row there,
        so the linear retract and approach end exactly where the joint path starts; the legs
        on both sides of a weld must agree on them."""
        name = stop_name(jid)
        rot = tcp.pose(row)[:3, :3].copy()
        conf = tcp.labels(row)
        if name in placed:
            if np.abs(placed[name][0] - rot).max() > 1e-6 or placed[name][1] != conf:
                raise PlanFileError(
                    f"{what}: axes_path reaches the stop of {jid} in another orientation or "
                    "configuration than the leg on its other side"
                )
            return
        placed[name] = (rot, conf)
        targets[name] = dataclasses.replace(targets[name], rotation=rot, configuration=conf)

    if home is not None:
        steps.append(Step("axes", "jHome", comment="home", speed="leg"))
    if plan.sequence and (not plan.legs or plan.legs[0].from_id != "home"):
        first = plan.sequence[0]
        # the first target: a joint move with the weld's configuration (not planned from home)
        steps.append(
            Step(
                "joint",
                stop_name(first),
                first,
                index[first],
                comment="to the first joint",
                speed="leg",
            )
        )
    if not plan.legs and plan.sequence:
        visit(plan.sequence[0])
    for m, leg in enumerate(plan.legs, start=1):
        what = f"leg {m - 1} ({leg.from_id} -> {leg.to_id})"
        if leg.axes_path is None:
            raise PlanFileError(f"{what}: no axes_path (the arm's path is not proven)")
        path = np.asarray(leg.axes_path, dtype=np.float64)
        if path.ndim != 2 or path.shape[1] != 6 or len(path) < 2:
            raise PlanFileError(f"{what}: axes_path must be (k >= 2, 6), got {path.shape}")
        first_axes = home if leg.from_id == "home" else axes[leg.from_id]
        last_axes = home if leg.to_id == "home" else axes[leg.to_id]
        assert first_axes is not None and last_axes is not None
        check_ends(path, first_axes, last_axes, what)
        if m == 1 and leg.from_id != "home":
            visit(leg.from_id)
        a, b = leg_rows(tcp, path, ends(leg.from_id), ends(leg.to_id), what)
        if ends(leg.from_id) is not None:
            stop_rows.append((leg.from_id, path[a], what))
        if leg.to_id != "home" and ends(leg.to_id) is not None:
            stop_rows.append((leg.to_id, path[b], what))
        last = b if leg.to_id != "home" else len(path) - 1
        for i in range(a + 1, last + 1):
            if leg.to_id == "home" and i == len(path) - 1:
                steps.append(Step("axes", "jHome", comment="home", speed="leg"))
                break
            name = f"jL{m}_{i}"
            joints[name] = JointTarget(name, path[i].copy(), f"leg {leg.from_id}-{leg.to_id}")
            note = f"to joint {leg.to_id}" if i == last else ""
            steps.append(Step("axes", name, comment=note, speed="leg"))
        if leg.to_id != "home":
            closing = plan.closed and m == len(plan.legs)
            if not closing:
                visit(leg.to_id)
    if home is not None and (not plan.legs or plan.legs[-1].to_id != "home"):
        steps.append(Step("axes", "jHome", comment="home", speed="leg"))
    for jid, row, what in stop_rows:
        place_stop(jid, row, what)
    unreachable = tuple((u.id, u.reason) for u in plan.unreachable)
    kuka_tool, kuka_flange = tcp.kuka_tool()
    t = np.asarray(r.tool, dtype=np.float64)
    arm = ArmProgram(
        name=r.name,
        urdf=Path(r.urdf.path).name,
        base=np.asarray(r.base, dtype=np.float64),
        tool=t,
        load_mass=LOAD_MASS,
        load_cog=t[:3] / 2.0,
        home=home is not None,
        home_planned=home_legs,
        unreachable=unreachable,
        margin=float(r.margin),
        kuka_tool=kuka_tool,
        kuka_flange=kuka_flange,
        sheet_speed=min(params.speed, SHEET_SPEED),
        retract_speed=min(params.speed, RETRACT_SPEED),
    )
    return Program(targets, tuple(steps), params, tuple(welds), describe(plan), joints, arm)


def split_steps(steps: tuple[Step, ...], max_steps: int) -> list[tuple[Step, ...]]:
    """``steps`` in parts of at most ``max_steps`` each, cut only after a retract (or a weld
    without one: the arm stands still, so every part starts where the one before ended); a stretch
    between two retracts longer than ``max_steps`` stays whole."""
    cuts = [
        i + 1
        for i, s in enumerate(steps[:-1])
        if s.speed == "retract" or (s.kind == "weld" and steps[i + 1].kind in ("axes", "joint"))
    ]
    parts: list[tuple[Step, ...]] = []
    start = 0
    last = 0
    for cut in [*cuts, len(steps)]:
        if cut - start > max_steps and last > start:
            parts.append(steps[start:last])
            start = last
        last = cut
    parts.append(steps[start:])
    return [p for p in parts if p]


def used(program: Program, steps: tuple[Step, ...]) -> tuple[list[Target], list[JointTarget]]:
    """The Cartesian and joint targets ``steps`` move to, in the program's order."""
    names = {s.target for s in steps if s.kind != "weld"}
    return (
        [t for n, t in program.targets.items() if n in names],
        [j for n, j in program.joints.items() if n in names],
    )
