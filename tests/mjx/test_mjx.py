"""MJX robot model: MJCF structure and kinematics, contact checks, crawl and swim rollouts.

References are independent: Eq. 21 (``ojax.arm_fk``) for the MJCF frames, C MuJoCo
(``mj_geomDistance``, ``mj_step``) for MJX's collision and dynamics, NumPy for Eq. 18.
MJX compiles slowly on CPU, so the batch shapes are few and fixed (see conftest's cache).
"""

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import ojax
from ojax.crawl import Actuation
from ojax.mjx import (
    CATEGORIES,
    check_contacts,
    contact_node_mask,
    crawl_rollout,
    crawl_rollout_c,
    plate_drag,
    robot_mjcf,
    slide_coupling,
    slide_exact,
    swim_rollout,
)
from ojax.mjx.mjcf import ARM_GEOMS, ARM_MOVING, BODY_GEOMS, LEG_GEOMS

#: MJX (float64) vs C MuJoCo on the same short crawl rollout: torso position (m).
MJX_VS_C_TOL = 1e-6
#: MJX vs C MuJoCo signed distance (m) of the pairs MJX computes exactly (all but the
#: separated paddle-plate pairs, see _c_distances).
DIST_TOL = 2e-4

ARM = ojax.ArmDesign.create(dtype=np.float64)
CRAWL = ojax.CrawlDesign()
#: Short legs (8 mm): the body stands low, so the planned gait's paddle hits the floor.
#: All contact tests use this one design and <= 64 configurations: one MJX compilation.
LOW = CRAWL.replace(h_f=np.float32(0.008), h_r=np.float32(0.008))


def _model(mode="full", crawl=CRAWL, **kw):
    return mujoco.MjModel.from_xml_string(robot_mjcf(ARM, crawl, mode=mode, **kw))


def _set_arm(m, d, q):
    for s in "LR":
        for i in range(3):
            d.qpos[m.jnt_qposadr[m.joint(f"q{i}_{s}").id]] = q[i]
            d.qpos[m.jnt_qposadr[m.joint(f"s{i}_{s}").id]] = slide_exact(q[i], ARM)


# ------------------------------------------------------------------------------ MJCF
def test_mjcf_structure():
    m = _model("full")
    bodies = {m.body(i).name for i in range(m.nbody)}
    for b in ("torso", "seg_f", "seg_r", "leg_f", "leg_r", "foot_f", "foot_r"):
        assert b in bodies
    for s in "LR":
        for b in ("tower0", "tower1", "twist1", "tower2", "paddle"):
            assert f"{b}_{s}" in bodies
    joints = {m.joint(i).name: m.jnt_type[i] for i in range(m.njnt)}
    J = mujoco.mjtJoint
    assert joints["root"] == J.mjJNT_FREE
    for s in "LR":
        for i in range(3):
            assert joints[f"q{i}_{s}"] == J.mjJNT_HINGE
            assert joints[f"s{i}_{s}"] == J.mjJNT_SLIDE
    for j in ("bend_f", "bend_r", "bend_leg_f", "bend_leg_r", "ankle_f", "ankle_r"):
        assert joints[j] == J.mjJNT_HINGE
    assert m.neq == 6 and all(m.eq_type == mujoco.mjtEq.mjEQ_JOINT)
    # only explicit pairs collide
    assert np.all(m.geom_contype == 0) and np.all(m.geom_conaffinity == 0)
    pairs = {
        frozenset((m.geom(int(a)).name, m.geom(int(b)).name))
        for a, b in zip(m.pair_geom1, m.pair_geom2, strict=True)
    }
    assert len(pairs) == m.npair
    n_expected = 4 + 3  # feet and body on the floor
    n_expected += 2 * len(ARM_MOVING) * (len(BODY_GEOMS) + len(LEG_GEOMS))  # arm-body/leg
    n_expected += 2 * len(ARM_GEOMS) + len(ARM_MOVING) ** 2  # arm-ground, arm-arm
    assert m.npair == n_expected
    assert frozenset(("plate_L", "plate_R")) in pairs
    assert frozenset(("floor", "toe_f")) in pairs and frozenset(("floor", "sole_r")) in pairs
    np.testing.assert_allclose(m.body_subtreemass[0], float(CRAWL.mass), rtol=1e-4)
    # toe and sole have their own friction
    toe = m.pair_friction[[i for i in range(m.npair) if "toe_f" in
                           {m.geom(int(m.pair_geom1[i])).name, m.geom(int(m.pair_geom2[i])).name}]]  # fmt: skip
    sole = m.pair_friction[[i for i in range(m.npair) if "sole_f" in
                            {m.geom(int(m.pair_geom1[i])).name, m.geom(int(m.pair_geom2[i])).name}]]  # fmt: skip
    np.testing.assert_allclose(toe[0, 0], float(CRAWL.mu_toe_f), rtol=1e-6)
    np.testing.assert_allclose(sole[0, 0], float(CRAWL.mu_sole_f), rtol=1e-6)

    crawl, swim = _model("crawl"), _model("swim")
    assert crawl.npair == 7 and crawl.neq == 0 and crawl.nu == 4
    assert swim.npair == 0 and swim.nu == 6 and swim.opt.gravity[2] == 0
    assert swim.jnt_type[0] == J.mjJNT_SLIDE


