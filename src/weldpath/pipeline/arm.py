"""The arm stage: a real robot arm reaches every weld (issue 16, first step).

With ``--robot NAME|FILE.urdf`` (``[arm] name``) the robot stands at ``--robot-base x,y,z,rz``
(``[arm] base``, the base link in the part frame; ``auto``: where it reaches the most welds,
the best bases ranked by the welds reached with the arm clear, :func:`place_arm`) and
carries the TCP on its flange:

* **Tool.** The point torch is a straight tool along flange z: the TCP ``tool_length`` mm
  (default 300) out of the flange, its axes the flange's. A gun is mounted with its back on
  the flange, the electrode axis across the flange axis: the gun's TCP frame (its mesh
  coordinates through the gun's ``tcp``) sits ``tool_length`` mm out of the flange (default:
  the back of the gun mesh, its largest x in the TCP frame; the throat opens towards -x), the
  flange z axis along the gun's -x, flange x along the electrode axis (gun z), flange y along
  gun y. ``gun_mount`` (the gun mesh's frame in the flange frame) is ``tool · tcp⁻¹``.
* **Candidates.** Without a gun the weld pose turned about the tool axis over the whole turn
  (``rotations`` steps). With a gun the gun's chosen pose first, then that pose turned about
  the electrode axis over the gun's free intervals.
* **Reach** (:func:`weldpath.robot.reach.reach_at_welds`). A weld with no usable arm pose is
  unreachable: ``out of reach`` or ``joint limits``. With a workpiece mesh (and
  ``check_collisions``) every pose must also keep the arm links clear of the part and of the
  arm itself (:meth:`weldpath.robot.collision.ArmScene.clear`, the gun exempt: the gun stage
  proves the gun at the weld pose); a weld whose every such pose collides is ``arm
  collides``. With a gun, a weld keeps the gun's
  chosen pose when the arm serves it, else the arm-served turn nearest to it that the whole
  gun is proven clear at (:func:`weldpath.environment.gun_access.verify_weld_pose`); the gun's
  approach is then searched from that pose, so the weld pose, the gun and the arm agree.
* **Configurations** after sequencing (:func:`weldpath.robot.reach.choose_configurations`,
  in route order, from the home): each weld pose in ``poses[]`` becomes the arm's (for the
  point torch the chosen turn) and gets ``axes`` (degrees) and ``configuration``.
* **Home**: ``[arm] home``, else the robot's own (``limits.toml`` ``[home]``), else a derived
  one (:func:`weldpath.robot.placement.home_configuration`); recorded as ``robot.home``.

The joint-space legs follow in :mod:`weldpath.pipeline.arm_legs`, on
:attr:`ArmStage.scene` (the arm's collision scene, built once).
"""

from __future__ import annotations

import dataclasses
import hashlib
import logging
import math
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from weldpath.errors import ParameterError
from weldpath.model.plan import (
    REASON_APPROACH,
    REASON_ARM_COLLIDES,
    REASON_JOINT_LIMITS,
    REASON_OUT_OF_REACH,
    ArmRecord,
    FileRef,
    Plan,
    PlanJoint,
    Unreachable,
)
from weldpath.model.statistics import ArmStats
from weldpath.robot.candidates import rz_matrix, torch_candidates, turned_candidates
from weldpath.robot.collision import ArmCollisionParams
from weldpath.robot.motion.params import ArmLegParams
from weldpath.robot.reach import (
    ARM_COLLIDES,
    JOINT_LIMITS,
    OUT_OF_REACH,
    Placement,
    ReachParams,
    WeldReach,
)
from weldpath.util.builder import check_types

log = logging.getLogger(__name__)

#: the point torch's default length, flange to TCP along flange z, mm (weldpath's choice: a
#: typical straight spot-welding or MIG torch with its holder)
TORCH_LENGTH = 300.0

