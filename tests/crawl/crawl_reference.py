"""NumPy float64 references of the crawl model, written from the robot's geometry.

The body is a circular arc whose chord ``a = L sin(theta) / theta`` runs from the rear
end to the front end at inclination ``beta``; each leg is a rigid vector from its foot's
reference point to its body end, the leg's rest vector ``(b - r, h + H + r)`` (ahead,
up) turned by its inclination. A mirror-image leg is that vector reflected in x. A foot
that holds rolls on its toe: its reference point moves by ``r`` times the leg's turn,
the other way for a mirrored leg. Positions are chained foot -> body end -> chord ->
CoG (chord midpoint); no ojax function is called.
"""

import numpy as np
import scipy.optimize


def rot(alpha, v):
    """``v`` (x ahead, y up) turned by ``alpha`` toward +x from the vertical (clockwise)."""
    c, s = np.cos(alpha), np.sin(alpha)
    return np.array([c * v[0] + s * v[1], -s * v[0] + c * v[1]])


def leg_vector(alpha, h, H, b, r, mirror=False):
    """Foot reference point -> body end (m) of a leg at inclination ``alpha``."""
    v = rot(alpha, np.array([b - r, h + H + r]))
    return v * np.array([-1.0, 1.0]) if mirror else v


def chord(theta, L):
    return L if theta == 0 else L * np.sin(theta) / theta


def _legs(beta, theta, d, mirror):
    vf = leg_vector(theta - beta, d["h_f"], d["H_f"], d["b_f"], d["r_f"])
    vr = leg_vector(theta + beta, d["h_r"], d["H_r"], d["b_r"], d["r_r"], mirror)
    return vf, vr


def beta_of(theta, d):
    """beta closing the loop vertically: front end height - rear end height = a sin(beta)."""

    def g(beta):
        vf, vr = _legs(beta, theta, d, False)  # heights do not depend on the mirror
        return chord(theta, d["L"]) * np.sin(beta) - (vf[1] - vr[1])

    half = np.pi / 2 - abs(theta) - 1e-4
    return scipy.optimize.brentq(g, -half, half, xtol=1e-15, rtol=1e-14)


def state(theta, d, mirror):
    """Leg vectors, turn angles of the feet, chord and beta at body angle ``theta``."""
    beta = beta_of(theta, d)
    vf, vr = _legs(beta, theta, d, mirror)
    # the turn of each leg (its rest-vector angle plus the inclination)
    turn_f = np.arctan2(vf[0], vf[1])
    turn_r = np.arctan2(-vr[0] if mirror else vr[0], vr[1])
    return dict(beta=beta, a=chord(theta, d["L"]), vf=vf, vr=vr, turn_f=turn_f, turn_r=turn_r)


def half_cycle(theta0, theta1, d, mirror):
    """(dx_1, dx_2) (m): CoG advance bending theta0 -> theta1 on the front foot, then
    unbending theta1 -> theta0 on the rear foot, feet rolling without slip."""
    s0, s1 = state(theta0, d, mirror), state(theta1, d, mirror)
    roll_r = -1.0 if mirror else 1.0

    def cog_from_front(P_f, s):
        E_f = P_f + s["vf"][0]
        return E_f - 0.5 * s["a"] * np.cos(s["beta"])

    def rear_foot(P_f, s):
        E_r = P_f + s["vf"][0] - s["a"] * np.cos(s["beta"])
        return E_r - s["vr"][0]

    # first half: front foot holds and rolls
    P_f0 = 0.0
    P_f1 = P_f0 + d["r_f"] * (s1["turn_f"] - s0["turn_f"])
    dx1 = cog_from_front(P_f1, s1) - cog_from_front(P_f0, s0)
    # second half: rear foot holds (where the first half left it) and rolls
    P_r1 = rear_foot(P_f1, s1)
    P_r0 = P_r1 + roll_r * d["r_r"] * (s0["turn_r"] - s1["turn_r"])

    def cog_from_rear(P_r, s):
        return P_r + s["vr"][0] + 0.5 * s["a"] * np.cos(s["beta"])

    dx2 = cog_from_rear(P_r0, s0) - cog_from_rear(P_r1, s1)
    return dx1, dx2


def end_tangent_dots(theta, d, mirror):
    """Dot products of each leg's axis with its body end's tangent (0: perpendicular).

    The arc subtends 2 theta, so its tangent at the front end points at ``beta - theta``
    and at the rear end at ``beta + theta`` from the horizontal; the leg axis is the
    rest direction (0, 1) turned like the leg.
    """
    beta = beta_of(theta, d)
    ax_f = rot(theta - beta, np.array([0.0, 1.0]))
    ax_r = rot(theta + beta, np.array([0.0, 1.0])) * np.array([-1.0 if mirror else 1.0, 1.0])
    t_f = np.array([np.cos(beta - theta), np.sin(beta - theta)])
    t_r = np.array([np.cos(beta + theta), np.sin(beta + theta)])
    return float(ax_f @ t_f), float(ax_r @ t_r)


def no_slip_forces(theta, dT, d, mu, mirror, g=9.8):
    """Forces of the paper's no-slip cycle (front foot holds while theta grows, rear foot
    while it shrinks) for one ``mu`` on every surface: dict of (K,) arrays (N)."""
    K = len(theta)
    X_f, X_r, Y = np.empty(K), np.empty(K), np.empty(K)
    for k, th in enumerate(theta):
        s = state(th, d, mirror)
        E_f = s["vf"][0] + d["r_f"] * s["turn_f"]  # front foot reference at 0, rolled
        X_f[k] = E_f - 0.5 * s["a"] * np.cos(s["beta"])
        roll_r = -1.0 if mirror else 1.0
        X_r[k] = roll_r * d["r_r"] * s["turn_r"] + s["vr"][0] + 0.5 * s["a"] * np.cos(s["beta"])
        Y[k] = 0.5 * (s["vf"][1] + s["vr"][1])  # CoG at the chord midpoint
    grow = np.roll(theta, -1) >= theta
    dx = np.where(grow, np.roll(X_f, -1) - X_f, np.roll(X_r, -1) - X_r)
    stride = dx.sum()
    x = np.concatenate([[0.0], np.cumsum(dx)[:-1]])

    def acc(v, shift):  # Eq. 7 on a periodic gait
        nxt = np.concatenate([v[1:], [v[0] + shift]])
        prv = np.concatenate([[v[-1] - shift], v[:-1]])
        return (nxt - 2 * v + prv) / dT**2

    xdd, ydd = acc(x, stride), acc(Y, 0.0)
    m = d["mass"]
    # Eq. 5 per phase: m xdd = mu (F_hold - F_slide) (anchor's friction forward), and
    # m ydd = F_f + F_r - m g
    F_hold = 0.5 * (m * (ydd + g) + m * xdd / mu)
    F_slide = 0.5 * (m * (ydd + g) - m * xdd / mu)
    F_R_front = np.where(grow, F_hold, F_slide)
    F_R_rear = np.where(grow, F_slide, F_hold)
    f_slide = mu * F_slide
    f_hold = m * xdd + f_slide
    return dict(
        F_R_front=F_R_front,
        F_R_rear=F_R_rear,
        F_F_front=np.where(grow, f_hold, f_slide),
        F_F_rear=np.where(grow, f_slide, f_hold),
        stride=stride,
    )
