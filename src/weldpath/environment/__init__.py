"""Environment model: voxel grid, exact clearance and virtual weld joints (paper section 3)."""

from weldpath.environment.clearance import BucketedMesh, ClearanceChecker
from weldpath.environment.grid import GridParams, VoxelGrid, build_grid
from weldpath.environment.model import Environment, EnvironmentParams, build_environment
from weldpath.environment.virtual import VirtualJoint, classify_joints, snap_joints

__all__ = [
    "BucketedMesh",
    "ClearanceChecker",
    "Environment",
    "EnvironmentParams",
    "GridParams",
    "VirtualJoint",
    "VoxelGrid",
    "build_environment",
    "build_grid",
    "classify_joints",
    "snap_joints",
]