assert (OUT_OF_REACH, JOINT_LIMITS, ARM_COLLIDES) == (
    REASON_OUT_OF_REACH,
    REASON_JOINT_LIMITS,
    REASON_ARM_COLLIDES,
)


@dataclass(frozen=True)
class ArmParams:
    """The ``[arm]`` section: which robot, where it stands and what it carries.

    Attributes
    ----------
    name
        A built-in robot (``kr210``, ``irb6700``, ``r2000ic``) or a URDF file; ``None``
        (default): no arm stage, the plan has TCP poses only (as before issue 16).
    flange, base_link
        The URDF's flange link (default ``tool0``, the ROS-Industrial flange) and base link
        (default the URDF's root).
    base
        ``(x, y, z, rz)``: the base link in the part frame, mm and degrees about the part's z
        (``--robot-base``); ``"auto"``: where the robot reaches the most welds
        (:func:`weldpath.robot.placement.search_base`, ``--robot-base auto``, the demo's
        default).
    base_z, base_step
        With ``base = "auto"``: the base's height (``None``: the part's floor level, its
        lowest point) and the coarse grid step of the search, mm
        (:class:`~weldpath.robot.placement.PlacementParams`).
    base_clear
        With ``base = "auto"``, a workpiece mesh and ``check_collisions``: how many of the
        best bases are ranked by the welds they serve with the arm clear (8, about 0.5-1.5 s
        each on a car body; 0: the IK count only; ``PlacementParams.clear_top``).
    home
        The joint-space home, 6 degrees in the URDF's order and sign; ``None``: the robot's
        own (``limits.toml`` ``[home]``; a URDF without one gets
        :func:`weldpath.robot.placement.home_configuration`'s).
    tool_length
        Flange to TCP, mm (module docstring); ``None``: 300 for the point torch, the gun's
        depth behind its TCP for a gun.
    rotations
        Candidate turns about the tool axis per weld over the whole turn (point torch) or the
        sample step ``360 / rotations`` inside the gun's free intervals.
    reach
        The reach rule and the configuration costs
        (:class:`~weldpath.robot.reach.ReachParams`: 2 degree limit margin, ``|sin theta5|``
        at least 0.1, ...).
    collision
        The arm's collision rule (:class:`~weldpath.robot.collision.ArmCollisionParams`:
        links 10 mm from the part, links not touching each other, 0.5 degree samples along
        joint-space moves); with a gun its ``gun_clearance`` is the gun's (``[gun]``).
    check_collisions
        Refuse arm poses whose links collide (default on; only with a workpiece mesh).
    legs
        The joint-space legs (``[arm.legs]``,
        :class:`~weldpath.robot.motion.params.ArmLegParams`: the TCP guide's steps,
        RRT-Connect's budget, :mod:`weldpath.pipeline.arm_legs`).
    """

    name: str | None = None
    flange: str = "tool0"
    base_link: str | None = None
    base: tuple[float, float, float, float] | Literal["auto"] = (0.0, 0.0, 0.0, 0.0)
    tool_length: float | None = None
    rotations: int = 36
    reach: ReachParams = field(default_factory=ReachParams)
    base_z: float | None = None
    base_step: float = 250.0
    base_clear: int = 8
    home: tuple[float, ...] | None = None
    collision: ArmCollisionParams = field(default_factory=ArmCollisionParams)
    check_collisions: bool = True
    legs: ArmLegParams = field(default_factory=ArmLegParams)

    def __post_init__(self) -> None:
        if not isinstance(self.base, str):
            object.__setattr__(self, "base", tuple(float(v) for v in self.base))
        check_types(self)
        if not isinstance(self.base, str) and (
            len(self.base) != 4 or not all(math.isfinite(v) for v in self.base)
        ):
            raise ParameterError(
                f"arm base must be four finite numbers x, y, z, rz or 'auto': {self.base}"
            )
        if self.home is not None and (
            len(self.home) != 6 or not all(math.isfinite(v) for v in self.home)
        ):
            raise ParameterError(f"arm home must be six finite angles (degrees): {self.home}")
        _ = self.placement  # (checks base_z and base_step)
        if self.tool_length is not None and not 0 < self.tool_length < 5000:
            raise ParameterError(f"arm tool_length must be in (0, 5000) mm: {self.tool_length}")
        if not 1 <= self.rotations <= 3600:
            raise ParameterError(f"arm rotations must be in 1..3600, got {self.rotations}")

    @property
    def placement(self) -> Any:
        """The search's :class:`~weldpath.robot.placement.PlacementParams`."""
        from weldpath.robot.placement import PlacementParams

        return PlacementParams(height=self.base_z, step=self.base_step, clear_top=self.base_clear)


