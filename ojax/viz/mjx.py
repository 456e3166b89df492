"""Figures of the MuJoCo MJX studies (``ojax robot --crawl`` / ``--swim``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ojax.viz.common import plt, save_figure

MM = 1e3


def plot_crawl_study(path, r, an, bound, mus, mt, ms) -> Path:
    """Stride over the toe x sole friction grid, against the analytic model, and rollouts.

    Panels: the MJX stride per cycle over the grid; MJX and analytic strides against
    ``mu_sole - mu_toe``; the measured anchor slip per cycle and the front foot's share
    of the load; torso x of three rollouts.

    Arguments:
        path: the PNG to write (atomically).
        r: the :class:`~ojax.CrawlRollout` of the grid.
        an: ``analytic_stride``'s dict of analytic strides (m) per reading.
        bound: the MJX model's no-slip stride (m).
        mus: (n,) the friction values of the grid axes; mt, ms: (n*n,) toe and sole mu.
    """
    stride = np.asarray(r.stride)
    fig, axs = plt.subplots(2, 2, figsize=(12, 8.5))
    ax = axs.ravel()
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
    ax[1].plot(dmu, an["mirrored"] * MM, "^", mfc="none", label="analytic (mirror reading)")
    ax[1].plot(dmu, an["printed"] * MM, "s", mfc="none", label="analytic (Eq. 15-16 printed)")
    ax[1].axhline(0, color="k", lw=0.5)
    for sgn in (1, -1):
        ax[1].axhline(sgn * bound * MM, color="gray", ls="--", lw=0.8,
                      label="MJX no-slip stride" if sgn > 0 else None)  # fmt: skip
    ax[1].set(xlabel="mu_sole - mu_toe", ylabel="stride (mm / cycle)", title="stride")
    ax[1].legend(fontsize=8)
    slip = np.asarray(r.anchor_slip()) * MM  # (B, 2 n_cycles)
    ratio = ms / mt
    ax[2].semilogx(ratio, slip[:, 0::2].mean(1), "o", label="front sole, body bends")
    ax[2].semilogx(ratio, slip[:, 1::2].mean(1), "v", label="rear sole, body unbends")
    share = float(np.mean(np.asarray(r.load_front())))
    for x, ls in (((1 - share) / share, "--"), (share / (1 - share), ":")):
        ax[2].axvline(x, color="gray", ls=ls, lw=0.8)
    ax[2].axhline(0, color="k", lw=0.5)
    ax[2].set_xticks([0.2, 0.5, 1, 2, 5], ["0.2", "0.5", "1", "2", "5"])
    ax[2].minorticks_off()
    ax[2].set(xlabel="mu_sole / mu_toe (lines: N_rear / N_front, N_front / N_rear)",
              ylabel="anchor slip per half cycle (mm)",
              title=f"measured anchor slip (front foot's load share {share:.2f})")  # fmt: skip
    ax[2].legend(fontsize=8)
    for k in {int(np.argmax(stride)), int(np.argmin(stride)), int(np.argmin(np.abs(dmu)))}:
        ax[3].plot(r.t, (np.asarray(r.x[k]) - float(r.x[k, 0])) * MM,
                   label=f"toe {mt[k]:.1f}, sole {ms[k]:.1f}")  # fmt: skip
    ax[3].set(xlabel="t (s)", ylabel="torso x (mm)", title="MJX crawl rollouts")
    ax[3].legend(fontsize=8)
    fig.tight_layout()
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
