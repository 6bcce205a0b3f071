"""The whole gun in a plan (issue 15): planned, written, checked, and every tampering caught.

The scene: a 25 mm flange standing out of a closed box section (the flange scene of the gun
access tests), five welds along the flange's middle, and one weld on the section's side wall,
where no orientation of the C-gun is clear (its throat cannot take a 100 mm wall).
"""

from __future__ import annotations

import dataclasses
import json
import shutil
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import trimesh

pytest.importorskip("coal")

from tests.cli.helpers import CliResult, run_cli
from tests.environment.test_gun_access import flange_scene, triangles
from tests.pipeline.scenes import quick_legs

import weldpath
from weldpath.check import CheckReport, check_plan
from weldpath.inputs import load_workpiece
from weldpath.model.plan import REASON_GUN, Plan, Unreachable
from weldpath.model.summary import PlanSummary
from weldpath.pipeline import plan as plan_job
from weldpath.pipeline.config import PlanParams
from weldpath.pipeline.gun import GunParams

WELDS_Y = (-90.0, -45.0, 0.0, 45.0, 90.0)


@pytest.fixture(scope="module")
def scene(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("gunscene")
    tri = triangles(flange_scene(width=25.0, wall=50.0, length=150.0, depth=100.0))
    trimesh.Trimesh(**trimesh.triangles.to_kwargs(tri), process=False).export(folder / "flange.stl")
    rows = [f"w{i},0,{y},0,0,0,1" for i, y in enumerate(WELDS_Y)]
    rows.append("wall,-12.5,0,-25,1,0,0")  # on the section's side wall, below the flange
    (folder / "joints.csv").write_text("id,x,y,z,nx,ny,nz\n" + "\n".join(rows) + "\n")
    return folder


@pytest.fixture(scope="module")
def cli_plan(scene: Path, tmp_path_factory: pytest.TempPathFactory) -> CliResult:
    """``weldpath plan --gun c-gun --skip-unreachable --json`` on the scene, once: the plan
    the other tests tamper with is the one this run wrote (a plan in this process with the
    same parameters is the same plan, and cost another 2-3 s)."""
    out = tmp_path_factory.mktemp("gunplan") / "out"
    return run_cli(*_plan_args(scene, "c-gun", out), "--skip-unreachable", "--no-figures", "--json")


def _plan_args(scene: Path, gun: str, out: Path) -> tuple[str | Path, ...]:
    """``weldpath plan`` of the flange scene with ``gun`` into ``out``, without the leg cache."""
    meshes = ("--mesh", scene / "flange.stl", "--joints", scene / "joints.csv")
    return ("plan", *meshes, "--gun", gun, "--no-cache", "--out", out)


@pytest.fixture(scope="module")
def planned(cli_plan: CliResult) -> tuple[Plan, Path]:
    assert cli_plan.returncode == 0, cli_plan.stderr
    path = Path(cli_plan.args[cli_plan.args.index("--out") + 1]) / "plan.json"
    return weldpath.load_plan(path), path


def test_the_gun_plan_welds_the_flange_and_skips_the_wall(planned: tuple[Plan, Path]) -> None:
    p, path = planned
    assert sorted(p.sequence) == [f"w{i}" for i in range(len(WELDS_Y))]
    assert [(u.id, u.reason) for u in p.unreachable] == [("wall", REASON_GUN)]
    assert p.gun is not None and p.gun.name == "c-gun"
    assert {w.id for w in p.gun.welds} == set(p.sequence)
    assert all(w.free_degrees > 0 and w.margin >= 0 for w in p.gun.welds)
    assert (path.parent / "gun.stl").is_file() and (path.parent / "gun.toml").is_file()
    assert not p.gun.unproven_legs
    assert all(leg.tcp_poses is not None for leg in p.legs)
    for leg in p.legs:  # weld pose -> pre-position ... pre-position -> weld pose
        assert leg.tcp_poses is not None
        assert np.allclose(leg.tcp_poses[0, :3], p.joint(leg.from_id).position)
        assert np.allclose(leg.tcp_poses[-1, :3], p.joint(leg.to_id).position)
    report = check_plan(p)
    assert report.ok, report.failures
    assert report.checked["gun_welds"] == len(p.sequence)
    assert report.checked["gun_legs"] == len(p.legs)
    assert report.checked["gun_unreachable_rederived"] == 1


def test_the_weld_poses_are_the_guns(planned: tuple[Plan, Path]) -> None:
    """The tool pose at each weld is the gun's chosen orientation (tool z = -normal here)."""
    from weldpath.inputs.gun.model import matrix_of_quaternion

    p, _ = planned
    assert p.gun is not None
    chosen = {w.id: w.rotation for w in p.gun.welds}
    for pose in p.poses:
        if pose.id not in chosen:
            continue
        r = matrix_of_quaternion(pose.quaternion)
        assert np.allclose(r[:, 2], -pose.normal, atol=1e-9)


def _failed(plan: Plan) -> set[str]:
    return {f.check for f in check_plan(plan).failures}


def test_a_weld_pose_turned_into_the_wall_fails(planned: tuple[Plan, Path]) -> None:
    """The gun turned about its axis to an angle outside its free intervals collides."""
    from weldpath.inputs.gun.model import matrix_of_quaternion, quaternion_of_matrix

    p, _ = planned
    assert p.gun is not None
    w = p.gun.welds[0]
    free = [(a % 360.0, b) for a, b in w.free_intervals]
    blocked = next(
        float(a)
        for a in np.arange(0.0, 360.0, 10.0)
        if not any(lo - 1e-9 <= a <= hi + 1e-9 or lo <= a + 360 <= hi for lo, hi in free)
    )
    k = next(i for i, q in enumerate(p.poses) if q.id == w.id)
    pose = p.poses[k]
    turn = np.radians(blocked - w.rotation)
    rz = np.array([[np.cos(turn), -np.sin(turn), 0], [np.sin(turn), np.cos(turn), 0], [0, 0, 1.0]])
    r = matrix_of_quaternion(pose.quaternion) @ rz
    poses = list(p.poses)
    poses[k] = dataclasses.replace(pose, quaternion=quaternion_of_matrix(r))
    report = check_plan(dataclasses.replace(p, poses=tuple(poses)))
    assert any(f.check == "gun" and w.id in f.message for f in report.failures), report.failures


def test_a_flip_the_plan_does_not_allow_or_make_fails(planned: tuple[Plan, Path]) -> None:
    """A weld declared flipped (axis round +normal) whose pose is round -normal fails the pose
    checks; a flipped weld in a plan whose gun was searched without flip fails the gun
    check."""
    p, _ = planned
    assert p.gun is not None and p.gun.flip
    assert check_plan(p).ok
    welds = list(p.gun.welds)
    assert not welds[0].flipped  # (the flange's welds all face one way)
    welds[0] = dataclasses.replace(welds[0], flipped=True)
    gun = dataclasses.replace(p.gun, welds=tuple(welds))
    report = check_plan(dataclasses.replace(p, gun=gun))
    assert any(f.check == "poses" and "+normal" in f.message for f in report.failures)
    assert any(f.check == "gun" and "+normal" in f.message for f in report.failures)
    strict = dataclasses.replace(p, gun=dataclasses.replace(gun, flip=False))
    report = check_plan(strict)
    assert any("searched without flip" in f.message for f in report.failures), report.failures


def test_a_leg_pose_through_the_flange_fails(planned: tuple[Plan, Path]) -> None:
    """A TCP pose moved below the flange, between two clear ones: the samples between them
    see the gun cross the sheet."""
    p, _ = planned
    legs = list(p.legs)
    rows = np.array(legs[0].tcp_poses, copy=True)
    rows = np.insert(rows, 2, rows[1], axis=0)
    rows[2, 2] = -30.0  # the TCP dives under the flange
    legs[0] = dataclasses.replace(legs[0], tcp_poses=rows)
    report = check_plan(dataclasses.replace(p, legs=tuple(legs)))
    assert any(f.check == "gun" and f.leg == 0 for f in report.failures), report.failures


def test_a_leg_without_tcp_poses_must_be_listed_unproven(planned: tuple[Plan, Path]) -> None:
    p, _ = planned
    legs = list(p.legs)
    legs[1] = dataclasses.replace(legs[1], tcp_poses=None)
    report = check_plan(dataclasses.replace(p, legs=tuple(legs)))
    assert any(f.check == "gun" and f.leg == 1 for f in report.failures)
    assert p.gun is not None
    listed = dataclasses.replace(p.gun, unproven_legs=(1,))
    report = check_plan(dataclasses.replace(p, legs=tuple(legs), gun=listed))
    assert report.ok, report.failures
    assert any("not proven clear for the gun" in w for w in report.warnings)


def test_a_changed_gun_file_fails(planned: tuple[Plan, Path]) -> None:
    _, path = planned
    folder = path.parent.with_name(path.parent.name + "-tampered")  # (same depth: the mesh
    shutil.copytree(path.parent, folder)  # path, relative to the plan, still holds)
    data = (folder / "gun.stl").read_bytes()
    (folder / "gun.stl").write_bytes(data[:-50] + bytes(50))  # the last triangle changed
    copy = weldpath.load_plan(folder / "plan.json")
    report = check_plan(copy)
    assert any(f.check == "gun" and "sha256" in f.message for f in report.failures)


def test_a_reachable_weld_declared_gun_unreachable_fails(planned: tuple[Plan, Path]) -> None:
    p, _ = planned
    jid = p.sequence[-1]
    fake = dataclasses.replace(
        p,
        unreachable=(*p.unreachable, Unreachable(jid, REASON_GUN)),
    )
    report = CheckReport()
    from weldpath.check.gun import check_gun
    from weldpath.inputs import load_workpiece as load

    check_gun(fake, load([m.path for m in p.meshes]).triangles, report)
    assert any(f.check == "unreachable" and jid in f.message for f in report.failures)


def test_export_refuses_unproven_gun_legs(planned: tuple[Plan, Path], tmp_path: Path) -> None:
    p, path = planned
    assert run_cli("export", path, "--out", tmp_path / "ok").returncode == 0
    assert p.gun is not None
    legs = list(p.legs)
    legs[0] = dataclasses.replace(legs[0], tcp_poses=None)
    bad = dataclasses.replace(
        p, legs=tuple(legs), gun=dataclasses.replace(p.gun, unproven_legs=(0,))
    )
    bad_path = weldpath.write_plan(bad, path.parent / "unproven.json")
    r = run_cli("export", bad_path, "--out", tmp_path / "no")
    assert r.returncode == 1 and "not proven clear for the gun" in r.stderr, r.stderr
    assert not (tmp_path / "no").exists()


def test_plan_cli_with_a_gun(scene: Path, tmp_path: Path, cli_plan: CliResult) -> None:
    r = cli_plan
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    assert summary["unreachable"] == [{"id": "wall", "reason": REASON_GUN}]
    plan_file = Path(r.args[r.args.index("--out") + 1]) / "plan.json"
    written = weldpath.load_plan(plan_file)
    assert summary["gun"] == {
        "name": "c-gun",
        "welds": len(WELDS_Y),
        "legs_proven": len(written.legs),
        "legs_repaired": sum("+gun-" in leg.planner for leg in written.legs),
        "legs_unproven": 0,
        "reroutes": 0,
        "avoided_pairs": 0,
    }
    assert run_cli("check", plan_file).returncode == 0
    r = run_cli(*_plan_args(scene, "c-gun", tmp_path / "strict"))
    assert r.returncode == 2 and "joint wall: the gun collides at every orientation" in r.stderr
    r = run_cli(*_plan_args(scene, "no-such-gun.toml", tmp_path / "x"))
    assert r.returncode == 2 and "no-such-gun.toml" in r.stderr, r.stderr


def test_gun_params_round_trip() -> None:
    p = PlanParams.from_options(gun="x-gun", gun_params={"tilt_max": 10.0})
    assert p.gun.name == "x-gun" and p.gun.access.tilt_max == 10.0
    assert PlanParams.from_dict(p.to_dict()) == p
    assert "gun" not in PlanParams().to_dict()  # the point torch's plans are unchanged
    with pytest.raises(weldpath.errors.WeldpathError, match="tilt_max"):
        PlanParams.from_options(gun="c-gun", gun_params={"tilt_max": 90.0})


def test_a_gun_and_a_point_approach_are_refused(scene: Path) -> None:
    work = load_workpiece([scene / "flange.stl"])
    params = PlanParams(legs=quick_legs(), gun=GunParams("c-gun"), approach=30.0)
    with pytest.raises(weldpath.errors.ParameterError, match="not both"):
        plan_job(work, weldpath.read_joints(scene / "joints.csv"), params)


def test_a_leg_the_slerp_does_not_clear_is_repaired(
    scene: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """When the slerped grid path of a leg is not proven clear, another orientation profile
    (turn in place at one end) or a retreat along both approach directions repairs it: the
    repaired leg keeps the TCP's rule, is proven clear for the gun, and the whole plan passes
    the check (length, times, bound)."""
    import weldpath.environment.gun_moves as moves

    real = moves.check_tcp_path
    refused: list[int] = []

    def first_path_refused(
        scene_: object, path: object, welds: object, params: object, **kw: bool
    ) -> object:
        rows = np.asarray(path)
        if len(rows) == 4 and not refused:  # the first leg as planned: weld, pre, pre, weld
            refused.append(1)
            res = real(scene_, rows, welds, params, **kw)  # type: ignore[arg-type]
            return dataclasses.replace(res, ok=False)
        return real(scene_, rows, welds, params, **kw)  # type: ignore[arg-type]

    monkeypatch.setattr(moves, "check_tcp_path", first_path_refused)
    params = PlanParams(legs=quick_legs(), gun=GunParams("c-gun"), skip_unreachable=True)
    work = load_workpiece([scene / "flange.stl"])
    p = plan_job(work, weldpath.read_joints(scene / "joints.csv"), params)
    monkeypatch.undo()
    assert refused
    repaired = [leg for leg in p.legs if leg.planner.endswith("+gun-repair")]
    assert len(repaired) == 1 and len(repaired[0].waypoints) >= 3
    assert p.gun is not None and not p.gun.unproven_legs
    assert p.total_length == pytest.approx(sum(leg.length for leg in p.legs))
    report = check_plan(p)
    assert report.ok, report.failures


def test_a_gun_unreachable_weld_without_a_normal_is_not_a_false_failure(
    scene: Path, tmp_path: Path
) -> None:
    """The planner searches a joint without a normal on the side of its virtual joint, which
    the plan does not keep for a skipped joint: the check then holds the claim on both sides
    of the nearest face, and the real plan passes."""
    rows = (scene / "joints.csv").read_text().splitlines()
    rows[-1] = "wall,-12.5,0,-25,,,"
    (tmp_path / "joints.csv").write_text("\n".join(rows) + "\n")
    params = PlanParams(legs=quick_legs(), gun=GunParams("c-gun"), skip_unreachable=True)
    work = load_workpiece([scene / "flange.stl"])
    p = plan_job(work, weldpath.read_joints(tmp_path / "joints.csv"), params)
    assert [(u.id, u.reason) for u in p.unreachable] == [("wall", REASON_GUN)]
    report = check_plan(p)
    assert report.ok, report.failures


def test_a_leg_no_orientation_profile_clears_is_repaired_by_a_retreat(
    scene: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The first leg refused on its planned path whatever the orientation: the gun backs off
    along both approach directions, crosses over there, and the plan passes the check."""
    import weldpath.environment.gun_moves as moves

    real = moves.check_tcp_path
    first: list[np.ndarray] = []

    def planned_path_refused(
        scene_: object, path: object, welds: object, params: object, **kw: bool
    ) -> object:
        rows = np.asarray(path)
        res = real(scene_, rows, welds, params, **kw)  # type: ignore[arg-type]
        if len(rows) < 4:  # (approach moves: weld pose and pre-position)
            return res
        ends = np.stack([rows[1, :3], rows[-2, :3]])
        if not first:
            first.append(ends)
        inner = np.unique(np.round(rows[1:-1, :3], 6), axis=0)
        if np.allclose(ends, first[0]) and len(inner) == 2:
            return dataclasses.replace(res, ok=False)
        return res

    monkeypatch.setattr(moves, "check_tcp_path", planned_path_refused)
    params = PlanParams(legs=quick_legs(), gun=GunParams("c-gun"), skip_unreachable=True)
    work = load_workpiece([scene / "flange.stl"])
    p = plan_job(work, weldpath.read_joints(scene / "joints.csv"), params)
    monkeypatch.undo()
    repaired = [leg for leg in p.legs if leg.planner.endswith("+gun-repair")]
    assert len(repaired) == 1
    assert len(np.unique(np.round(repaired[0].waypoints, 6), axis=0)) == 4  # backed off
    assert p.gun is not None and not p.gun.unproven_legs
    assert check_plan(p).ok


def _plan_with_the_first_leg_refused(
    scene: Path,
    monkeypatch: pytest.MonkeyPatch,
    gun: GunParams,
    seed: int = 0,
    always: bool = False,
) -> tuple[Plan, list[int]]:
    """Plan the flange with the first leg's planned path refused and no retreat repair: only
    the pose-space repair is left (its edges are proved by its own strict rule, and the path
    it returns goes through the real check). ``always``: every path of that leg is refused,
    the repair's too."""
    import weldpath.environment.gun_moves as moves
    import weldpath.pipeline.gun as stage

    real = moves.check_tcp_path
    refused: list[int] = []
    first: list[np.ndarray] = []

    def first_path_refused(
        scene_: object, path: object, welds: object, params: object, **kw: bool
    ) -> object:
        rows = np.asarray(path)
        res = real(scene_, rows, welds, params, **kw)  # type: ignore[arg-type]
        if len(rows) >= 4 and not refused:  # the first leg as planned
            refused.append(1)
            first.append(rows[0, :3].copy())
            return dataclasses.replace(res, ok=False)
        if always and len(rows) >= 4 and np.allclose(rows[0, :3], first[0]):
            refused.append(2)
            return dataclasses.replace(res, ok=False)
        return res

    monkeypatch.setattr(moves, "check_tcp_path", first_path_refused)
    monkeypatch.setattr(stage, "_retreat", lambda *args: None)
    params = PlanParams(legs=quick_legs(), gun=gun, skip_unreachable=True, seed=seed)
    work = load_workpiece([scene / "flange.stl"])
    p = plan_job(work, weldpath.read_joints(scene / "joints.csv"), params)
    monkeypatch.undo()
    return p, refused


def test_a_leg_no_profile_or_retreat_clears_gets_the_pose_space_repair(
    scene: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The pose-space repair is wired in: the leg is replaced by its proven path, the plan's
    total is the legs' sum again, the independent check passes, and the same seed gives the
    same leg."""
    p, refused = _plan_with_the_first_leg_refused(scene, monkeypatch, GunParams("c-gun"))
    assert refused
    rrt = [k for k, leg in enumerate(p.legs) if leg.planner.endswith("+gun-rrt")]
    assert len(rrt) == 1
    leg = p.legs[rrt[0]]
    assert leg.tcp_poses is not None
    assert np.allclose(leg.tcp_poses[1:-1, :3], leg.waypoints)
    assert leg.length == pytest.approx(
        float(np.linalg.norm(np.diff(leg.waypoints, axis=0), axis=1).sum())
    )
    assert p.gun is not None and not p.gun.unproven_legs
    assert p.total_length == pytest.approx(sum(x.length for x in p.legs))
    report = check_plan(p)
    assert report.ok, report.failures
    assert report.checked["gun_legs"] == len(p.legs)
    again, _ = _plan_with_the_first_leg_refused(scene, monkeypatch, GunParams("c-gun"))
    same = again.legs[rrt[0]].tcp_poses
    assert same is not None and np.array_equal(same, leg.tcp_poses)


def test_without_a_pose_space_repair_the_leg_stays_unproven(
    scene: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """With the repair and rerouting switched off (``repair_iterations = 0``,
    ``reroute_rounds = 0``) nothing is claimed: the leg is
    listed in ``gun.unproven_legs``, keeps no TCP poses, and the check passes with a
    warning."""
    from weldpath.environment.gun_rrt import PoseRepairParams

    gun = GunParams("c-gun", repair=PoseRepairParams(repair_iterations=0), reroute_rounds=0)
    p, refused = _plan_with_the_first_leg_refused(scene, monkeypatch, gun)
    assert refused
    assert p.gun is not None and len(p.gun.unproven_legs) == 1
    k = p.gun.unproven_legs[0]
    assert p.legs[k].tcp_poses is None
    assert not any(leg.planner.endswith("+gun-rrt") for leg in p.legs)
    report = check_plan(p)
    assert report.ok, report.failures
    assert any("not proven clear for the gun" in w for w in report.warnings)


def test_a_repair_the_check_does_not_prove_is_refused(
    scene: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The pose-space repair's path goes through the check's test before it enters the plan:
    refused there, the leg stays unproven (no false claim)."""
    p, refused = _plan_with_the_first_leg_refused(
        scene, monkeypatch, GunParams("c-gun"), always=True
    )
    assert refused.count(2) >= 1  # the repair's path was put to the check, and refused
    assert p.gun is not None and len(p.gun.unproven_legs) == 1
    assert p.legs[p.gun.unproven_legs[0]].tcp_poses is None
    assert not any(leg.planner.endswith("+gun-rrt") for leg in p.legs)
    assert check_plan(p).ok


def test_repair_params_in_the_gun_section() -> None:
    p = PlanParams.from_options(gun="c-gun", gun_params={"repair_iterations": 50})
    assert p.gun.repair.repair_iterations == 50
    assert PlanParams.from_dict(p.to_dict()) == p
    with pytest.raises(weldpath.errors.WeldpathError, match="repair_bias"):
        PlanParams.from_options(gun="c-gun", gun_params={"repair_bias": 2.0})


def _plan_with_pairs_refused(
    scene: Path,
    monkeypatch: pytest.MonkeyPatch,
    refuse: Callable[[str, str], bool],
    rounds: int = 3,
) -> Plan:
    """Plan the flange with every TCP path between welds ``a`` and ``b`` for which
    ``refuse(a, b)`` refused by the gun's test, and no retreat or pose-space repair."""
    import weldpath.environment.gun_moves as moves
    import weldpath.pipeline.gun as stage
    from weldpath.environment.gun_rrt import PoseRepairParams

    at = {f"w{i}": np.array([0.0, y, 0.0]) for i, y in enumerate(WELDS_Y)}
    real = moves.check_tcp_path

    def weld(point: np.ndarray) -> str:
        return next((j for j, q in at.items() if np.allclose(point, q)), "")

    def refused(scene_: object, path: object, welds: object, params: object, **kw: bool) -> object:
        rows = np.asarray(path)
        res = real(scene_, rows, welds, params, **kw)  # type: ignore[arg-type]
        a, b = weld(rows[0, :3]), weld(rows[-1, :3])
        if a and b and refuse(a, b):  # (a leg: weld pose to weld pose)
            return dataclasses.replace(res, ok=False)
        return res

    monkeypatch.setattr(moves, "check_tcp_path", refused)
    monkeypatch.setattr(stage, "_retreat", lambda *args: None)  # (it would be refused too)
    gun = GunParams("c-gun", repair=PoseRepairParams(repair_iterations=0), reroute_rounds=rounds)
    params = PlanParams(legs=quick_legs(), gun=gun, skip_unreachable=True)
    work = load_workpiece([scene / "flange.stl"])
    p = plan_job(work, weldpath.read_joints(scene / "joints.csv"), params)
    monkeypatch.undo()
    return p


def _adjacent(plan: Plan, a: str, b: str) -> bool:
    return any({leg.from_id, leg.to_id} == {a, b} for leg in plan.legs)


def test_a_pair_the_gun_cannot_be_proven_along_is_routed_around(
    scene: Path, monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    """A leg between neighbouring welds that no test proves clear for the gun: the order is
    sought again without that pair, every leg of the new route is proven, the check passes, and
    the plan file records the reroute. With rerouting off the leg stays unproven."""

    def w1_w2(a: str, b: str) -> bool:
        return {a, b} == {"w1", "w2"}

    kept = _plan_with_pairs_refused(scene, monkeypatch, w1_w2, rounds=0)
    assert _adjacent(kept, "w1", "w2")  # the shortest order joins the neighbours
    assert kept.gun is not None and len(kept.gun.unproven_legs) == 1 and kept.gun.reroutes == 0
    p = _plan_with_pairs_refused(scene, monkeypatch, w1_w2)
    assert p.gun is not None and not p.gun.unproven_legs
    assert not _adjacent(p, "w1", "w2")
    assert p.gun.reroutes == 1 and p.gun.avoided == (("w1", "w2"),)
    assert sorted(p.sequence) == sorted(kept.sequence)
    assert all(leg.tcp_poses is not None for leg in p.legs)
    assert p.total_length > kept.total_length  # the detour round the pair costs length
    assert p.lower_bound is not None and p.lower_bound <= p.total_length + 1e-9
    report = check_plan(p)
    assert report.ok, report.failures
    again = weldpath.load_plan(weldpath.write_plan(p, tmp_path / "plan.json"))
    assert again.gun is not None
    assert again.gun.reroutes == 1 and again.gun.avoided == (("w1", "w2"),)
    gun = PlanSummary.of(again).gun
    assert gun is not None and gun.legs_unproven == 0 and gun.legs_proven == len(p.legs)
    assert gun.line().endswith("0 unproven; order sought again 1 time around 1 pair")
    from weldpath.outputs.html import summary_rows

    rows = dict(summary_rows(again))
    assert "every leg proven clear" in rows["gun"]
    assert "not proven clear" in dict(summary_rows(kept))["gun"]


def test_rerouting_stops_when_no_order_avoids_the_pairs(
    scene: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Every leg to or from w2 refused: the round avoids the two pairs the first order used
    and keeps the order that needs one of them only (w2 at an end); the plan lists that leg as
    unproven and claims nothing for it (the check passes with its warning)."""
    p = _plan_with_pairs_refused(scene, monkeypatch, lambda a, b: "w2" in (a, b), rounds=1)
    assert p.gun is not None and len(p.gun.unproven_legs) == 1
    assert p.gun.reroutes == 1 and len(p.gun.avoided) == 2
    assert p.sequence[0] == "w2" or p.sequence[-1] == "w2"
    assert all("w2" in pair for pair in p.gun.avoided)
    for k in p.gun.unproven_legs:
        assert "w2" in (p.legs[k].from_id, p.legs[k].to_id)
        assert p.legs[k].tcp_poses is None
    report = check_plan(p)
    assert report.ok, report.failures
