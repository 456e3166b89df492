"""The public surface: every name ``ojax`` exports is a contract; the layout's rules hold.

The names below are what ``ojax`` exported when the package was split into subpackages;
other code and checks call them so. The source rules (no private name imported from
another room, function-level imports only of heavy optional dependencies) are read from
the AST of every module; the layers themselves are import-linter contracts
(pyproject.toml, run by .ci/run).
"""

import ast
import importlib
import pkgutil
from pathlib import Path

import pytest

import ojax

EXPORTS = [
    "ARM_SWEEP_SCHEMA",
    "ArmDesign",
    "ArmJoints",
    "ArmSweep",
    "ArmSweepRow",
    "BodyState",
    "ChunkStore",
    "Comparison",
    "ContactReport",
    "CrawlCycle",
    "CrawlDesign",
    "CrawlObjectives",
    "CrawlRollout",
    "CrawlSweep",
    "Cycle",
    "CycleMetrics",
    "CycleRollout",
    "DesignGradient",
    "DesignLoopResult",
    "Fluid",
    "GaitPlan",
    "GroundReaction",
    "HalfCycle",
    "JointTrajectory",
    "LegEquivalent",
    "PaddleState",
    "Param",
    "PathResult",
    "Pin",
    "Refinement",
    "RootResult",
    "SWEEP_HI",
    "SWEEP_LO",
    "ShortestPath",
    "Stroke",
    "SweepResult",
    "SwimBody",
    "SwimCodesignResult",
    "SwimComparison",
    "SwimOptResult",
    "SwimResult",
    "SwimRollout",
    "TrajOptConfig",
    "TrajOptResult",
    "TurnResult",
    "Workspace",
    "actuation_profile",
    "arm_design_feasible",
    "arm_dh_table",
    "arm_fk",
    "arm_fk_dh",
    "arm_joints",
    "arm_sweep_metrics",
    "best_designs",
    "body_state",
    "bracketed_root",
    "check_contacts",
    "check_gait",
    "chord_length",
    "circumradius",
    "compare_swim_strokes",
    "compare_with_astar",
    "comparison_table",
    "contact_node_mask",
    "crawl_cycle",
    "crawl_envelope",
    "crawl_objectives",
    "crawl_rollout",
    "cycle_metrics",
    "derive_theta_int",
    "design_gradient",
    "dh_transform",
    "evaluate_trajectory",
    "figure_eight_course",
    "fit_trajectory",
    "fk_from_dh_table",
    "follow_path",
    "fourier_basis",
    "friction_finding",
    "gait_cycle_path",
    "gait_edge_costs",
    "gait_end_point",
    "gait_trajectory",
    "grid_offsets",
    "ground_reaction_forces",
    "half_cycle_displacement",
    "improve_design",
    "joint_axes",
    "leg_equivalent",
    "load_config",
    "make_mesh",
    "make_pin",
    "max_yaw_rate",
    "optimize_gait",
    "optimize_gait_batch",
    "optimize_swim_stroke",
    "optimize_turn",
    "paddle_force",
    "paddle_normal",
    "paddle_state",
    "pareto_mask",
    "plan_gait",
    "polyline_metrics",
    "projected_area",
    "random_trajectory",
    "refine_designs",
    "robot_mjcf",
    "rollout_cycles",
    "run_arm_sweep",
    "run_crawl_sweep",
    "run_sweep",
    "sample_arm_designs",
    "save_npz_atomic",
    "shortest_path",
    "square_course",
    "stroke_endpoints",
    "swim_codesign",
    "swim_codesign_sweep",
    "swim_rollout",
    "swim_simulate",
    "thrust",
    "time_grid",
    "tower_feasible",
    "tower_height",
    "tower_height_squared",
    "trajectory_from_path",
    "trajopt_config",
    "trajopt_seed_path",
    "uniform_batch",
    "validate_config",
    "workspace",
]

ROOMS = ("arm", "crawl", "swim", "search", "sweep", "numerics", "mjx", "viz", "cli")
PKG = Path(ojax.__file__).parent


@pytest.mark.parametrize("name", EXPORTS)
def test_every_exported_name_is_importable_from_ojax(name):
    assert getattr(ojax, name) is not None


def test_subpackages_are_namespaces_of_the_same_objects():
    assert ojax.search.shortest_path is ojax.shortest_path
    assert ojax.arm.tower_height is ojax.tower_height
    assert ojax.crawl.crawl_cycle is ojax.crawl_cycle
    assert ojax.swim.plan_gait is ojax.plan_gait
    assert ojax.sweep.run_sweep is ojax.run_sweep
    assert ojax.mjx.robot_mjcf is ojax.robot_mjcf
    assert ojax.numerics.bracketed_root is ojax.bracketed_root


def _modules():
    for m in pkgutil.walk_packages(ojax.__path__, "ojax."):
        if m.name.endswith("__main__"):  # importing it runs the console script
            continue
        yield m.name, Path(importlib.import_module(m.name).__file__)


def _room(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def test_no_private_name_is_imported_from_another_room():
    bad = []
    for name, path in _modules():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("ojax"):
                if _room(node.module) == _room(name):
                    continue
                private_mod = any(p.startswith("_") for p in node.module.split(".")[1:])
                private = [a.name for a in node.names if a.name.startswith("_")]
                if private or private_mod:
                    bad.append(f"{name}: from {node.module} import {private or '...'}")
    assert not bad, bad


# heavy or optional: MuJoCo, plotting (matplotlib, its Pillow), Pallas/multihost (accelerators)
HEAVY = ("mujoco", "matplotlib", "PIL", "jax.experimental")


def test_function_level_imports_only_for_heavy_optional_dependencies():
    """Inside functions, only heavy optional dependencies are imported; the CLI is exempt.

    The command modules import the models inside their run functions, so that building the
    parser (``ojax --help``) imports no JAX.
    """
    bad = []
    for name, path in _modules():
        if _room(name) == "cli":
            continue
        tree = ast.parse(path.read_text())
        for fn in ast.walk(tree):
            if not isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            for node in ast.walk(fn):
                mods = []
                if isinstance(node, ast.Import):
                    mods = [a.name for a in node.names]
                elif isinstance(node, ast.ImportFrom):
                    mods = [node.module or ""]
                bad += [f"{name}.{fn.name}: {m}" for m in mods if not m.startswith(HEAVY)]
    assert not bad, bad


def test_no_module_past_the_size_limit():
    sizes = {n: len(p.read_text().splitlines()) for n, p in _modules()}
    assert max(sizes.values()) <= 560, sorted(sizes.items(), key=lambda kv: -kv[1])[:3]