def parse_base(text: str) -> tuple[float, float, float, float] | Literal["auto"]:
    """``--robot-base x,y,z,rz`` as four floats, or ``auto`` (ParameterError otherwise)."""
    from weldpath.robot.reach import base_from_xyzrz

    if text.strip().lower() == "auto":
        return "auto"
    base_from_xyzrz(text)  # (the one parser of the format: raises with the message)
    x, y, z, rz = (float(v) for v in text.split(","))
    return (x, y, z, rz)


def base_matrix(base: Sequence[float]) -> np.ndarray:
    """The base link in the part frame of ``(x, y, z, rz)``."""
    t = rz_matrix(float(base[3]))
    t[:3, 3] = base[:3]
    return t


def tool_frames(p: ArmParams, gun: Any | None) -> tuple[np.ndarray, np.ndarray | None]:
    """(tool, gun_mount): the TCP and the gun mesh's frame in the flange frame (module
    docstring); ``gun_mount`` is ``None`` for the point torch."""
    tool = np.eye(4)
    if gun is None:
        tool[2, 3] = TORCH_LENGTH if p.tool_length is None else p.tool_length
        return tool, None
    from weldpath.inputs.gun.model import matrix_of_quaternion

    depth = float(gun.in_tcp_frame().reshape(-1, 3)[:, 0].max())
    length = depth if p.tool_length is None else p.tool_length
    # columns: the gun's (TCP frame's) x, y, z in the flange frame
    tool[:3, :3] = [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]
    tool[2, 3] = length
    tcp = np.eye(4)
    tcp[:3, :3] = matrix_of_quaternion(np.asarray(gun.tcp_quaternion, dtype=np.float64))
    tcp[:3, 3] = gun.tcp_position
    return tool, tool @ np.linalg.inv(tcp)


@dataclass
class ArmStage:
    """The arm of one run: the kinematics, placement and every weld's candidates and reach."""

    kin: Any  #: weldpath.robot.kinematics.ArmKinematics
    placement: Placement
    params: ArmParams
    gun_mount: np.ndarray | None
    candidates: dict[str, np.ndarray] = field(default_factory=dict)  #: (C, 4, 4) TCP poses
    reaches: dict[str, WeldReach] = field(default_factory=dict)
    home: np.ndarray | None = None  #: (6,) rad, the joint-space home
    placed: Any = None  #: the search's PlacementResult with ``base = "auto"``
    #: the arm's collision scene (weldpath.robot.collision.ArmScene), None without a mesh
    scene: Any = None

    def clear_test(self) -> Any:
        """The reach's collision test (``None`` without a scene): the links clear at a weld
        pose, the gun exempt (the gun stage proves it there); the point torch's body clear
        of the part with its tip's exempt ball cut out (``ArmScene.clear``)."""
        if self.scene is None:
            return None
        scene = self.scene
        return lambda q: scene.clear(q, gun_exempt=True)


def arm_scene(
    stage: ArmStage, workpiece: Any, gun: Any | None = None, gun_clearance: float | None = None
) -> Any:
    """Build the stage's collision scene once (``stage.scene``) against ``workpiece`` (a
    Workpiece, a coal Collider or the gun stage's GunScene), with ``gun`` (a Gun) on the
    flange; ``None`` when ``check_collisions`` is off."""
    if not stage.params.check_collisions:
        return None
    if stage.scene is None:
        stage.scene = _scene_at(stage, stage.placement.base, workpiece, gun, gun_clearance)
    return stage.scene


