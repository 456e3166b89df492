"""ojax: a differentiable JAX simulator of a multi-locomotion origami robot.

The public surface: every name of ``__all__`` is a contract, imported from its module on
first use (``import ojax`` alone imports no JAX). Every function is pure, jit- and
vmap-compatible, SI units inside (m, rad, kg, N, s). The subpackages are namespaces too:

- :mod:`ojax.design`: the design pytrees (``ArmDesign``, ``CrawlDesign``, ``Fluid``);
- :mod:`ojax.arm`: Kresling towers (Eq. 18), DH kinematics (Eqs. 19-21), joint space, thrust;
- :mod:`ojax.crawl`: the crawling model (Eqs. 5-17, Fig. 6), its sweep and refinement;
- :mod:`ojax.swim`: paddle dynamics, strokes, the A* gait planner, trajectory optimization,
  the self-propelled swimmer;
- :mod:`ojax.search`: generic exact grid shortest paths (no robot in it);
- :mod:`ojax.sweep`: the chunked, sharded, resumable sweep runner and its chunk store;
- :mod:`ojax.numerics`: the bracketed root finder;
- :mod:`ojax.mjx`: the MuJoCo MJX model of the robot (contact checks, rollouts);
- :mod:`ojax.viz` and :mod:`ojax.cli`: figures and the ``ojax`` console script.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

#: module -> the names ``ojax`` exports from it under their own name.
_EXPORTS = {
    "ojax.arm.hydro": ("paddle_normal", "projected_area", "thrust"),
    "ojax.arm.joint_space": ("Workspace", "joint_axes", "workspace"),
    "ojax.arm.kinematics": (
        "ArmJoints",
        "arm_dh_table",
        "arm_fk",
        "arm_fk_dh",
        "arm_joints",
        "dh_transform",
        "fk_from_dh_table",
    ),
    "ojax.arm.kresling": ("circumradius", "tower_feasible", "tower_height", "tower_height_squared"),
    "ojax.crawl.dynamics": (
        "Actuation",
        "CrawlCycle",
        "CrawlObjectives",
        "GroundReaction",
        "actuation_profile",
        "crawl_cycle",
        "crawl_objectives",
        "ground_reaction_forces",
    ),
    "ojax.crawl.forces": ("Fig6Forces", "fig6_forces"),
    "ojax.crawl.geometry": (
        "BodyState",
        "HalfCycle",
        "LegEquivalent",
        "body_state",
        "chord_length",
        "crawl_envelope",
        "half_cycle_displacement",
        "leg_equivalent",
    ),
    "ojax.crawl.refine": ("Refinement", "refine_designs"),
    "ojax.crawl.sweep": (
        "SWEEP_HI",
        "SWEEP_LO",
        "CrawlSweep",
        "best_designs",
        "friction_finding",
        "run_crawl_sweep",
    ),
    "ojax.design": ("ArmDesign", "CrawlDesign", "Fluid", "derive_theta_int"),
    "ojax.mjx": (
        "ContactReport",
        "CrawlRollout",
        "SwimRollout",
        "check_contacts",
        "check_gait",
        "contact_node_mask",
        "crawl_rollout",
        "robot_mjcf",
        "swim_rollout",
    ),
    "ojax.mjx.batched": ("batched_model", "model_template"),
    "ojax.numerics.rootfind": ("RootResult", "bracketed_root"),
    "ojax.search": ("ShortestPath", "grid_offsets", "shortest_path"),
    "ojax.sweep.config": ("Param", "load_config", "validate_config"),
    "ojax.sweep.runner": (
        "SweepResult",
        "make_mesh",
        "pareto_mask",
        "run_sweep",
        "save_npz_atomic",
        "uniform_batch",
    ),
    "ojax.sweep.store": ("ChunkStore",),
    "ojax.swim.arm_sweep": (
        "ARM_SWEEP_SCHEMA",
        "ArmContactRow",
        "ArmSweep",
        "ArmSweepRow",
        "arm_design_feasible",
        "arm_sweep_metrics",
        "contact_node_masks",
        "run_arm_sweep",
        "sample_arm_designs",
    ),
    "ojax.swim.codesign": (
        "DesignGradient",
        "DesignLoopResult",
        "design_gradient",
        "improve_design",
    ),
    "ojax.swim.compare": (
        "Comparison",
        "compare_with_astar",
        "comparison_table",
        "gait_cycle_path",
        "gait_end_point",
        "stroke_endpoints",
    ),
    "ojax.swim.body": ("SwimBody",),
    "ojax.swim.gait": ("Cycle", "GaitPlan", "Stroke", "gait_edge_costs", "plan_gait"),
    "ojax.swim.paddle": (
        "CycleMetrics",
        "PaddleState",
        "cycle_metrics",
        "paddle_force",
        "paddle_state",
        "polyline_metrics",
    ),
    "ojax.swim.selfprop": ("SwimResult", "gait_trajectory", "swim_simulate"),
    "ojax.swim.selfprop_compare": (
        "StrokeContacts",
        "SwimComparison",
        "compare_swim_strokes",
        "stroke_contacts",
    ),
    "ojax.swim.selfprop_opt": ("SwimOptResult", "optimize_swim_stroke"),
    "ojax.swim.selfprop_path": (
        "CycleRollout",
        "PathResult",
        "figure_eight_course",
        "follow_path",
        "rollout_cycles",
        "square_course",
    ),
    "ojax.swim.selfprop_turn": ("TurnResult", "max_yaw_rate", "optimize_turn"),
    "ojax.swim.trajectory": ("JointTrajectory", "fourier_basis", "time_grid"),
    "ojax.swim.trajopt": (
        "Pin",
        "TrajOptConfig",
        "TrajOptResult",
        "make_pin",
        "optimize_gait",
        "optimize_gait_batch",
    ),
}
#: exported name -> (module, its name there).
_RENAMED = {
    "trajopt_seed_path": ("ojax.swim.compare", "seed_path"),
    "evaluate_trajectory": ("ojax.swim.trajectory", "evaluate"),
    "fit_trajectory": ("ojax.swim.trajectory", "fit"),
    "trajectory_from_path": ("ojax.swim.trajectory", "from_path"),
    "random_trajectory": ("ojax.swim.trajectory", "random_coef"),
    "trajopt_config": ("ojax.swim.trajopt", "make_config"),
    "swim_codesign": ("ojax.swim.selfprop_codesign", "codesign"),
    "swim_codesign_sweep": ("ojax.swim.selfprop_codesign", "codesign_sweep"),
    "SwimCodesignResult": ("ojax.swim.selfprop_codesign", "CodesignResult"),
}
_WHERE = {name: (mod, name) for mod, names in _EXPORTS.items() for name in names}
_WHERE.update(_RENAMED)
#: the subpackages, importable as attributes (``ojax.crawl``) without an import statement.
_SUBPACKAGES = (
    "arm",
    "cli",
    "crawl",
    "design",
    "mjx",
    "numerics",
    "search",
    "sweep",
    "swim",
    "viz",
)

__all__ = sorted(_WHERE)


def __getattr__(name: str):
    """Import an exported name (or a subpackage) on first use (PEP 562).

    ``import ojax`` imports no JAX; ``ojax.X`` and ``from ojax import X`` import the
    module that defines ``X`` and return the same object as that module's.
    """
    if name in _WHERE:
        mod, attr = _WHERE[name]
        value = getattr(importlib.import_module(mod), attr)
    elif name in _SUBPACKAGES:
        value = importlib.import_module(f"{__name__}.{name}")
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_WHERE) | set(_SUBPACKAGES))
