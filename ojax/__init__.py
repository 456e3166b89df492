"""ojax: a differentiable JAX simulator of a multi-locomotion origami robot.

Public surface. Every function is pure, jit- and vmap-compatible, SI units inside.
"""

from ojax.design import ArmDesign, CrawlDesign, Fluid, derive_theta_int
from ojax.hydro import paddle_normal, projected_area, thrust
from ojax.kinematics import (
    ArmJoints,
    arm_dh_table,
    arm_fk,
    arm_fk_dh,
    arm_joints,
    dh_transform,
    fk_from_dh_table,
)
from ojax.kresling import circumradius, tower_feasible, tower_height, tower_height_squared
from ojax.workspace import Workspace, joint_axes, workspace

__version__ = "0.1.0"