def part_collider(workpiece: Any) -> Any:
    """``workpiece`` as the arm scene takes it: a Workpiece becomes a coal Collider (its
    meshes' names in the messages), built once; a Collider or a GunScene as is."""
    from weldpath.environment.collision import Collider

    if hasattr(workpiece, "sources"):
        names = [s.path.name for s in workpiece.sources]
        return Collider.of_workpiece(workpiece.triangles, workpiece.mesh_index, names)
    return workpiece


def _scene_at(
    stage: ArmStage,
    base: np.ndarray,
    workpiece: Any,
    gun: Any | None,
    gun_clearance: float | None,
) -> Any:
    """The arm's collision scene with the base link at ``base`` (4 x 4)."""
    from weldpath.robot.collision import ArmScene

    params = stage.params.collision
    if gun_clearance is not None:
        params = dataclasses.replace(params, gun_clearance=float(gun_clearance))
    tri = None if gun is None else gun.triangles
    torch = stage.placement.tool if gun is None else None  # the point torch's body
    return ArmScene.build(
        stage.kin.model,
        base,
        part_collider(workpiece),
        tri,
        stage.gun_mount,
        params,
        torch_tool=torch,
    )


def make_arm(p: ArmParams, gun_name: str | None) -> ArmStage:
    """Load the robot and place it (``p.name`` must be set)."""
    from weldpath.inputs.robot import load_robot
    from weldpath.robot.kinematics import ArmKinematics

    assert p.name is not None
    model = load_robot(p.name, flange=p.flange, base_link=p.base_link)
    gun = None
    if gun_name is not None:
        from weldpath.inputs.gun import get_gun

        gun = get_gun(gun_name)
    from weldpath.robot.placement import home_configuration

    tool, mount = tool_frames(p, gun)
    kin = ArmKinematics(model)
    base = base_matrix((0.0, 0.0, 0.0, 0.0) if isinstance(p.base, str) else p.base)
    home = home_configuration(kin, p.home, p.reach.singular)
    return ArmStage(kin, Placement(base, tool), p, mount, home=home)


def place_arm(
    stage: ArmStage,
    candidates: Sequence[np.ndarray],
    triangles: np.ndarray | None,
    workpiece: Any | None = None,
    gun: Any | None = None,
    gun_clearance: float | None = None,
) -> None:
    """With ``base = "auto"``: search the base that reaches the most welds
    (:func:`weldpath.robot.placement.search_base`) over their candidate TCP poses and put
    the robot there; otherwise nothing. With ``workpiece`` (a Collider or the gun stage's
    GunScene, :func:`part_collider`) and ``check_collisions`` the best bases are ranked by
    the welds they serve with the arm clear (an arm scene per base, built on that collider:
    about 0.05 s each), the test of the reach stage (:meth:`ArmStage.clear_test`)."""
    from weldpath.robot.placement import search_base

    if not isinstance(stage.params.base, str):
        return
    if not len(candidates):
        log.warning("placement of %s: no weld to place it for: base 0,0,0,0", stage.kin.model.name)
        return
    clear_at = None
    if workpiece is not None and stage.params.check_collisions:

        def clear_at(base: np.ndarray) -> Any:
            scene = _scene_at(stage, base, workpiece, gun, gun_clearance)
            return lambda q: scene.clear(q, gun_exempt=True)

    found = search_base(
        stage.kin,
        stage.placement.tool,
        candidates,
        stage.params.reach,
        stage.params.placement,
        triangles,
        clear_at=clear_at,
    )
    stage.placed = found
    stage.placement = Placement(base_matrix(found.base), stage.placement.tool)


