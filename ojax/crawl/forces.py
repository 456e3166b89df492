"""Fig. 6's forces against theta for each mu: the ground reaction and friction forces of
both feet over one crawl cycle (:func:`ojax.crawl_cycle` with the paper's no-slip
anchoring), one cycle per friction value.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ojax.crawl.dynamics import Actuation, crawl_cycle
from ojax.crawl.geometry import check_rear
from ojax.design import MU_RANGE, CrawlDesign

#: The paper's friction coefficients of Fig. 6.
FIG6_MUS = (0.1, 0.2, 0.3, 0.4, 0.5)
#: The actuation of Fig. 6: 0.1 -> 0.5 rad in 16 samples per half cycle, 1 s per cycle.
FIG6_ACTUATION = Actuation(n_half=16)


class Fig6Forces(NamedTuple):
    """Forces of one crawl cycle per friction coefficient (NumPy arrays; N, rad).

    Attributes:
        mus: (M,) the friction coefficients (every foot surface alike).
        theta: (K,) body angle of each sample (rad).
        phase: (K,) 0 (first half, t-1: front anchored) or 1 (second half, t).
        F_R_front, F_R_rear: (M, K) normal ground reaction forces (N), Eq. 6.
        F_F_front, F_F_rear: (M, K) friction forces (N), signs as in
            :class:`ojax.CrawlCycle`.
    """

    mus: np.ndarray
    theta: np.ndarray
    phase: np.ndarray
    F_R_front: np.ndarray
    F_R_rear: np.ndarray
    F_F_front: np.ndarray
    F_F_rear: np.ndarray


def fig6_forces(
    design: CrawlDesign | None = None,
    mus=FIG6_MUS,
    actuation: Actuation = FIG6_ACTUATION,
    *,
    rear: str = "mirror",
) -> Fig6Forces:
    """Ground reaction and friction forces over one cycle for each ``mu`` (Fig. 6).

    Every foot surface gets the same ``mu`` (the paper's single coefficient of Eq. 6), and
    the cycle follows the paper's kinematics (``crawl_cycle(..., anchoring="no_slip")``):
    the front foot anchored in the first half, the rear foot in the second. (With one
    ``mu`` on every surface the slip model's hold margin is exactly 0, so it would blend
    the two anchorings 50/50; MODEL.md.)

    Arguments:
        design: :class:`ojax.CrawlDesign` (default: the paper's); its frictions are replaced.
        mus: friction coefficients, each in (0, 2].
        actuation: :class:`ojax.crawl.Actuation`; default 0.1 -> 0.5 rad in 16 samples per
            half cycle, 1 s per cycle.
        rear: reading of Eqs. 15-16, ``"mirror"`` (default) or ``"printed"`` (see
            :func:`ojax.crawl.cog_offsets`).

    Returns:
        :class:`Fig6Forces`.

    Example:
        >>> f = fig6_forces(mus=(0.2, 0.4), actuation=Actuation(n_half=4))
        >>> f.F_R_front.shape, f.theta.shape
        ((2, 8), (8,))
    """
    design = CrawlDesign() if design is None else design
    check_rear(rear)
    actuation.validate()
    theta = actuation.profile()
    keys = ("F_R_front", "F_R_rear", "F_F_front", "F_F_rear")
    mus = tuple(mus)
    if not mus:
        raise ValueError("mus must hold at least one friction coefficient")
    for mu in mus:
        if not MU_RANGE[0] < float(mu) <= MU_RANGE[1]:
            raise ValueError(f"mus must lie in ({MU_RANGE[0]}, {MU_RANGE[1]}], got {mu!r}")

    def one(m):  # every foot surface gets the same mu
        d = design.replace(mu_toe_f=m, mu_sole_f=m, mu_toe_r=m, mu_sole_r=m)
        return crawl_cycle(theta, actuation.dt, d, rear=rear, anchoring="no_slip")

    # one compiled cycle for all mus (vmap), not one trace per mu
    c = jax.jit(jax.vmap(one))(jnp.asarray(mus, jnp.result_type(design.mu_toe_f)))
    return Fig6Forces(
        mus=np.asarray(mus, dtype=np.float64),
        theta=np.asarray(c.theta[0]),
        phase=np.asarray(c.phase[0]),
        **{k: np.asarray(getattr(c, k)) for k in keys},
    )
