"""MJCF of the whole robot, generated from an ArmDesign and a CrawlDesign.

World frame: x forward (crawling and swimming direction), y to the left, z up.

* Body: the octagon-origami body of arc length ``L`` as ``N_SEG = 3`` capsules (a torso in
  the middle and one end segment at each side). A bend of circumference angle ``theta``
  (Eq. 13: chord ``a = L sin(theta) / theta``) is a polyline inscribed in the arc: the two
  body hinges get ``2 theta / N_SEG`` each and the two leg hinges at the ends
  ``theta / N_SEG`` each, so the end tangents turn by ``theta`` each (``2 theta`` in all),
  as the arc's do. Positive ``theta`` arches the body upwards.
* Legs (Fig. 4A, Eqs. 8-11, 14, 16): rigid, perpendicular to the body end (the leg hinge
  is a servo of the bend, no ankle). Each leg is the equivalent leg of Eqs. 8-9, a capsule
  from the body end to the point ``h + H + r`` along the leg and ``b - r`` towards the
  body centre, and ends in the foot: a toe arc of radius ``r`` centred there (a capsule
  across the foot, along y, half-width ``FOOT_HALF_WIDTH``), so the robot stands on two
  lines. Rolling without slip on that arc moves the body end by exactly Eqs. 8-9 plus
  Eq. 16's ``r alpha'`` (mirror reading); the body ends stand ``r`` higher than
  ``l cos alpha'``. The toe and the sole (Fig. 5) are the arc's two frictional
  surfaces: the floor pair of a foot carries ``mu_sole_*`` here, and the crawl rollouts
  switch it per half cycle (:mod:`ojax.mjx.crawl_rollout`). Floor pairs use
  ``FLOOR_SOLREF``. See MODEL.md ("MuJoCo MJX").
* Arms: two arms of three Kresling towers (:mod:`ojax.mjx.arm_mjcf`): hinge plus slide
  per tower, coupled by a quartic fit of Eq. 18 (:func:`slide_coupling`), in the frames of
  Eq. 21, so the paddle frame equals :func:`ojax.arm_fk`. Each arm's base frame (the first
  joint, :func:`arm_base_origin`) has z up (tower 1 upright, "lifting"), y forward and x
  laterally outward, so Eq. 21's x is the paddle's sideways spread: tower 1 (radius
  ``a / 2``) stands against the torso's side, its axis ``BODY_RADIUS + a / 2`` from the
  midplane, its foot ``ARM_JOINT_HEIGHT`` above the torso's underside. The right arm's
  frame is right-handed; the left arm is its exact mirror image through the x-z plane
  (same ``q`` gives the mirrored pose).
* Paddles: a square plate (box) of area ``plate_area`` at the end frame, normal ``x_end``.

Collision pairs are listed explicitly with ``<pair>`` (``contype = conaffinity = 0`` on
every geom), so only the pairs below exist:

* mode ``"full"`` (contact checks, viewer): arm-body, arm-arm, arm-leg, arm-ground,
  feet-ground, body-ground.
* mode ``"crawl"``: feet-ground and body-ground (arms are rigid at ``q_arm``).
* mode ``"swim"``: none (no floor, no gravity); the root is a slide along x.
"""

from __future__ import annotations

import numpy as np

from ojax.design import ArmDesign, CrawlDesign
from ojax.mjx.arm_mjcf import (  # noqa: F401 (LINK_RADIUS, PLATE_THICKNESS: re-exported)
    LINK_RADIUS,
    PLATE_THICKNESS,
    SlideCoupling,
    _Arm,
    _f,
    _quat,
    _v,
    arm_base_rotation,
    slide_coupling,
    slide_exact,
)