def _reason_note(jid: str, reason: str) -> str:
    if reason == OUT_OF_REACH:
        return f"joint {jid}: out of the robot's reach at every tool turn"
    if reason == ARM_COLLIDES:
        return (
            f"joint {jid}: every arm pose that reaches it puts the arm links in collision "
            "with the part or with the arm itself"
        )
    return (
        f"joint {jid}: the robot reaches it only beyond its joint limits (or at the wrist "
        "singularity)"
    )


def torch_reach(
    stage: ArmStage,
    ids: Sequence[str],
    positions: np.ndarray,
    normals: Sequence[np.ndarray],
    workpiece: Any | None = None,
) -> tuple[tuple[Unreachable, ...], tuple[str, ...]]:
    """Reach of the point torch's candidates at every weld; the unreachable ones and notes.
    With ``base = "auto"`` the robot is placed first (:func:`place_arm`, beside the part's
    triangles); with ``workpiece`` (the part's meshes) the arm links must be clear
    (:func:`arm_scene`, built at the placed base)."""
    from weldpath.robot.reach import reach_at_welds

    cands = [torch_candidates(x, n, stage.params.rotations) for x, n in zip(positions, normals)]
    fixed = None if workpiece is None else part_collider(workpiece)  # (built once)
    place_arm(stage, cands, None if workpiece is None else workpiece.triangles, fixed)
    if fixed is not None:
        arm_scene(stage, fixed)
    reaches = reach_at_welds(
        stage.kin, stage.placement, cands, stage.params.reach, clear=stage.clear_test()
    )
    lost, notes = [], []
    for jid, c, r in zip(ids, cands, reaches):
        if r.reason is not None:
            lost.append(Unreachable(jid, r.reason))
            notes.append(_reason_note(jid, r.reason))
        else:
            stage.candidates[jid] = c
            stage.reaches[jid] = r
    log.info(
        "arm %s: %d of %d welds reachable", stage.kin.model.name, len(ids) - len(lost), len(ids)
    )
    return tuple(lost), tuple(notes)


def torch_normals(
    ids: Sequence[str],
    positions: np.ndarray,
    normals: Sequence[np.ndarray | None],
    virtual: np.ndarray,
    triangles: np.ndarray | None,
) -> list[np.ndarray]:
    """The normals the plan's poses will use (:func:`weldpath.robot.poses.joint_normals`)."""
    from weldpath.robot.poses import joint_normals

    joints = [
        PlanJoint(jid, np.asarray(x), np.asarray(v), None if n is None else np.asarray(n))
        for jid, x, n, v in zip(ids, positions, normals, virtual)
    ]
    return [n for n, _ in joint_normals(joints, triangles)]