def test_mjcf_bad_input():
    with pytest.raises(ValueError, match="mode"):
        robot_mjcf(mode="walk")
    with pytest.raises(ValueError, match="timestep"):
        robot_mjcf(timestep=0.0)
    with pytest.raises(ValueError, match="margin"):
        robot_mjcf(margin=-1.0)
    with pytest.raises(ValueError, match="q_arm"):
        robot_mjcf(mode="crawl", q_arm=[0.0, 0.0])
    with pytest.raises(ValueError, match="b"):
        robot_mjcf(ARM.replace(b=np.float64(0.005)))


def test_slide_coupling_fits_eq18():
    c = slide_coupling(ARM)
    q = np.linspace(float(ARM.q_min[0]), float(ARM.q_max[0]), 301)
    R = float(ARM.a) / (2 * np.sin(np.pi / ARM.n))
    H = lambda th: np.sqrt(float(ARM.b) ** 2 - 2 * R**2 * (1 - np.cos(th)))  # noqa: E731
    exact = H(float(ARM.theta_int) + q) - H(float(ARM.theta_int))
    fit = np.polyval(c.polycoef[::-1], q)
    assert c.polycoef[0] == 0.0
    assert np.max(np.abs(fit - exact)) <= c.max_error * 1.05 + 1e-12
    assert c.max_error < 5e-5  # 50 um on a ~7 mm stroke


@settings(max_examples=15, deadline=None)
@given(st.lists(st.floats(0.0, 1.2), min_size=3, max_size=3))
def test_mjcf_paddle_frame_is_eq21(q):
    """The MJCF chain reproduces Eq. 21; the right arm is the exact mirror image."""
    q = np.asarray(q)
    m = _model("full")
    d = mujoco.MjData(m)
    _set_arm(m, d, q)
    mujoco.mj_kinematics(m, d)
    b, p = m.body("arm_base_L").id, m.body("paddle_L").id
    Rb, Rp = d.xmat[b].reshape(3, 3), d.xmat[p].reshape(3, 3)
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = Rb.T @ Rp, Rb.T @ (d.xpos[p] - d.xpos[b])
    np.testing.assert_allclose(T, np.asarray(ojax.arm_fk(q, ARM)), atol=1e-8)
    S = np.diag([1.0, -1.0, 1.0])
    pr = m.body("paddle_R").id
    np.testing.assert_allclose(d.xpos[pr], S @ d.xpos[p], atol=1e-12)
    np.testing.assert_allclose(d.xmat[pr].reshape(3, 3), S @ Rp @ S, atol=1e-12)