#: Number of capsules of the body (odd: the middle one is the torso carrying the arms).
N_SEG = 3
#: Body capsule radius (m); the paper gives none (MODEL.md).
BODY_RADIUS = 0.010
#: Height of each arm's first joint (the arm base frame) above the body's baseline, the
#: underside of the torso (m); paper: "maintaining a 10 mm distance from the baseline".
ARM_JOINT_HEIGHT = 0.010
#: Half-width (along y) of the toe arc (capsule) of a foot (m); the paper gives none.
FOOT_HALF_WIDTH = 0.012
#: solref (time constant s, damping ratio) of the floor pairs: a stiff, overdamped contact
#: (MuJoCo's default 0.02 s, 1 lets the robot rock on its two foot lines; MODEL.md).
FLOOR_SOLREF = (0.005, 3.0)
#: Leg capsule radius (m).
LEG_RADIUS = 0.003
#: Mass fractions of the robot mass (MODEL.md): torso, each end segment, each leg,
#: each foot (toe and sole half each), each arm (spread over its towers, links and plate).
MASS_FRACTIONS = dict(torso=0.35, segment=0.10, leg=0.05, foot=0.025, arm=0.15)
#: The three modes of :func:`robot_mjcf`.
MODES = ("full", "crawl", "swim")
#: Arm geoms that can touch something outside their own arm (tower 0 is fixed to the torso).
ARM_MOVING = ("t1", "l1", "t2", "l2", "plate")
ARM_GEOMS = ("t0", "l0", "t1", "l1", "t2", "l2", "plate")
BODY_GEOMS = ("torso", "seg_f", "seg_r")
LEG_GEOMS = ("leg_f", "leg_r", "foot_f", "foot_r")
#: The foot geoms (toe arcs) that touch the floor, front then rear.
FOOT_GEOMS = ("foot_f", "foot_r")
#: Contact categories reported by the contact check.
CATEGORIES = ("arm_body", "arm_arm", "arm_leg", "arm_ground")


def arm_base_origin(arm: ArmDesign, side: str) -> np.ndarray:
    """(3,) the first joint of arm ``side`` ("L" or "R") in the torso frame (m).

    Tower 1 stands upright against the torso's side: its axis ``BODY_RADIUS + a / 2`` to
    the left (``"L"``) or right of the midplane, its foot ``ARM_JOINT_HEIGHT`` above the
    torso's underside (the torso frame sits on the body's axis).
    """
    if side not in ("L", "R"):
        raise ValueError(f"side must be 'L' or 'R', got {side!r}")
    y = BODY_RADIUS + 0.5 * _f(arm.a)
    return np.array([0.0, y if side == "L" else -y, ARM_JOINT_HEIGHT - BODY_RADIUS])


def body_offsets(crawl: CrawlDesign) -> dict:
    """Geometry of the body chain (m): segment length ``seg`` and the torso height ``z0``.

    ``z0 = h_f + H_f + 2 r_f``: the front toe arc's centre lies ``h + H + r`` below the
    straight body, its bottom ``r`` lower.
    """
    L = _f(crawl.L)
    seg = L / N_SEG
    z0 = _f(crawl.h_f) + _f(crawl.H_f) + 2.0 * _f(crawl.r_f)
    return dict(seg=seg, z0=z0)


def toe_centre(crawl: CrawlDesign, side: str) -> tuple[float, float]:
    """Centre of a foot's toe arc in the leg frame (m): ``(x, z)`` from the body end.

    ``x = -+(b - r)`` (towards the body centre: backwards for the front leg ``"f"``,
    forwards for the rear leg ``"r"``), ``z = -(h + H + r)``: the end of the equivalent
    leg of Eqs. 8-11 on a straight body.
    """
    h, H, b, r = (_f(getattr(crawl, f"{k}_{side}")) for k in ("h", "H", "b", "r"))
    sgn = 1.0 if side == "f" else -1.0
    return -sgn * (b - r), -(h + H + r)


def _leg(side: str, crawl: CrawlDesign, mass: float, mode: str) -> str:
    """Rigid leg and toe arc of side 'f' or 'r' in the frame of the end-segment tip."""
    r = _f(getattr(crawl, f"r_{side}"))
    mu_sole = _f(getattr(crawl, f"mu_sole_{side}"))
    sgn = 1.0 if side == "f" else -1.0  # rear chain bends about -y
    w = FOOT_HALF_WIDTH
    x_c, z_c = toe_centre(crawl, side)
    hinge = (
        f'<joint name="bend_leg_{side}" type="hinge" axis="0 {sgn:g} 0" armature="1e-5" '
        f'damping="1e-3"/>'
        if mode != "swim"
        else ""
    )
    # friction: the floor pair below carries it (the rollouts switch toe / sole per half)
    return (
        f'<body name="leg_{side}" pos="0 0 0">{hinge}'
        f'<geom name="leg_{side}" type="capsule" fromto="0 0 0 {x_c:.9g} 0 {z_c:.9g}" '
        f'size="{LEG_RADIUS:.9g}" mass="{mass * MASS_FRACTIONS["leg"]:.9g}" rgba="0.4 0.4 0.4 1"/>'
        f'<body name="foot_{side}" pos="{x_c:.9g} 0 {z_c:.9g}">'
        f'<geom name="foot_{side}" type="capsule" fromto="0 {-w:.9g} 0 0 {w:.9g} 0" '
        f'size="{r:.9g}" friction="{mu_sole:.9g} 0.005 0.0001" '
        f'mass="{mass * MASS_FRACTIONS["foot"]:.9g}" rgba="0.9 0.2 0.2 1"/>'
        f"</body></body>"
    )