def adjust_gun_poses(
    stage: ArmStage,
    access: Sequence[Any],
    scene: Any,
    gun: Any,
    gun_params: Any,
    normals: np.ndarray,
) -> tuple[list[Any], dict[str, tuple[str, str]]]:
    """The gun's accesses with each pose one the arm serves (module docstring), and the
    welds the arm cannot serve: id -> (reason, note). A weld the arm serves at none of the
    chosen pose's free turns gets every clear candidate of the gun's search (all turns and
    tilts, :func:`weldpath.environment.gun_access.search_weld`), as ``weldpath check``
    re-derives it. A pose counts as served only with the configurations whose joint path
    follows the gun's straight approach (retract) there clear of the part
    (:func:`_approach_configurations`, at most :data:`APPROACH_TRIES` poses per weld); a weld
    with none is ``approach move not clear``."""
    from weldpath.environment.gun_access import rotation_angle_deg, search_weld, verify_weld_pose
    from weldpath.robot.reach import reach_at_welds

    rp = stage.params.reach
    todo = [(k, a) for k, a in enumerate(access) if a.pose is not None]
    cands = [
        turned_candidates(a.pose, a.rotation, a.free_intervals, stage.params.rotations)
        for _, a in todo
    ]
    place_arm(
        stage,
        [c for c, _ in cands],
        scene.collider.fixed.triangles,
        scene,
        gun,
        gun_params.gun_clearance,
    )
    arm_scene(stage, scene, gun, gun_params.gun_clearance)  # (at the placed base)
    clear = stage.clear_test()
    reaches = reach_at_welds(stage.kin, stage.placement, [c for c, _ in cands], rp, clear=clear)
    lost: dict[str, tuple[str, str]] = {}
    changed: dict[str, Any] = {}
    blocked: set[str] = set()  # (served, but no configuration follows the approach)
    tried: Counter[str] = Counter()  # (poses whose approach the arm was tried along)
    prefer: np.ndarray | None = None  # (the last weld's approach, as the gun stage prefers it)
    last: np.ndarray | None = None  # (the last weld's chosen rotation)
    for (k, a), (poses, turn), r in zip(todo, cands, reaches):
        pick, margin, usable, move = None, a.margin, None, None
        if r.reason is None:
            served = np.unique(r.candidate)
            # nearest the previous weld's pose first (neighbours alike, so the legs between
            # them need not turn the gun), else nearest the gun's own choice
            away = (
                np.abs(turn[served])
                if last is None
                else rotation_angle_deg(last, poses[served][:, :3, :3])
            )
            for c in served[np.argsort(away, kind="stable")]:
                verdict = (
                    None
                    if c == 0
                    else verify_weld_pose(scene, gun, poses[c], poses[c][:3, 3], gun_params)
                )
                if verdict is not None and not verdict.clear:
                    continue
                if tried[a.id] >= APPROACH_TRIES:
                    break
                tried[a.id] += 1
                usable, move = _approach_configurations(
                    stage, scene, gun_params, poses[c], r, int(c), prefer
                )
                if usable is not None and not usable.any():
                    blocked.add(a.id)
                    continue
                pick = int(c)
                margin = a.margin if verdict is None else verdict.margin
                break
        if pick is None:  # every clear candidate of the search, proven clear again
            w = search_weld(scene, a.pose[:3, 3], normals[k], gun_params)
            poses = np.array(
                [
                    t
                    for t in w.poses()[w.clear]
                    if verify_weld_pose(scene, gun, t, t[:3, 3], gun_params).clear
                ]
            ).reshape(-1, 4, 4)
            turn = np.full(len(poses), np.nan)
            r = reach_at_welds(stage.kin, stage.placement, [poses], rp, clear=clear)[0]
            if r.reason is not None or not len(poses):
                reason = r.reason or JOINT_LIMITS
                lost[a.id] = (reason, _reason_note(a.id, reason))
                continue
            usable = None
            for c in np.unique(r.candidate)[: max(1, APPROACH_TRIES - tried[a.id])]:
                tried[a.id] += 1
                usable, move = _approach_configurations(
                    stage, scene, gun_params, poses[c], r, int(c), prefer
                )
                if usable is None or usable.any():
                    pick = int(c)
                    break
                blocked.add(a.id)
            if pick is None:
                lost[a.id] = (
                    REASON_APPROACH,
                    f"joint {a.id}: the robot reaches it, but at none of the {tried[a.id]} "
                    "poses tried, in no configuration, does the arm follow the gun's straight "
                    "approach clear of the part",
                )
                continue
            margin = verify_weld_pose(
                scene, gun, poses[pick], poses[pick][:3, 3], gun_params
            ).margin
        keep = r.candidate == pick
        if usable is not None:
            keep[keep] = usable
        stage.reaches[a.id] = WeldReach(
            r.q[keep], np.zeros(int(keep.sum()), int), r.branch[keep], None
        )
        stage.candidates[a.id] = poses[pick][None]
        if move is not None and move.direction is not None:
            prefer = np.asarray(move.direction, dtype=np.float64)
        last = poses[pick][:3, :3]
        if pick or not np.isfinite(turn[pick]):
            rot = _rotation_of(poses[pick], a)
            # (the search's other side, with the gun's flip: the axis reversed)
            flipped = a.flipped != bool(poses[pick][:3, 2] @ a.pose[:3, 2] < 0.0)
            changed[a.id] = dataclasses.replace(
                a, pose=poses[pick], rotation=rot, margin=margin, flipped=flipped, move=move
            )
        elif move is not None:  # (the gun stage keeps the move the arm was tested along)
            changed[a.id] = dataclasses.replace(a, move=move)
    log.info(
        "arm %s: %d of %d gun poses reachable (%d changed for the arm; %d with a pose whose "
        "approach the arm cannot follow)",
        stage.kin.model.name,
        len(todo) - len(lost),
        len(todo),
        len(changed),
        len(blocked),
    )
    return [changed.get(a.id, a) for a in access], lost


