"""The result of a whole job: the weld sequence and its collision-free legs.

:class:`Plan` mirrors the plan file (``schema: weldpath-plan/1``, see docs/plan-format.md)
field for field, so a plan read back from disk is the same object that was written.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from weldpath.model.statistics import PlanStatistics

SCHEMA = "weldpath-plan/1"
HOME = "home"  #: id of the home position in legs, the leg matrix and plan files


@dataclass(frozen=True)
class PlanJoint:
    """A weld joint in the plan: its real position, its virtual joint and optional normal."""

    id: str
    position: np.ndarray  #: (3,) mm, on the metal
    #: (3,) mm, the free cell centre the torch plans from; ``None`` for an unreachable joint
    virtual: np.ndarray | None
    normal: np.ndarray | None = None
    #: (3,) mm, the approach point ``position + D * normal`` when planned with an approach
    #: distance D (``[plan] approach``): the legs end there, and the torch moves straight
    #: from it to the weld and back (docs/robot-programs.md, "Approach and retract")
    approach: np.ndarray | None = None

    @property
    def stop(self) -> np.ndarray | None:
        """Where the legs reach this joint: its approach point if it has one, else its
        virtual joint (``None`` for an unreachable joint)."""
        if self.virtual is None:
            return None
        return self.approach if self.approach is not None else self.virtual


#: Why a joint has no virtual joint (:func:`weldpath.environment.virtual.classify_joints`) or
#: no collision-free leg (:func:`weldpath.pipeline.reachability.isolated_joints`).
REASON_SEALED = "inside a sealed space"
REASON_SHELL = "inside the obstacle shell"
REASON_OUTSIDE = "outside the grid"
REASON_NORMAL_SIDE = "no free cell on its normal side within max_snap"
REASON_NO_LEG = "no collision-free leg to any other joint"
REASON_APPROACH = "approach move not clear"  #: weldpath.pipeline.approach: the approach rule fails
REASON_GUN = "gun collides at every orientation"  #: the whole gun is clear at no orientation
#: the robot arm (weldpath.pipeline.arm): no candidate pose has an IK solution
REASON_OUT_OF_REACH = "out of reach"
#: IK solutions exist, none inside the joint limits (with the margin) and off the wrist singularity
REASON_JOINT_LIMITS = "joint limits"
#: every candidate pose the arm serves within its limits puts the arm links in collision with
#: the part or with the arm itself (weldpath.robot.collision)
REASON_ARM_COLLIDES = "arm collides"
REASONS = (
    REASON_SEALED,
    REASON_SHELL,
    REASON_OUTSIDE,
    REASON_NORMAL_SIDE,
    REASON_NO_LEG,
    REASON_APPROACH,
    REASON_GUN,
    REASON_OUT_OF_REACH,
    REASON_JOINT_LIMITS,
    REASON_ARM_COLLIDES,
)


@dataclass(frozen=True)
class Unreachable:
    """A joint the torch cannot weld, and why (one of :data:`REASONS`).

    With ``skip_unreachable`` such joints are left out of the sequence and listed in
    :attr:`Plan.unreachable`, so a plan never drops a joint silently.
    """

    id: str
    reason: str


@dataclass(frozen=True)
class Leg:
    """One collision-free move of the torch between consecutive joints of the sequence.

    ``waypoints`` (k, 3) mm run from the virtual joint of ``from_id`` to that of ``to_id``,
    inclusive. ``from_id``/``to_id`` may be ``"home"`` when a home position is used.
    """

    from_id: str
    to_id: str
    length: float
    waypoints: np.ndarray
    planner: str = ""
    min_clearance: float | None = None
    time_s: float | None = None  #: motion time along ``waypoints`` (weldpath.robot.cycle_time)
    #: with a gun: (k, 7) TCP poses ``[x, y, z, qw, qx, qy, qz]`` from the weld pose of
    #: ``from_id`` through the pre-positions to that of ``to_id`` (linear in position, slerp
    #: in rotation between rows); ``None`` without a gun or when the gun is not proven clear
    tcp_poses: np.ndarray | None = None
    #: with a robot arm: (k, 6) joint vectors in degrees (the URDF's joint order and sign)
    #: from the weld axes of ``from_id`` through retract and approach to those of ``to_id``,
    #: linear in joint space between rows; ``None`` without an arm or when no collision-free
    #: joint path was found (the leg is then listed in ``robot.unproven_legs``)
    axes_path: np.ndarray | None = None
    #: the arm's motion time along ``axes_path``, s (from the URDF's axis speed and
    #: acceleration limits); ``None`` without ``axes_path``
    motion_s: float | None = None


@dataclass(frozen=True)
class WeldPose:
    """The tool pose at a weld joint (weldpath.robot.poses; conventions in docs/robot-programs.md).

    ``quaternion`` (w, x, y, z) turns the part frame into the tool frame, whose z axis (the
    electrode) is ``-normal``; ``rotation`` is the turn about that axis in degrees from the
    documented zero; ``normal_source`` says where the normal came from (``"joint"``, ``"mesh"``,
    ``"default"``).
    """

    id: str
    position: np.ndarray  #: (3,) mm, the weld point (the joint's position)
    quaternion: np.ndarray  #: (4,) w, x, y, z; unit, w >= 0
    rotation: float  #: degrees about the tool z axis, in (-180, 180]
    normal: np.ndarray  #: (3,) the unit normal used; tool z = -normal
    normal_source: str = "joint"
    #: with a robot arm: (6,) the arm's axes at this weld, degrees, URDF joint order and sign
    axes: np.ndarray | None = None
    #: with a robot arm: the configuration labels (``ArmLabels.as_dict()``)
    configuration: dict[str, Any] | None = None


@dataclass(frozen=True)
class CycleTime:
    """Seconds for the whole route: motion along the legs, approach/retract, weld and gun."""

    total: float
    legs: float
    approach: float
    weld: float
    gun: float


@dataclass(frozen=True)
class Objective:
    """What the sequencer minimised (``"length"``, mm, or ``"time"``, s of leg motion), the
    route's ``total`` in that unit, the proven ``lower_bound`` and whether it is optimal."""

    name: str
    unit: str
    total: float
    lower_bound: float | None = None
    optimal: bool | None = None

    @property
    def gap(self) -> float | None:
        """``(total - lower_bound) / lower_bound``; ``None`` without a positive bound."""
        if self.lower_bound is None or not self.lower_bound > 0:
            return None
        return (self.total - self.lower_bound) / self.lower_bound


