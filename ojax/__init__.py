"""ojax: a differentiable JAX simulator of a multi-locomotion origami robot.

Public surface. Every function is pure, jit- and vmap-compatible, SI units inside.
"""

from ojax.crawl import (
    BodyState,
    HalfCycle,
    LegEquivalent,
    body_state,
    chord_length,
    crawl_envelope,
    half_cycle_displacement,
    leg_equivalent,
)
from ojax.crawl_dynamics import (
    CrawlCycle,
    CrawlObjectives,
    GroundReaction,
    actuation_profile,
    crawl_cycle,
    crawl_objectives,
    ground_reaction_forces,
)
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
from ojax.rootfind import RootResult, bracketed_root
from ojax.workspace import Workspace, joint_axes, workspace

__version__ = "0.1.0"