#: Gun poses per weld along whose straight approach the arm is tried (nearest turns of the
#: chosen pose first): each costs the gun's approach search, about 0.3 s on biw.
APPROACH_TRIES = 6


def _approach_configurations(
    stage: ArmStage,
    scene: Any,
    gun_params: Any,
    pose: np.ndarray,
    reach: Any,
    candidate: int,
    prefer: np.ndarray | None = None,
) -> tuple[np.ndarray | None, Any]:
    """Which of ``reach``'s configurations at ``candidate`` (the gun's TCP pose ``pose``,
    4x4) follow the gun's straight approach there (its pre-position by
    :func:`~weldpath.environment.gun_moves.approach_move`) with the legs' own guide and
    collision rule (:func:`~weldpath.robot.motion.legs.plan_joint_leg` with a free end: the
    retract, and reversed the approach): (a bool mask over them, or ``None`` when it is not
    tested: no collision scene, or no straight approach, which the gun stage then lists; the
    move, ``prefer`` as the gun stage's, or ``None`` untested)."""
    from weldpath.environment.gun_moves import approach_move
    from weldpath.inputs.gun.model import quaternion_of_matrix
    from weldpath.robot.collision import GunZones
    from weldpath.robot.motion.legs import GunRule, plan_joint_leg

    if stage.scene is None:
        return None, None
    move = approach_move(scene, pose, gun_params, prefer=prefer)
    if move.pre_pose is None:
        return None, move
    rows = np.array(
        [np.concatenate([t[:3, 3], quaternion_of_matrix(t[:3, :3])]) for t in (pose, move.pre_pose)]
    )
    g = gun_params
    zones = GunZones(
        stage.placement.tool, pose[None, :3, 3], g.approach + g.exempt_radius, g.exempt_radius
    )
    rule = GunRule(stage.scene, zones)
    qs = reach.q[reach.candidate == candidate]
    rng = np.random.default_rng(0)  # (unused: a free end is followed by the guide only)
    # Turn variants (an axis 2 pi apart) put every link in the same place: a variant's path is
    # the proven path of the first of its kind moved by the same whole turns, proven with it
    # (the same poses) when inside the joint limits; otherwise it is followed on its own.
    kind = np.round(np.mod(qs + math.pi, 2.0 * math.pi) - math.pi, 9)
    proven: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}
    mask = np.zeros(len(qs), dtype=bool)
    for i, q in enumerate(qs):
        key = kind[i].tobytes()
        if key in proven:
            q0, path0 = proven[key]
            if stage.kin.model.within_limits(path0 + (q - q0)).all():
                mask[i] = True
                continue
        path = plan_joint_leg(
            stage.kin, stage.placement, rows, (True, False), q, None, rule, rng, stage.params.legs
        ).path
        mask[i] = path is not None
        if path is not None:
            proven.setdefault(key, (q, path))
    return mask, move


