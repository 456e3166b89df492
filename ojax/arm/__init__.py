"""The swimming arm as a mechanism: Kresling towers, kinematics, joint space, plate drag.

Why a room of its own: the arm's geometry (Eq. 18), its DH kinematics (Eqs. 19-21, Table 2),
its joint-space point cloud and the thrust of its paddle plate (F = 1/2 C_d rho A V^2) are
used by the gait planner and trajectory optimizer (:mod:`ojax.swim`) and by the MuJoCo model
(:mod:`ojax.mjx`) alike, so they sit below both.
"""

from ojax.arm.hydro import paddle_normal, projected_area, thrust
from ojax.arm.joint_space import Workspace, joint_axes, workspace
from ojax.arm.kinematics import (
    ArmJoints,
    arm_dh_table,
    arm_fk,
    arm_fk_dh,
    arm_joints,
    dh_transform,
    fk_from_dh_table,
)
from ojax.arm.kresling import circumradius, tower_feasible, tower_height, tower_height_squared

__all__ = [
    "ArmJoints",
    "Workspace",
    "arm_dh_table",
    "arm_fk",
    "arm_fk_dh",
    "arm_joints",
    "circumradius",
    "dh_transform",
    "fk_from_dh_table",
    "joint_axes",
    "paddle_normal",
    "projected_area",
    "thrust",
    "tower_feasible",
    "tower_height",
    "tower_height_squared",
    "workspace",
]