# --------------------------------------------------------------------------- contacts
def _c_distances(q, margin, exact_only=False):
    """Per-category min signed distance from C MuJoCo's mj_geomDistance (reference).

    ``exact_only`` leaves out the plate pairs that are separated: MJX's box paths report
    those gaps only approximately (plane-box) or as ``margin`` (GJK); penetrations and
    every other pair are exact.
    """
    from ojax.mjx.contact import _category_of

    m = _model("full", crawl=LOW, margin=margin)
    d = mujoco.MjData(m)
    _set_arm(m, d, q)
    mujoco.mj_kinematics(m, d)
    out = np.full(len(CATEGORIES), margin)
    for g1, g2 in zip(m.pair_geom1, m.pair_geom2, strict=True):
        c = _category_of(m, int(g1), int(g2))
        if c >= 0:
            dist = mujoco.mj_geomDistance(m, d, int(g1), int(g2), margin, None)
            names = m.geom(int(g1)).name + m.geom(int(g2)).name
            if exact_only and "plate" in names and dist > 0:
                continue
            out[c] = min(out[c], dist)
    return out


def _assert_matches_c(D, q, margin):
    every, exact = _c_distances(q, margin), _c_distances(q, margin, exact_only=True)
    np.testing.assert_array_equal(D < 0, every < 0)  # the collision flags agree
    by_exact = every == exact
    np.testing.assert_allclose(D[by_exact], every[by_exact], atol=DIST_TOL)
    assert np.all(D[~by_exact] >= 0) and np.all(D[~by_exact] <= exact[~by_exact] + DIST_TOL)


def _lowest_paddle_node():
    """Grid node whose plate reaches lowest, from Eq. 21 alone (NumPy reference)."""
    ws = ojax.workspace(ARM, 6)
    T = np.asarray(ojax.arm_fk(np.asarray(ws.q), ARM))
    half = 0.5 * np.sqrt(float(ARM.plate_area))
    # left base frame: x_arm is world up; plate corners at +-half along y_end and z_end
    low = T[:, 0, 3] - half * (np.abs(T[:, 0, 1]) + np.abs(T[:, 0, 2]))
    z_base = m_z0(LOW)
    i = int(np.argmin(low))
    return np.asarray(ws.q)[i], z_base + low[i]


def m_z0(crawl=CRAWL):
    return float(_model("full", crawl=crawl).qpos0[2])


def test_contact_check_flags_collision_and_passes_free():
    margin = 0.02
    q_hit, z_low = _lowest_paddle_node()
    assert z_low < -0.005  # the plate pierces the floor by Eq. 21 alone
    rng = np.random.default_rng(1)
    qs = np.concatenate([np.zeros((1, 3)), q_hit[None], rng.uniform(0, 1.2, (6, 3))])
    r = check_contacts(qs, ARM, LOW, margin=margin)
    D = np.asarray(r.distance)
    assert D.shape == (8, 4)
    # q = 0: the arms stand clear of everything
    assert not bool(r.any[0]) and np.all(D[0] > 0.005)
    # the deliberately colliding configuration: arm-ground flagged, penetration deep enough
    assert bool(r.colliding[1, CATEGORIES.index("arm_ground")])
    assert D[1, CATEGORIES.index("arm_ground")] <= z_low + 1e-3
    # every distance agrees with C MuJoCo's mj_geomDistance
    for k in range(qs.shape[0]):
        _assert_matches_c(D[k], qs[k], margin)


def test_contact_node_mask_matches_reference():
    mask = contact_node_mask(ARM, 4, LOW)
    ws = ojax.workspace(ARM, 4)
    ref = np.array([np.any(_c_distances(q, 0.02) < 0) for q in np.asarray(ws.q)])
    np.testing.assert_array_equal(mask, ref)
    assert mask.any() and not mask.all()
    with pytest.raises(ValueError, match="categories"):
        contact_node_mask(ARM, 4, LOW, categories=("arm_sky",))
    with pytest.raises(ValueError, match="q must have shape"):
        check_contacts(np.zeros((2, 2)))


def test_plan_gait_avoid_contacts():
    """The plain A* gait of the low robot hits the floor; avoid_contacts plans around it."""
    plain = ojax.plan_gait(ARM, n=4)
    q = np.asarray(plain.cycle.q)[: int(plain.cycle.length)]
    assert bool(check_contacts(q, ARM, LOW).any.any())
    plan = ojax.plan_gait(ARM, n=4, avoid_contacts=True, body=LOW)
    assert bool(plan.found)
    q = np.asarray(plan.cycle.q)[: int(plan.cycle.length)]
    assert not bool(check_contacts(q, ARM, LOW).any.any())
    # independent: every waypoint is clear by C MuJoCo's distances
    assert all(np.all(_c_distances(qk, 0.02) >= 0) for qk in q)
    assert float(plan.net_strength) <= float(plain.net_strength) + 1e-12