@dataclass(frozen=True)
class FileRef:
    """An input file the plan was made from (a workpiece mesh, the joint file) and the sha256
    of its bytes; ``path`` is relative to the plan file in a plan file."""

    path: str
    sha256: str


#: The former name of :class:`FileRef` (it held meshes only), kept for existing scripts.
MeshRef = FileRef


@dataclass(frozen=True)
class GunWeld:
    """The gun at one welded joint: its orientation, how much room it has and its approach.

    ``rotation`` (about the electrode axis), ``tilt`` and ``tilt_direction`` in degrees as the
    accessibility search names them; ``margin`` mm beyond the gun clearance; ``free_intervals``
    the free rotation angles ``[start, end]`` (degrees, an interval across 0 ends above 360);
    ``pre_pose`` the TCP pose ``[x, y, z, qw, qx, qy, qz]`` of the pre-position the straight
    approach and retract of the open gun start from, ``approach_direction`` its unit direction.
    """

    id: str
    rotation: float
    tilt: float
    tilt_direction: float
    margin: float
    free_intervals: tuple[tuple[float, float], ...]
    free_degrees: float
    pre_pose: np.ndarray
    approach_direction: np.ndarray
    #: the electrode axis is round ``+normal``: the gun closes from the other side (``flip``)
    flipped: bool = False


@dataclass(frozen=True)
class GunRecord:
    """The plan's gun (docs/plan-format.md ``gun``): its files beside the plan, its TCP in the
    mesh's own coordinates and the rule it was planned with, and the gun at every weld.

    ``gun`` holds the :class:`weldpath.inputs.gun.Gun` itself in memory (written as
    ``gun.stl`` + ``gun.toml`` with the plan; ``None`` in a plan read from disk, where
    ``weldpath check`` loads the files and compares their sha256)."""

    name: str
    mesh: FileRef  #: ``gun.stl`` relative to the plan file (in mm), and its sha256
    toml: FileRef  #: ``gun.toml``, the TCP, opening and parts, and its sha256
    tcp: np.ndarray  #: (7,) the TCP frame in the gun mesh's coordinates, position + quaternion
    opening: float
    clearance: float
    tilt_max: float
    approach: float
    exempt_radius: float
    rotations: int
    tilt_rings: int
    tilt_directions: int
    welds: tuple[GunWeld, ...] = ()
    #: legs whose ``tcp_poses`` are not proven clear for the gun (indices into ``legs``)
    unproven_legs: tuple[int, ...] = ()
    gun: Any = None
    #: times the order was sought again around legs not proven clear for the gun
    reroutes: int = 0
    #: the joint pairs (route ids) whose legs were not proven clear, never used again
    avoided: tuple[tuple[str, str], ...] = ()
    #: the search tried the axis round ``+normal`` too (``GunAccessParams.flip``); ``False``
    #: in plans written before it existed
    flip: bool = False


