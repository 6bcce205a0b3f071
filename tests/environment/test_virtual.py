"""Virtual weld joints: free, reachable from outside, on the normal side, deterministic."""

from __future__ import annotations

import numpy as np
import pytest

from weldpath.environment import EnvironmentParams, GridParams, build_environment
from weldpath.environment.labelling import BLOCKED
from weldpath.errors import JointError
from weldpath.inputs import Joint, Workpiece


def test_virtual_joints_free_and_on_normal_side(
    plate: Workpiece, plate_joints: list[Joint]
) -> None:
    env = build_environment(plate, plate_joints)
    for j, v in zip(env.joints, env.virtual):
        assert env.grid.flags[tuple(v.index)] & BLOCKED == 0
        assert (v.position - j.position) @ j.normal > 0
        assert v.offset <= 3 * env.grid.cell
        assert np.allclose(env.grid.index_to_world(v.index), v.position)
        assert env.checker.point_distance(v.position)[0] >= env.clearance - 1e-9


def test_normal_decides_the_side(plate: Workpiece) -> None:
    down = Joint("under", np.array([0.0, 0.0, -2.0]), np.array([0.0, 0.0, -1.0]))
    env = build_environment(plate, [down, Joint("x", np.array([10.0, 0, -2.0]), down.normal)])
    assert env.virtual[0].position[2] < -2.0


def test_joint_inside_thick_solid_is_rejected(thick_block: Workpiece) -> None:
    inner = Joint("deep", np.zeros(3))
    outer = Joint("ok", np.array([0.0, 0.0, 30.0]), np.array([0.0, 0.0, 1.0]))
    with pytest.raises(JointError) as err:
        build_environment(thick_block, [outer, inner])
    assert err.value.joint_id == "deep"
    assert "deep" in str(err.value)


def test_joint_without_free_cell_on_its_side_names_the_joint(plate: Workpiece) -> None:
    # normal pointing into the plate's mid-plane, max_snap too small to get round it
    bad = Joint("7", np.array([0.0, 0.0, 2.0]), np.array([0.0, 0.0, -1.0]))
    ok = Joint("8", np.array([10.0, 0.0, 2.0]), np.array([0.0, 0.0, 1.0]))
    params = EnvironmentParams(grid=GridParams(), max_snap=2)
    with pytest.raises(JointError, match="joint 7"):
        build_environment(plate, [ok, bad], params)


def test_far_joint_warns(
    plate: Workpiece, plate_joints: list[Joint], caplog: pytest.LogCaptureFixture
) -> None:
    far = Joint("far", np.array([0.0, 0.0, 40.0]))
    env = build_environment(plate, [*plate_joints, far])
    assert any("far" in w for w in env.warnings)
    assert "far" in caplog.text