# ---------------------------------------------------------------------------- crawling
CRAWL_KW = dict(
    actuation=Actuation(theta0=0.1, theta1=0.5, period=0.5), n_cycles=1, settle=0.2, timestep=0.002
)


@pytest.fixture(scope="module")
def crawl_pair():
    """One compiled rollout: sole > toe friction, and the reverse setting."""
    return crawl_rollout([0.1, 0.5], [0.5, 0.1], CRAWL, ARM, **CRAWL_KW)


def test_crawl_forward_only_when_sole_grips(crawl_pair):
    r = crawl_pair
    assert bool(np.all(r.ok))
    stride = np.asarray(r.stride)
    assert stride[0] > 2e-3  # forward, millimetres per cycle
    assert stride[1] < 0.0  # reverse frictions: no forward motion
    z0 = m_z0()
    assert np.all(np.asarray(r.z_min) > 0.8 * z0)  # stayed on its feet


def test_mjx_matches_c_mujoco(crawl_pair):
    ref = crawl_rollout_c(0.1, 0.5, CRAWL, ARM, **CRAWL_KW)
    x = np.asarray(crawl_pair.x[0])
    assert ref.shape[0] == x.shape[0]
    np.testing.assert_allclose(x, ref[:, 0], atol=MJX_VS_C_TOL)


def test_crawl_bad_input():
    with pytest.raises(ValueError, match="mu_toe"):
        crawl_rollout([0.0], [0.5])
    with pytest.raises(ValueError, match="theta0"):
        crawl_rollout([0.1], [0.5], actuation=Actuation(theta0=0.6, theta1=0.5))
    with pytest.raises(ValueError, match="theta1"):  # beyond the MJX body's bend
        crawl_rollout([0.1], [0.5], actuation=Actuation(theta1=1.3))


# ---------------------------------------------------------------------------- swimming
@settings(max_examples=20, deadline=None)
@given(
    st.lists(st.floats(-1, 1), min_size=3, max_size=3),
    st.lists(st.floats(-1, 1), min_size=3, max_size=3),
    st.floats(1e-4, 1e-2),
)
def test_plate_drag_is_thrust_formula(v, n, area):
    v, n = np.asarray(v), np.asarray(n)
    if np.linalg.norm(n) < 1e-3:
        return
    n = n / np.linalg.norm(n)
    fl = ojax.Fluid.create(dtype=np.float64)
    coef = 0.5 * float(fl.C_d) * float(fl.rho) * area
    F = np.asarray(plate_drag(v, n, coef))
    vn = float(v @ n)
    expect = float(ojax.thrust(area, abs(vn), fl))  # 1/2 C_d rho A V^2 with V = v . n
    np.testing.assert_allclose(np.linalg.norm(F), expect, rtol=1e-9, atol=1e-15)
    assert float(F @ v) <= 1e-15  # drag never pushes along the motion
    np.testing.assert_allclose(np.cross(F, n), 0.0, atol=1e-12)  # along the normal


def test_swim_reversed_stroke_reverses_speed():
    t = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    loop = np.stack([0.6 + 0.5 * np.cos(t), 0.6 + 0.5 * np.sin(t), 0.6 + 0.5 * np.sin(t)], 1)
    still = np.full((24, 3), 0.6)
    r = swim_rollout(
        [loop, loop[::-1], still], ARM, CRAWL, period=0.5, n_cycles=2, n_ctrl=25,
        timestep=0.002,
    )  # fmt: skip
    v = np.asarray(r.speed)
    assert bool(np.all(r.ok))
    assert abs(v[0]) > 1e-3 and np.sign(v[0]) == -np.sign(v[1])
    assert abs(v[2]) < 1e-6  # no stroke, no thrust
    assert np.all(np.asarray(r.q_err)[:2] < 0.2)  # the arms follow the gait
