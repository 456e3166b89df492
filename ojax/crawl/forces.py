"""Fig. 6's forces against theta for each mu: the ground reaction and friction forces of
both feet over one crawl cycle (:func:`ojax.crawl_cycle`), one cycle per friction value.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ojax.crawl.dynamics import Actuation, crawl_cycle
from ojax.design import CrawlDesign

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
) -> Fig6Forces:
    """Ground reaction and friction forces over one cycle for each ``mu`` (Fig. 6).

    Every foot surface gets the same ``mu`` (the paper's single coefficient of Eq. 6).

    Arguments:
        design: :class:`ojax.CrawlDesign` (default: the paper's); its frictions are replaced.
        mus: friction coefficients, each in (0, 2].
        actuation: :class:`ojax.crawl.Actuation`; default 0.1 -> 0.5 rad in 16 samples per
            half cycle, 1 s per cycle.

    Returns:
        :class:`Fig6Forces`.

    Example:
        >>> f = fig6_forces(mus=(0.2, 0.4), actuation=Actuation(n_half=4))
        >>> f.F_R_front.shape, f.theta.shape
        ((2, 8), (8,))
    """
    design = CrawlDesign() if design is None else design
    actuation.validate()
    theta = actuation.profile()
    keys = ("F_R_front", "F_R_rear", "F_F_front", "F_F_rear")
    out = {k: [] for k in keys}
    c = None
    for mu in mus:
        m = np.float32(mu)
        d = design.replace(mu_toe_f=m, mu_sole_f=m, mu_toe_r=m, mu_sole_r=m)
        c = crawl_cycle(theta, actuation.dt, d)
        for k in keys:
            out[k].append(np.asarray(getattr(c, k)))
    if c is None:
        raise ValueError("mus must hold at least one friction coefficient")
    return Fig6Forces(
        mus=np.asarray(mus, dtype=np.float64),
        theta=np.asarray(c.theta),
        phase=np.asarray(c.phase),
        **{k: np.stack(v) for k, v in out.items()},
    )
