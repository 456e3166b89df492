"""MJCF of one swimming arm: three Kresling towers in the frames of Eq. 21 (Table 2).

Each tower is a hinge (twist ``q_i``, relative to ``theta_int``) plus a slide (height
change) along the same axis, coupled by a joint equality ``s_i = P(q_i)``: a quartic
least-squares fit of Eq. 18, ``H(theta_int + q) - H(theta_int)``, over ``[q_min, q_max]``
(:func:`slide_coupling`). The paddle body is turned about its axis by Table 2's offsets
(``PADDLE_TWIST``), so the paddle frame equals :func:`ojax.arm_fk` in the arm base frame.

Handedness: Eq. 21's base frame is right-handed (x = y × z). On the robot
(:func:`ojax.robot_mjcf`) both arms have y forward, z up and x pointing laterally
outward, which is right-handed for the right arm only. The right arm's chain is therefore
written as it is and the left arm's as its mirror image through the x-z plane of the
torso (every local frame conjugated by ``_S = diag(1, -1, 1)``, hinge axes negated): the
same ``q`` gives the mirrored pose, and the left paddle position in the (left-handed)
arm frame (outward, forward, up) equals Eq. 21's.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ojax.arm.kinematics import PADDLE_TWIST
from ojax.design import ArmDesign

#: Radius of the rigid links L_s / L_p between towers (m).
LINK_RADIUS = 0.0025
#: Paddle plate thickness (m).
PLATE_THICKNESS = 0.002

_S = np.diag([1.0, -1.0, 1.0])  # mirror through the x-z plane
#: The right arm's base frame in the torso frame, columns (x_arm, y_arm, z_arm):
#: x right (outward), y forward (the swimming direction), z up (tower 1 upright).
ARM_BASE_R = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])


def arm_base_axes(side: str) -> np.ndarray:
    """(3, 3) columns: the arm base frame's x, y, z axes in the torso frame.

    ``"R"``: :data:`ARM_BASE_R` (a rotation); ``"L"``: its mirror image ``_S ARM_BASE_R``
    (x left, y forward, z up; determinant -1). A paddle at ``p`` in Eq. 21's base frame
    sits at ``origin + arm_base_axes(side) @ p`` in the torso frame.
    """
    if side not in ("L", "R"):
        raise ValueError(f"side must be 'L' or 'R', got {side!r}")
    return ARM_BASE_R.copy() if side == "R" else _S @ ARM_BASE_R


def arm_base_rotation(side: str) -> np.ndarray:
    """(3, 3) rotation of the MJCF body ``arm_base_<side>`` in the torso frame.

    The right arm's is :data:`ARM_BASE_R`; the left one's ``_S ARM_BASE_R _S`` (the mirror
    of the right body's frame; its y axis points backwards), so that
    ``arm_base_rotation("L") @ _S == arm_base_axes("L")``.
    """
    return arm_base_axes(side) if side == "R" else _S @ ARM_BASE_R @ _S


class SlideCoupling(NamedTuple):
    """Quartic fit ``s = sum_k c_k q^k`` of the tower height change (Eq. 18).

    Attributes:
        polycoef: (5,) coefficients c_0..c_4 (m / rad^k) for MuJoCo's joint equality.
        max_error: largest |fit - Eq. 18| over the joint range (m).
    """

    polycoef: np.ndarray
    max_error: float


def _H(theta, a, b, n):
    R = a / (2.0 * math.sin(math.pi / n))
    return np.sqrt(b**2 - 4.0 * R**2 * np.sin(0.5 * theta) ** 2)


def _f(x) -> float:
    return float(np.asarray(x, dtype=np.float64))


def slide_coupling(arm: ArmDesign, joint: int = 0) -> SlideCoupling:
    """Fit ``H(theta_int + q) - H(theta_int)`` (Eq. 18) by a quartic in ``q`` (float64).

    Arguments:
        arm: the arm design (scalar leaves).
        joint: which joint's range ``[q_min[j], q_max[j]]`` to fit over.

    Returns:
        :class:`SlideCoupling`.
    """
    a, b, th0 = _f(arm.a), _f(arm.b), _f(arm.theta_int)
    lo = float(np.asarray(arm.q_min, np.float64)[joint])
    hi = float(np.asarray(arm.q_max, np.float64)[joint])
    q = np.linspace(lo, hi, 201)
    s = _H(th0 + q, a, b, arm.n) - _H(th0, a, b, arm.n)
    V = np.vander(q, 5, increasing=True)
    V[:, 0] = 0.0  # s(0) = 0 exactly: the slide reference is the initial height
    coef = np.linalg.lstsq(V[:, 1:], s, rcond=None)[0]
    coef = np.concatenate([[0.0], coef])
    err = float(np.max(np.abs(V @ coef - s)))
    return SlideCoupling(coef, err)


def slide_exact(q, arm: ArmDesign):
    """Exact slide positions ``H(theta_int + q) - H(theta_int)`` (Eq. 18), NumPy float64 (m)."""
    a, b, th0 = _f(arm.a), _f(arm.b), _f(arm.theta_int)
    q = np.asarray(q, np.float64)
    return _H(th0 + q, a, b, arm.n) - _H(th0, a, b, arm.n)


# ------------------------------------------------------------------ small XML helpers
def _v(x) -> str:
    return " ".join(f"{float(t):.9g}" for t in np.ravel(x))


def _quat(R) -> str:
    """MuJoCo quaternion (w x y z) of a rotation matrix."""
    import mujoco

    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.asarray(R, np.float64).reshape(9))
    return _v(q)


def _Rz(t):
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _Rx(t):
    c, s = math.cos(t), math.sin(t)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


class _Arm:
    """Writes one arm chain; the left arm (``mirror``) conjugates every frame by ``_S``."""

    def __init__(self, side: str, arm: ArmDesign, mass: float, joints: bool, q_fixed):
        self.side, self.arm, self.joints = side, arm, joints
        self.mirror = side == "L"
        self.q_fixed = np.asarray(q_fixed, np.float64)
        self.m_geom = mass / 7.0

    def R(self, R):  # local rotation
        return _S @ R @ _S if self.mirror else R

    def p(self, p):  # local point / polar vector
        p = np.asarray(p, np.float64)
        return _S @ p if self.mirror else p

    def hinge_axis(self):  # axial vector: -S a under reflection
        return -(_S @ np.array([0, 0, 1.0])) if self.mirror else np.array([0, 0, 1.0])

    def body(self, name, pos, R, extra=""):
        return f'<body name="{name}_{self.side}" pos="{_v(self.p(pos))}" quat="{_quat(self.R(R))}"{extra}>'

    def capsule(self, name, p0, p1, radius, rgba="0.9 0.6 0.2 1"):
        return (
            f'<geom name="{name}_{self.side}" type="capsule" fromto="{_v(self.p(p0))} '
            f'{_v(self.p(p1))}" size="{radius:.9g}" mass="{self.m_geom:.9g}" rgba="{rgba}"/>'
        )

    def _range(self, i):
        lo = float(np.asarray(self.arm.q_min, np.float64)[i])
        hi = float(np.asarray(self.arm.q_max, np.float64)[i])
        return lo, hi

    def hinge(self, i):
        """The twist joint q_i (rad, relative to theta_int)."""
        if not self.joints:
            return ""
        lo, hi = self._range(i)
        return (
            f'<joint name="q{i}_{self.side}" type="hinge" axis="{_v(self.hinge_axis())}" '
            f'range="{lo:.9g} {hi:.9g}" armature="1e-6" damping="2e-4"/>'
        )

    def slide(self, i):
        """The height joint s_i = H(theta_int + q_i) - H(theta_int) (m)."""
        if not self.joints:
            return ""
        s = slide_exact(np.array(self._range(i)), self.arm)
        s_lo, s_hi = float(np.min(s)) - 1e-3, float(np.max(s)) + 1e-3
        return (
            f'<joint name="s{i}_{self.side}" type="slide" axis="{_v(self.p([0, 0, 1.0]))}" '
            f'range="{s_lo:.9g} {s_hi:.9g}" armature="1e-3" damping="0.05"/>'
        )

    def fixed_rot(self, i):
        """Rotation of the twist when the arm has no joints (rigid at q_fixed)."""
        return np.eye(3) if self.joints else _Rz(self.q_fixed[i])

    def fixed_shift(self, i):
        return 0.0 if self.joints else float(slide_exact(self.q_fixed[i], self.arm))

    def xml(self) -> str:
        a = _f(self.arm.a)
        th0 = _f(self.arm.theta_int)
        L_s, L_p = _f(self.arm.L_s), _f(self.arm.L_p)
        H = float(_H(th0, a, _f(self.arm.b), self.arm.n))  # initial height of every tower
        rt = 0.5 * a  # tower capsule radius: inscribed radius of the square tower
        side = math.sqrt(_f(self.arm.plate_area))
        out = []
        # tower 0: rows 1, 1' of the DH table -> Rz(theta_0^t) Tz(H_0 + L_s) Rx(90)
        out.append(self.body("tower0", [0, 0, self.fixed_shift(0)], _Rz(th0) @ self.fixed_rot(0)))
        out.append(self.hinge(0) + self.slide(0))
        out.append(self.capsule("t0", [0, 0, 0.5 * rt], [0, 0, H - 0.5 * rt], rt))
        out.append(self.capsule("l0", [0, 0, H], [0, 0, H + L_s], LINK_RADIUS))
        out.append(self.body("base1", [0, 0, H + L_s], _Rx(math.pi / 2)))
        # tower 1: rows 2, 2' -> Rz(-90) Tz(H_1) Tx(a/2) Rz(theta_1^t + 90) Tz(L_s - a/2) Rx(-90)
        out.append(self.body("tower1", [0, 0, self.fixed_shift(1)], _Rz(-math.pi / 2)))
        out.append(self.slide(1))
        out.append(self.capsule("t1", [0.5 * a, 0, 0.5 * rt], [0.5 * a, 0, H - 0.5 * rt], rt))
        out.append(self.body("twist1", [0.5 * a, 0, H], _Rz(th0 + math.pi / 2) @ self.fixed_rot(1)))
        out.append(self.hinge(1))
        out.append(self.capsule("l1", [0, 0, 0], [0, 0, L_s - 0.5 * a], LINK_RADIUS))
        out.append(self.body("base2", [0, 0, L_s - 0.5 * a], _Rx(-math.pi / 2)))
        # tower 2: rows 3, 3' -> Rz(theta_2^t) Tz(H_2 + L_p)
        out.append(self.body("tower2", [0, 0, self.fixed_shift(2)], _Rz(th0) @ self.fixed_rot(2)))
        out.append(self.hinge(2) + self.slide(2))
        out.append(self.capsule("t2", [0, 0, 0.5 * rt], [0, 0, H - 0.5 * rt], rt))
        out.append(self.capsule("l2", [0, 0, H], [0, 0, H + L_p], LINK_RADIUS))
        # Table 2's offsets turn the paddle frame about z_end (ojax.arm_fk's frame)
        out.append(self.body("paddle", [0, 0, H + L_p], _Rz(PADDLE_TWIST)))
        out.append(f'<site name="paddle_{self.side}" pos="0 0 0" size="0.002"/>')
        out.append(
            f'<geom name="plate_{self.side}" type="box" size="{0.5 * PLATE_THICKNESS:.9g} '
            f'{0.5 * side:.9g} {0.5 * side:.9g}" mass="{self.m_geom:.9g}" rgba="0.2 0.5 0.9 0.8"/>'
        )
        out.append("</body></body></body></body></body></body></body>")
        return "".join(out)