def robot_mjcf(
    arm: ArmDesign | None = None,
    crawl: CrawlDesign | None = None,
    *,
    mode: str = "full",
    q_arm=(0.0, 0.0, 0.0),
    timestep: float = 0.001,
    margin: float = 0.0,
    iterations: int = 8,
    ls_iterations: int = 8,
    integrator: str | None = None,
) -> str:
    """The MJCF (XML string) of the robot for ``arm`` and ``crawl``.

    Arguments:
        arm: :class:`~ojax.ArmDesign` (scalar leaves); default ``ArmDesign()``.
        crawl: :class:`~ojax.CrawlDesign` (scalar leaves); default ``CrawlDesign()``.
        mode: ``"full"`` (all joints and contact pairs; for contact checks and the
            viewer), ``"crawl"`` (rigid arms at ``q_arm``, feet and body on the floor) or
            ``"swim"`` (no floor, no gravity, root slides along x, rigid body).
        q_arm: (3,) arm angles (rad) of the rigid arms in mode ``"crawl"``; in the other
            modes the initial pose is ``q = 0``.
        timestep: integration step (s).
        margin: contact margin of every pair (m); > 0 lets the contact check report
            signed distances of nearby, separated pairs (contacts are active below it).
        iterations, ls_iterations: constraint-solver iteration caps (bounded loops).
        integrator: MuJoCo integrator; default ``"implicitfast"`` (stiff position servos
            of the body and contacts) except mode ``"swim"``: ``"Euler"``, which MJX
            compiles about twice as fast and which is stable there.

    Returns:
        XML string; load with ``mujoco.MjModel.from_xml_string``.

    Example:
        >>> import mujoco, ojax
        >>> m = mujoco.MjModel.from_xml_string(ojax.robot_mjcf())
        >>> m.nu > 0
        True
    """
    arm = ArmDesign() if arm is None else arm
    crawl = CrawlDesign() if crawl is None else crawl
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    if not timestep > 0:
        raise ValueError(f"timestep must be > 0 (valid range (0, inf)) s, got {timestep}")
    if integrator is None:
        integrator = "Euler" if mode == "swim" else "implicitfast"
    if integrator not in ("Euler", "implicitfast", "RK4"):
        raise ValueError(f"integrator must be Euler, implicitfast or RK4, got {integrator!r}")
    if margin < 0:
        raise ValueError(f"margin must be >= 0 (valid range [0, inf)) m, got {margin}")
    arm.validate()
    crawl.validate()
    q_arm = np.asarray(q_arm, np.float64)
    if q_arm.shape != (3,):
        raise ValueError(f"q_arm must have shape (3,), got {q_arm.shape}")
    mass = _f(crawl.mass)
    off = body_offsets(crawl)
    seg, z0 = off["seg"], off["z0"]
    arm_joints = mode != "crawl"
    body_joints = mode != "swim"
    mf = MASS_FRACTIONS

    arms = []  # base frames: z up, y forward, x outward (the left one mirrored)
    for side in ("L", "R"):
        w = _Arm(side, arm, mass * mf["arm"], arm_joints, q_arm)
        pos, quat = _v(arm_base_origin(arm, side)), _quat(arm_base_rotation(side))
        arms.append(f'<body name="arm_base_{side}" pos="{pos}" quat="{quat}">{w.xml()}</body>')

    def seg_chain(side):
        sgn = 1.0 if side == "f" else -1.0
        hinge = (
            f'<joint name="bend_{side}" type="hinge" axis="0 {sgn:g} 0" armature="1e-5" '
            f'damping="1e-3"/>'
            if body_joints
            else ""
        )
        x0 = sgn * 0.5 * seg
        return (
            f'<body name="seg_{side}" pos="{x0:.9g} 0 0">{hinge}'
            f'<geom name="seg_{side}" type="capsule" fromto="0 0 0 {sgn * seg:.9g} 0 0" '
            f'size="{BODY_RADIUS:.9g}" mass="{mass * mf["segment"]:.9g}" rgba="0.8 0.8 0.7 1"/>'
            f'<body name="tip_{side}" pos="{sgn * seg:.9g} 0 0">'
            f"{_leg(side, crawl, mass, mode)}</body></body>"
        )

    if mode == "swim":
        root = '<joint name="root" type="slide" axis="1 0 0" damping="0"/>'
        gravity = "0 0 0"
    else:
        root = '<freejoint name="root"/>'
        gravity = "0 0 -9.81"
    floor = (
        '<geom name="floor" type="plane" size="0 0 0.05" rgba="0.3 0.35 0.4 1"/>'
        if mode != "swim"
        else ""
    )
    torso = (
        f'<body name="torso" pos="0 0 {z0 + 1e-4:.9g}">{root}'
        f'<site name="torso" pos="0 0 0" size="0.002"/>'
        f'<geom name="torso" type="capsule" fromto="{-0.5 * seg:.9g} 0 0 {0.5 * seg:.9g} 0 0" '
        f'size="{BODY_RADIUS:.9g}" mass="{mass * mf["torso"]:.9g}" rgba="0.8 0.8 0.7 1"/>'
        f"{seg_chain('f')}{seg_chain('r')}{''.join(arms)}</body>"
    )

    pairs = []

    def pair(g1, g2, friction=None):
        fr = f' friction="{friction:.9g} {friction:.9g} 0.005 0.0001 0.0001"' if friction else ""
        if g1 == "floor":
            fr += f' solref="{FLOOR_SOLREF[0]:.9g} {FLOOR_SOLREF[1]:.9g}"'
        pairs.append(f'<pair geom1="{g1}" geom2="{g2}" margin="{margin:.9g}" condim="3"{fr}/>')

    if mode != "swim":
        for s, g in zip(("f", "r"), FOOT_GEOMS, strict=True):
            pair("floor", g, _f(getattr(crawl, f"mu_sole_{s}")))
        for g in BODY_GEOMS:
            pair("floor", g, 0.5)
    if mode == "full":
        for s in ("L", "R"):
            for ga in ARM_MOVING:
                for gb in BODY_GEOMS:
                    pair(f"{ga}_{s}", gb)
                for gb in LEG_GEOMS:
                    pair(f"{ga}_{s}", gb)
            for ga in ARM_GEOMS:
                pair("floor", f"{ga}_{s}")
        for ga in ARM_MOVING:
            for gb in ARM_MOVING:
                pair(f"{ga}_L", f"{gb}_R")

    equality, actuators = [], []
    if arm_joints:
        for s in ("L", "R"):
            for i in range(3):
                c = slide_coupling(arm, i).polycoef
                equality.append(
                    f'<joint name="couple{i}_{s}" joint1="s{i}_{s}" joint2="q{i}_{s}" '
                    f'polycoef="{_v(c)}" solref="0.002 1"/>'
                )
                actuators.append(
                    f'<position name="act_q{i}_{s}" joint="q{i}_{s}" kp="0.05" kv="0.001" '
                    f'ctrlrange="{float(np.asarray(arm.q_min)[i]):.9g} '
                    f'{float(np.asarray(arm.q_max)[i]):.9g}" ctrllimited="true"/>'
                )
    if body_joints:
        for s in ("f", "r"):
            actuators.append(f'<position name="act_bend_{s}" joint="bend_{s}" kp="2" kv="0.02"/>')
            actuators.append(
                f'<position name="act_bend_leg_{s}" joint="bend_leg_{s}" kp="2" kv="0.02"/>'
            )

    return (
        '<mujoco model="ojax_origami_robot">'
        f'<compiler angle="radian" autolimits="true"/>'
        f'<option timestep="{timestep:.9g}" gravity="{gravity}" iterations="{iterations:d}" '
        f'ls_iterations="{ls_iterations:d}" integrator="{integrator}"/>'
        '<default><geom contype="0" conaffinity="0" condim="3"/></default>'
        '<visual><global offwidth="640" offheight="480"/></visual>'
        f"<worldbody>"
        '<light pos="0 0 1" dir="0 0 -1"/>'
        f"{floor}{torso}</worldbody>"
        f"<contact>{''.join(pairs)}</contact>"
        f"<equality>{''.join(equality)}</equality>"
        f"<actuator>{''.join(actuators)}</actuator>"
        "</mujoco>"
    )
