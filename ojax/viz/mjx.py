"""Figures of the MuJoCo MJX studies (``ojax robot --crawl`` / ``--swim``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ojax.viz.common import plt, save_figure

MM = 1e3


def plot_crawl_study(path, r, an, bound, mus, mt, ms) -> Path:
    """Stride over the toe x sole friction grid, against the analytic model, and rollouts.

    Arguments:
        path: the PNG to write (atomically).
        r: the :class:`~ojax.CrawlRollout` of the grid.
        an: ``analytic_stride``'s dict of analytic strides (m) per reading.
        bound: the MJX model's no-slip stride bound (m).
        mus: (n,) the friction values of the grid axes; mt, ms: (n*n,) toe and sole mu.
    """
    stride = np.asarray(r.stride)
    fig, ax = plt.subplots(1, 3, figsize=(14, 4))
    n = mus.shape[0]
    h = 0.5 * (mus[1] - mus[0])
    lim = float(np.max(np.abs(stride))) * MM
    im = ax[0].imshow(
        (stride * MM).reshape(n, n).T, origin="lower", cmap="RdBu_r", vmin=-lim, vmax=lim,
        extent=[mus[0] - h, mus[-1] + h, mus[0] - h, mus[-1] + h],
    )  # fmt: skip
    ax[0].set(xlabel="mu_toe", ylabel="mu_sole", title="MJX stride per cycle (mm)")
    fig.colorbar(im, ax=ax[0])
    dmu = ms - mt
    ax[1].plot(dmu, stride * MM, "o", label="MJX")
    ax[1].plot(dmu, an["printed"] * MM, "s", mfc="none", label="analytic (Eq. 15-16 printed)")
    ax[1].plot(dmu, an["mirrored"] * MM, "^", mfc="none", label="analytic (rear mirrored)")
    ax[1].axhline(0, color="k", lw=0.5)
    ax[1].axhline(bound * MM, color="gray", ls="--", lw=0.8, label="MJX no-slip bound")
    ax[1].axhline(-bound * MM, color="gray", ls="--", lw=0.8)
    ax[1].set(xlabel="mu_sole - mu_toe", ylabel="stride (mm / cycle)", title="stride")
    ax[1].legend(fontsize=8)
    for k in {int(np.argmax(stride)), int(np.argmin(stride)), int(np.argmin(np.abs(dmu)))}:
        ax[2].plot(r.t, (np.asarray(r.x[k]) - float(r.x[k, 0])) * MM,
                   label=f"toe {mt[k]:.1f}, sole {ms[k]:.1f}")  # fmt: skip
    ax[2].set(xlabel="t (s)", ylabel="torso x (mm)", title="MJX crawl rollouts")
    ax[2].legend(fontsize=8)
    return save_figure(fig, path)


def plot_swim_study(path, r, names) -> Path:
    """Position and forward velocity against time of each gait's MJX swimming rollout."""
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    for k, name in enumerate(names):
        ax[0].plot(r.t, np.asarray(r.x[k]) * MM, label=name)
        ax[1].plot(r.t, np.asarray(r.v[k]) * MM, label=name)
    ax[0].set(xlabel="t (s)", ylabel="x (mm)", title="MJX swimming rollouts")
    ax[1].set(xlabel="t (s)", ylabel="forward velocity (mm/s)")
    ax[0].legend(fontsize=8)
    return save_figure(fig, path)