def _rotation_of(pose: np.ndarray, a: Any) -> float:
    """The search's rotation angle of ``pose``: ``a``'s, plus the turn about the electrode
    axis from ``a``'s pose (exact for turns of the chosen pose; for another tilt the turn of
    its x axis projected on the chosen pose's xy plane)."""
    r0, r1 = a.pose[:3, :3], pose[:3, :3]
    x = r0.T @ r1[:, 0]
    return float((a.rotation + math.degrees(math.atan2(x[1], x[0]))) % 360.0)


def arm_poses(plan: Plan, stage: ArmStage) -> Plan:
    """After sequencing: one configuration per weld along the route, and the weld poses
    with ``axes`` and ``configuration``; the plan's ``robot`` record."""
    from weldpath.inputs.gun.model import quaternion_of_matrix
    from weldpath.robot.configuration import arm_labels
    from weldpath.robot.poses import rotation_deg
    from weldpath.robot.reach import choose_configurations

    order = [jid for jid in plan.sequence if jid in stage.reaches]
    choice = choose_configurations(
        stage.kin, [stage.reaches[j] for j in order], stage.params.reach, start=stage.home
    )
    chosen: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for i, jid in enumerate(order):
        k = int(choice.index[i])
        cand = int(stage.reaches[jid].candidate[k])
        chosen[jid] = (choice.q[i], stage.candidates[jid][cand])
    labels = arm_labels(stage.kin.model, np.array([q for q, _ in chosen.values()]).reshape(-1, 6))
    label = dict(zip(chosen, labels))
    poses = []
    for pose in plan.poses:
        if pose.id not in chosen:
            poses.append(pose)
            continue
        q, tcp = chosen[pose.id]
        r = tcp[:3, :3]
        poses.append(
            dataclasses.replace(
                pose,
                quaternion=quaternion_of_matrix(r),
                rotation=rotation_deg(r[:, 0], r[:, 2]),
                axes=np.degrees(q),
                configuration=label[pose.id].as_dict(),
            )
        )
    log.info(
        "arm %s: configurations along the route: %d flips, largest axis 4/6 turn %.1f deg",
        stage.kin.model.name,
        choice.flips,
        math.degrees(choice.swing),
    )
    placed = stage.placed
    stats = dataclasses.replace(
        plan.statistics,
        arm=ArmStats(
            robot=stage.kin.model.name,
            ik=stage.kin.kind,
            welds=len(order),
            candidates=int(sum(len(stage.candidates[j]) for j in order)),
            cost=float(choice.cost),
            flips=int(choice.flips),
            largest_wrist_turn_deg=math.degrees(choice.swing),
            placement=placed,  # (the search's result is the model's record)
        ),
    )
    return dataclasses.replace(plan, poses=tuple(poses), robot=arm_record(stage), statistics=stats)


def _row(t: np.ndarray) -> np.ndarray:
    from weldpath.inputs.gun.model import quaternion_of_matrix

    return np.concatenate([t[:3, 3], quaternion_of_matrix(t[:3, :3])])


def arm_record(stage: ArmStage) -> ArmRecord:
    """The plan's ``robot`` record: the URDF (copied to ``robot/`` beside the plan) and
    sha256, the frames and the reach rule."""
    from weldpath.outputs.plan_arm import ROBOT_DIR, urdf_files

    model = stage.kin.model
    urdf = Path(model.path)
    files = tuple((f"{ROBOT_DIR}/{rel}", src) for rel, src in urdf_files(urdf))
    return ArmRecord(
        name=model.name,
        urdf=FileRef(str(urdf.resolve()), hashlib.sha256(urdf.read_bytes()).hexdigest()),
        base_link=model.base_link,
        flange=model.flange,
        base=_row(stage.placement.base),
        tool=_row(stage.placement.tool),
        gun_mount=None if stage.gun_mount is None else _row(stage.gun_mount),
        margin=float(stage.params.reach.margin),
        singular=float(stage.params.reach.singular),
        rotations=int(stage.params.rotations),
        files=files,
        home=None if stage.home is None else np.degrees(stage.home),
    )
