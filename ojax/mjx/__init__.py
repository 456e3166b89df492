"""MuJoCo MJX model of the whole robot: MJCF, batched contact checks, rollouts.

One MJX model serves a batch of designs (:mod:`ojax.mjx.batched`): a template of the
static topology, per-design fields computed in JAX.

Gradients in ojax come from the analytic models; MJX is used for checks and rollouts
(reverse-mode through MJX contacts is unreliable: a while-loop solver, NaNs at contact
onset). ``mujoco`` and ``mujoco-mjx`` are pinned as a matched pair in pyproject.toml.
"""

from ojax.mjx.batched import (
    BATCHED_FIELDS,
    TEMPLATE_FIELDS,
    ModelTemplate,
    batched_model,
    design_fields,
    model_axes,
    model_template,
)
from ojax.mjx.batched_check import design_distances, grid_q, node_distances
from ojax.mjx.contact import (
    ContactReport,
    check_contacts,
    check_gait,
    contact_node_mask,
    crawl_arm_contacts,
    is_batched,
)
from ojax.mjx.mjcf import (
    CATEGORIES,
    MODES,
    SlideCoupling,
    robot_mjcf,
    slide_coupling,
    slide_exact,
)
from ojax.mjx.rollout import (
    CrawlRollout,
    SwimRollout,
    analytic_stride,
    bend_ctrl,
    crawl_rollout,
    crawl_rollout_c,
    crawl_theta_schedule,
    gait_reference,
    no_slip_stride,
    plate_drag,
    resample_cycle,
    swim_rollout,
)

__all__ = [
    "BATCHED_FIELDS",
    "CATEGORIES",
    "ContactReport",
    "CrawlRollout",
    "MODES",
    "ModelTemplate",
    "SlideCoupling",
    "SwimRollout",
    "TEMPLATE_FIELDS",
    "analytic_stride",
    "batched_model",
    "bend_ctrl",
    "check_contacts",
    "check_gait",
    "contact_node_mask",
    "crawl_arm_contacts",
    "crawl_rollout",
    "crawl_rollout_c",
    "crawl_theta_schedule",
    "design_distances",
    "design_fields",
    "gait_reference",
    "grid_q",
    "is_batched",
    "model_axes",
    "model_template",
    "no_slip_stride",
    "node_distances",
    "plate_drag",
    "resample_cycle",
    "robot_mjcf",
    "slide_coupling",
    "slide_exact",
    "swim_rollout",
]
