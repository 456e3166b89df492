"""MuJoCo MJX model of the whole robot: MJCF, batched contact checks, rollouts.

Gradients in ojax come from the analytic models; MJX is used for checks and rollouts
(reverse-mode through MJX contacts is unreliable: a while-loop solver, NaNs at contact
onset). ``mujoco`` and ``mujoco-mjx`` are pinned as a matched pair in pyproject.toml.
"""

from ojax.mjx.contact import (
    ContactReport,
    check_contacts,
    check_gait,
    contact_node_mask,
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
    "CATEGORIES",
    "ContactReport",
    "CrawlRollout",
    "MODES",
    "SlideCoupling",
    "SwimRollout",
    "analytic_stride",
    "bend_ctrl",
    "check_contacts",
    "check_gait",
    "contact_node_mask",
    "crawl_rollout",
    "crawl_rollout_c",
    "crawl_theta_schedule",
    "gait_reference",
    "no_slip_stride",
    "plate_drag",
    "resample_cycle",
    "robot_mjcf",
    "slide_coupling",
    "slide_exact",
    "swim_rollout",
]
