"""ojax: a differentiable JAX simulator of a multi-locomotion origami robot.

Public surface. Every function is pure, jit- and vmap-compatible, SI units inside.
"""

from ojax.arm_sweep import (
    ARM_SWEEP_SCHEMA,
    ArmSweep,
    ArmSweepRow,
    arm_design_feasible,
    arm_sweep_metrics,
    run_arm_sweep,
    sample_arm_designs,
)
from ojax.chunkstore import ChunkStore
from ojax.codesign import DesignGradient, DesignLoopResult, design_gradient, improve_design
from ojax.config import Param, load_config, validate_config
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
from ojax.crawl_refine import Refinement, refine_designs
from ojax.crawl_sweep import (
    SWEEP_HI,
    SWEEP_LO,
    CrawlSweep,
    best_designs,
    friction_finding,
    run_crawl_sweep,
)
from ojax.design import ArmDesign, CrawlDesign, Fluid, derive_theta_int
from ojax.gait import Cycle, GaitPlan, Stroke, gait_edge_costs, plan_gait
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
from ojax.mjx import (  # MuJoCo MJX model: checks and rollouts, not gradients
    ContactReport,
    CrawlRollout,
    SwimRollout,
    check_contacts,
    check_gait,
    contact_node_mask,
    crawl_rollout,
    robot_mjcf,
    swim_rollout,
)
from ojax.rootfind import RootResult, bracketed_root
from ojax.search import ShortestPath, grid_offsets, shortest_path
from ojax.sweep import (
    SweepResult,
    make_mesh,
    pareto_mask,
    run_sweep,
    save_npz_atomic,
    uniform_batch,
)
from ojax.swim_dynamics import (
    CycleMetrics,
    PaddleState,
    cycle_metrics,
    paddle_force,
    paddle_state,
    polyline_metrics,
)
from ojax.trajectory import JointTrajectory, fourier_basis, time_grid
from ojax.trajectory import evaluate as evaluate_trajectory
from ojax.trajectory import fit as fit_trajectory
from ojax.trajectory import from_path as trajectory_from_path
from ojax.trajectory import random_coef as random_trajectory
from ojax.trajopt import (
    Pin,
    TrajOptConfig,
    TrajOptResult,
    make_pin,
    optimize_gait,
    optimize_gait_batch,
)
from ojax.trajopt import make_config as trajopt_config
from ojax.trajopt_compare import (
    Comparison,
    compare_with_astar,
    comparison_table,
    gait_cycle_path,
    gait_end_point,
    stroke_endpoints,
)
from ojax.trajopt_compare import seed_path as trajopt_seed_path
from ojax.workspace import Workspace, joint_axes, workspace

__version__ = "0.1.0"
