"""ojax: a differentiable JAX simulator of a multi-locomotion origami robot.

The public surface: every name below is a contract. Every function is pure, jit- and
vmap-compatible, SI units inside (m, rad, kg, N, s). The subpackages are namespaces too:

- :mod:`ojax.design`: the design pytrees (``ArmDesign``, ``CrawlDesign``, ``Fluid``);
- :mod:`ojax.arm`: Kresling towers (Eq. 18), DH kinematics (Eqs. 19-21), joint space, thrust;
- :mod:`ojax.crawl`: the crawling model (Eqs. 5-17, Fig. 6), its sweep and refinement;
- :mod:`ojax.swim`: paddle dynamics, strokes, the A* gait planner, trajectory optimization;
- :mod:`ojax.search`: generic exact grid shortest paths (no robot in it);
- :mod:`ojax.sweep`: the chunked, sharded, resumable sweep runner and its chunk store;
- :mod:`ojax.numerics`: the bracketed root finder;
- :mod:`ojax.mjx`: the MuJoCo MJX model of the robot (contact checks, rollouts);
- :mod:`ojax.viz` and :mod:`ojax.cli`: figures and the ``ojax`` console script.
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
from ojax.crawl.dynamics import (
    Actuation,
    CrawlCycle,
    CrawlObjectives,
    GroundReaction,
    actuation_profile,
    crawl_cycle,
    crawl_objectives,
    ground_reaction_forces,
)
from ojax.crawl.forces import Fig6Forces, fig6_forces
from ojax.crawl.geometry import (
    BodyState,
    HalfCycle,
    LegEquivalent,
    body_state,
    chord_length,
    crawl_envelope,
    half_cycle_displacement,
    leg_equivalent,
)
from ojax.crawl.refine import Refinement, refine_designs
from ojax.crawl.sweep import (
    SWEEP_HI,
    SWEEP_LO,
    CrawlSweep,
    best_designs,
    friction_finding,
    run_crawl_sweep,
)
from ojax.design import ArmDesign, CrawlDesign, Fluid, derive_theta_int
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
from ojax.numerics.rootfind import RootResult, bracketed_root
from ojax.search import ShortestPath, grid_offsets, shortest_path
from ojax.sweep.config import Param, load_config, validate_config
from ojax.sweep.runner import (
    SweepResult,
    make_mesh,
    pareto_mask,
    run_sweep,
    save_npz_atomic,
    uniform_batch,
)
from ojax.sweep.store import ChunkStore
from ojax.swim.arm_sweep import (
    ARM_SWEEP_SCHEMA,
    ArmSweep,
    ArmSweepRow,
    arm_design_feasible,
    arm_sweep_metrics,
    run_arm_sweep,
    sample_arm_designs,
)
from ojax.swim.codesign import DesignGradient, DesignLoopResult, design_gradient, improve_design
from ojax.swim.compare import (
    Comparison,
    compare_with_astar,
    comparison_table,
    gait_cycle_path,
    gait_end_point,
    stroke_endpoints,
)
from ojax.swim.compare import seed_path as trajopt_seed_path
from ojax.swim.gait import Cycle, GaitPlan, Stroke, gait_edge_costs, plan_gait
from ojax.swim.paddle import (
    CycleMetrics,
    PaddleState,
    cycle_metrics,
    paddle_force,
    paddle_state,
    polyline_metrics,
)
from ojax.swim.trajectory import JointTrajectory, fourier_basis, time_grid
from ojax.swim.trajectory import evaluate as evaluate_trajectory
from ojax.swim.trajectory import fit as fit_trajectory
from ojax.swim.trajectory import from_path as trajectory_from_path
from ojax.swim.trajectory import random_coef as random_trajectory
from ojax.swim.trajopt import (
    Pin,
    TrajOptConfig,
    TrajOptResult,
    make_pin,
    optimize_gait,
    optimize_gait_batch,
)
from ojax.swim.trajopt import make_config as trajopt_config

__version__ = "0.1.0"
