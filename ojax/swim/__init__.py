"""Swimming: paddle dynamics, strokes, the A* gait planner, trajectory optimization, co-design.

Why a room of its own: everything that turns the arm (:mod:`ojax.arm`) into a swimmer lives
here: the paddle's quasi-steady plate drag along a stroke, smooth periodic strokes
(Fourier joint trajectories), the paper's breaststroke planner on the joint grid (built on
the generic :mod:`ojax.search`), gradient-based stroke optimization (optax), co-design
gradients, the arm design sweep, and the self-propelled swimmer (a planar body that moves
under its paddles) with its speed- and efficiency-optimal strokes. It may use the MuJoCo
contact check (:mod:`ojax.mjx`) to plan around contacts, and compares with the MJX rollout.
"""

from ojax.swim.arm_sweep import (
    ARM_SWEEP_SCHEMA,
    ArmContactRow,
    ArmSweep,
    ArmSweepRow,
    arm_design_feasible,
    arm_sweep_metrics,
    contact_node_masks,
    run_arm_sweep,
    sample_arm_designs,
)
from ojax.swim.body import SwimBody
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
from ojax.swim.selfprop import SwimResult, gait_trajectory, swim_simulate
from ojax.swim.selfprop_codesign import CodesignResult as SwimCodesignResult
from ojax.swim.selfprop_codesign import codesign as swim_codesign
from ojax.swim.selfprop_codesign import codesign_sweep as swim_codesign_sweep
from ojax.swim.selfprop_compare import (
    StrokeContacts,
    SwimComparison,
    compare_swim_strokes,
    stroke_contacts,
)
from ojax.swim.selfprop_opt import SwimOptResult, optimize_swim_stroke
from ojax.swim.selfprop_path import (
    CycleRollout,
    PathResult,
    figure_eight_course,
    follow_path,
    rollout_cycles,
    square_course,
)
from ojax.swim.selfprop_turn import TurnResult, max_yaw_rate, optimize_turn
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

__all__ = [
    "ARM_SWEEP_SCHEMA",
    "ArmContactRow",
    "ArmSweep",
    "ArmSweepRow",
    "Comparison",
    "Cycle",
    "CycleMetrics",
    "CycleRollout",
    "DesignGradient",
    "DesignLoopResult",
    "GaitPlan",
    "JointTrajectory",
    "PaddleState",
    "PathResult",
    "Pin",
    "Stroke",
    "SwimBody",
    "SwimCodesignResult",
    "StrokeContacts",
    "SwimComparison",
    "SwimOptResult",
    "SwimResult",
    "TrajOptConfig",
    "TrajOptResult",
    "TurnResult",
    "arm_design_feasible",
    "arm_sweep_metrics",
    "compare_swim_strokes",
    "compare_with_astar",
    "contact_node_masks",
    "comparison_table",
    "cycle_metrics",
    "design_gradient",
    "evaluate_trajectory",
    "figure_eight_course",
    "fit_trajectory",
    "follow_path",
    "fourier_basis",
    "gait_cycle_path",
    "gait_edge_costs",
    "gait_end_point",
    "gait_trajectory",
    "improve_design",
    "make_pin",
    "max_yaw_rate",
    "optimize_gait",
    "optimize_gait_batch",
    "optimize_swim_stroke",
    "optimize_turn",
    "paddle_force",
    "paddle_state",
    "plan_gait",
    "polyline_metrics",
    "random_trajectory",
    "rollout_cycles",
    "run_arm_sweep",
    "sample_arm_designs",
    "square_course",
    "stroke_contacts",
    "stroke_endpoints",
    "swim_codesign",
    "swim_codesign_sweep",
    "swim_simulate",
    "time_grid",
    "trajectory_from_path",
    "trajopt_config",
    "trajopt_seed_path",
]