@dataclass(frozen=True)
class ArmRecord:
    """The plan's robot arm (docs/plan-format.md ``robot``): its URDF beside the plan and
    where it stands. Frames are ``[x, y, z, qw, qx, qy, qz]`` (mm): ``base`` the base link in
    the part frame, ``tool`` the TCP in the flange frame, ``gun_mount`` the gun mesh's frame in
    the flange frame (``None`` for the point torch).

    ``files`` (in memory only): ``(relative path, source file)`` of the URDF and the files it
    references, copied beside the plan when it is written; ``()`` in a plan read from disk."""

    name: str
    urdf: FileRef  #: the URDF relative to the plan file, and its sha256
    base_link: str
    flange: str
    base: np.ndarray
    tool: np.ndarray
    gun_mount: np.ndarray | None = None
    margin: float = 2.0  #: joint-limit margin (deg) of the reach rule the plan was made with
    singular: float = 0.1  #: least ``|sin theta5|`` of the reach rule
    rotations: int = 36  #: candidate turns about the tool axis per weld (the point torch)
    files: tuple[tuple[str, str], ...] = ()
    #: the joint-space home (6 angles, degrees) the program starts and ends at; ``None`` in
    #: plans made before homes were recorded
    home: np.ndarray | None = None
    #: legs with no proven collision-free ``axes_path`` (indices into ``legs``)
    unproven_legs: tuple[int, ...] = ()


@dataclass(frozen=True)
class Plan:
    """A weld sequence with its legs, bound and provenance (the plan file's fields)."""

    joints: tuple[PlanJoint, ...]
    sequence: tuple[str, ...]
    closed: bool
    legs: tuple[Leg, ...]
    total_length: float
    lower_bound: float | None = None
    optimal: bool | None = None
    parameters: dict[str, Any] = field(default_factory=dict)
    meshes: tuple[FileRef, ...] = ()
    home: np.ndarray | None = None
    units: str = "mm"
    times: dict[str, float] = field(default_factory=dict)
    statistics: PlanStatistics = field(default_factory=PlanStatistics)
    schema: str = SCHEMA
    #: joints left out of the sequence (``skip_unreachable``), in joint order, with the reason
    unreachable: tuple[Unreachable, ...] = ()
    poses: tuple[WeldPose, ...] = ()  #: one per joint, in ``joints`` order; () if not computed
    cycle_time: CycleTime | None = None
    objective: Objective | None = None  #: what the order minimises, with its bound
    #: canonical sha256 of the joints (ids, positions, normals; :func:`joints_digest`), so
    #: ``weldpath check`` notices a joint removed or moved; ``None`` in files written before it
    joints_sha256: str | None = None
    #: the joint file the plan was made from (path relative to the plan file, sha256 of bytes)
    joints_file: FileRef | None = None
    #: sha256 of the mesh list (:func:`meshes_digest`): a mesh dropped from the list is noticed
    workpiece_sha256: str | None = None
    #: units the mesh and joint files are written in (they are scaled to mm when read)
    input_units: str = "mm"
    #: the ``gap`` as stated in a plan file read from disk (``None``: not stated or computed)
    stated_gap: float | None = None
    #: the spot-welding gun the plan was checked with (``None``: the paper's point torch)
    gun: GunRecord | None = None
    #: the robot arm the plan was made for (``None``: no arm, TCP poses only)
    robot: ArmRecord | None = None

    @property
    def gap(self) -> float | None:
        """Relative distance to the lower bound, ``(total - bound) / bound``; 0 when optimal."""
        if self.lower_bound is None or not self.lower_bound > 0:
            return None
        return (self.total_length - self.lower_bound) / self.lower_bound

    def joint(self, joint_id: str) -> PlanJoint:
        for j in self.joints:
            if j.id == joint_id:
                return j
        raise KeyError(joint_id)

    def pose(self, joint_id: str) -> WeldPose:
        for p in self.poses:
            if p.id == joint_id:
                return p
        raise KeyError(joint_id)

    def path_points(self) -> np.ndarray:
        """(k, 3): the whole torch path, legs joined end to start."""
        if not self.legs:
            return np.empty((0, 3))
        parts = [self.legs[0].waypoints] + [leg.waypoints[1:] for leg in self.legs[1:]]
        return np.concatenate(parts)


def joints_digest(joints: Any) -> str:
    """Canonical sha256 of joints (anything with ``id``, ``position`` and ``normal``): the ids
    exactly as written, positions and normals as float64 in mm, in order. It is recomputed from
    a plan file's ``joints`` or from the joint file, so it ties a plan to its joints."""
    import hashlib
    import json

    rows = [
        [
            str(j.id),
            [float(v) for v in np.asarray(j.position).reshape(-1)],
            None if j.normal is None else [float(v) for v in np.asarray(j.normal).reshape(-1)],
        ]
        for j in joints
    ]
    text = json.dumps(rows, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()


def meshes_digest(meshes: Any) -> str:
    """sha256 of a mesh list (the ``sha256`` of each :class:`FileRef`, in order)."""
    import hashlib

    return hashlib.sha256("\n".join(m.sha256 for m in meshes).encode()).hexdigest()
