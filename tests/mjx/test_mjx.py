"""MJX robot model: MJCF structure and kinematics, contact checks, crawl and swim rollouts.

References are independent: Eq. 21 (``ojax.arm_fk``) for the MJCF frames, C MuJoCo
(``mj_geomDistance``, ``mj_step``) for MJX's collision and dynamics, NumPy for Eq. 18.
MJX compiles slowly on CPU, so the batch shapes are few and fixed (see conftest's cache).
"""

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import ojax
from ojax.crawl import DEFAULT_ACTUATION, Actuation, crawl_cycle
from ojax.mjx import (
    CATEGORIES,
    check_contacts,
    contact_node_mask,
    crawl_rollout,
    crawl_rollout_c,
    no_slip_stride,
    plate_drag,
    robot_mjcf,
    slide_coupling,
    slide_exact,
    swim_rollout,
)
from ojax.mjx.crawl_rollout import no_slip_offsets
from ojax.mjx.mjcf import (
    ARM_GEOMS,
    ARM_MOVING,
    BODY_GEOMS,
    BODY_RADIUS,
    FOOT_GEOMS,
    LEG_GEOMS,
    LINK_RADIUS,
    N_SEG,
    PLATE_THICKNESS,
)

#: MJX (float64) vs C MuJoCo on the same short crawl rollout: torso position (m).
MJX_VS_C_TOL = 1e-6
#: MJX vs C MuJoCo signed distance (m) of the pairs MJX computes exactly (all but the
#: paddle-plate pairs that MJX computes by another method, see _c_distances).
DIST_TOL = 2e-4

ARM = ojax.ArmDesign.create(dtype=np.float64)
CRAWL = ojax.CrawlDesign()
#: Short legs (8 mm): the body stands low, so tower 1's capsule (it slides down as the tower
#: shortens) comes within the 20 mm margin of the floor and arm-ground gaps are numbers,
#: not the margin (the upright arms never reach the floor). All contact tests use this one
#: design and <= 64 configurations: one MJX compilation.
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
    for j in ("bend_f", "bend_r", "bend_leg_f", "bend_leg_r"):
        assert joints[j] == J.mjJNT_HINGE
    assert not any("ankle" in j for j in joints)  # rigid legs (the paper's robot)
    assert m.neq == 6 and all(m.eq_type == mujoco.mjtEq.mjEQ_JOINT)
    # only explicit pairs collide
    assert np.all(m.geom_contype == 0) and np.all(m.geom_conaffinity == 0)
    pairs = {
        frozenset((m.geom(int(a)).name, m.geom(int(b)).name))
        for a, b in zip(m.pair_geom1, m.pair_geom2, strict=True)
    }
    assert len(pairs) == m.npair
    n_expected = 2 + 3  # feet and body on the floor
    n_expected += 2 * len(ARM_MOVING) * (len(BODY_GEOMS) + len(LEG_GEOMS))  # arm-body/leg
    n_expected += 2 * len(ARM_GEOMS) + len(ARM_MOVING) ** 2  # arm-ground, arm-arm
    assert m.npair == n_expected
    assert frozenset(("plate_L", "plate_R")) in pairs
    assert all(frozenset(("floor", g)) in pairs for g in FOOT_GEOMS)
    np.testing.assert_allclose(m.body_subtreemass[0], float(CRAWL.mass), rtol=1e-4)
    # the feet's floor pairs carry the sole friction (the rollouts switch it per half)
    for g in FOOT_GEOMS:
        i = [k for k in range(m.npair) if g in
             {m.geom(int(m.pair_geom1[k])).name, m.geom(int(m.pair_geom2[k])).name}]  # fmt: skip
        np.testing.assert_allclose(m.pair_friction[i[0], 0], float(CRAWL.mu_sole_f), rtol=1e-6)

    crawl, swim = _model("crawl"), _model("swim")
    assert crawl.npair == 5 and crawl.neq == 0 and crawl.nu == 4 and crawl.nv == 10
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
    """The MJCF chain reproduces Eq. 21 (right arm, whose base frame is right-handed);
    the left arm is the exact mirror image through the body's midplane."""
    q = np.asarray(q)
    m = _model("full")
    d = mujoco.MjData(m)
    _set_arm(m, d, q)
    mujoco.mj_kinematics(m, d)
    b, p = m.body("arm_base_R").id, m.body("paddle_R").id
    Rb, Rp = d.xmat[b].reshape(3, 3), d.xmat[p].reshape(3, 3)
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = Rb.T @ Rp, Rb.T @ (d.xpos[p] - d.xpos[b])
    np.testing.assert_allclose(T, np.asarray(ojax.arm_fk(q, ARM)), atol=1e-8)
    S = np.diag([1.0, -1.0, 1.0])  # the torso stands at y = 0, unrotated
    pl = m.body("paddle_L").id
    np.testing.assert_allclose(d.xpos[pl], S @ d.xpos[p], atol=1e-12)
    np.testing.assert_allclose(d.xmat[pl].reshape(3, 3), S @ Rp @ S, atol=1e-12)


# --------------------------------------------------------------------------- contacts
def _c_distances(q, margin, exact_only=False):
    """Per-category min signed distance from C MuJoCo's mj_geomDistance (reference).

    ``exact_only`` leaves out the plate pairs that MJX computes by another method: a
    separated plate's gap, approximate in MJX's plane-box path and read as ``margin`` by
    its GJK path, and a plate's penetration by another arm geom, where MJX's EPA returns
    the minimum translation and C MuJoCo's box colliders their own contact depth (e.g.
    -8.7 against -1.0 mm for a link through a plate). Plate-floor penetrations, the
    collision flags and every other pair are exact. With ``exact_only`` it returns the
    distances and, per category, whether a left-out pair lies within the margin.
    """
    from ojax.mjx.contact import _category_of

    m = _model("full", crawl=LOW, margin=margin)
    d = mujoco.MjData(m)
    _set_arm(m, d, q)
    mujoco.mj_kinematics(m, d)
    out = np.full(len(CATEGORIES), margin)
    left_out = np.zeros(len(CATEGORIES), bool)
    for g1, g2 in zip(m.pair_geom1, m.pair_geom2, strict=True):
        c = _category_of(m, int(g1), int(g2))
        if c >= 0:
            dist = mujoco.mj_geomDistance(m, d, int(g1), int(g2), margin, None)
            names = m.geom(int(g1)).name + m.geom(int(g2)).name
            if exact_only and "plate" in names and (dist > 0 or "floor" not in names):
                left_out[c] |= dist < margin
                continue
            out[c] = min(out[c], dist)
    return (out, left_out) if exact_only else out


def _assert_matches_c(D, q, margin):
    every = _c_distances(q, margin)
    exact, left_out = _c_distances(q, margin, exact_only=True)
    np.testing.assert_array_equal(D < 0, every < 0)  # the collision flags agree
    np.testing.assert_allclose(D[~left_out], every[~left_out], atol=DIST_TOL)
    # where a plate pair is near or in contact: MJX's minimum includes the exact pairs,
    # and is >= 0 wherever C MuJoCo finds the category separated
    assert np.all(D[left_out] <= exact[left_out] + DIST_TOL)
    assert np.all(D[left_out & (every >= 0)] >= 0)


def _crossing_link_node():
    """Grid node whose paddle link crosses the body's midplane, from Eq. 21 alone (NumPy).

    x of the arm base frame points laterally outward, the midplane lies at
    x = -(BODY_RADIUS + a/2). The link (radius LINK_RADIUS) runs from p - L_p z_end to the
    paddle origin p; where it crosses the midplane the two arms' links (mirror images)
    share a point, so their capsules overlap by at least 2 LINK_RADIUS.
    """
    ws = ojax.workspace(ARM, 6)
    T = np.asarray(ojax.arm_fk(np.asarray(ws.q), ARM))
    tip = BODY_RADIUS + 0.5 * float(ARM.a) + T[:, 0, 3]  # distance from the midplane
    root = tip - float(ARM.L_p) * T[:, 0, 2]
    i = int(np.argmax(np.minimum(-tip, root)))  # the clearest crossing
    assert tip[i] < -1e-3 and root[i] > 1e-3
    return np.asarray(ws.q)[i]


def m_z0(crawl=CRAWL):
    return float(_model("full", crawl=crawl).qpos0[2])


def test_contact_check_flags_collision_and_passes_free():
    margin = 0.02
    q_hit = _crossing_link_node()
    rng = np.random.default_rng(1)
    qs = np.concatenate([np.zeros((1, 3)), q_hit[None], rng.uniform(0, 1.2, (6, 3))])
    r = check_contacts(qs, ARM, LOW, margin=margin)
    D = np.asarray(r.distance)
    assert D.shape == (8, 4)
    # q = 0: the arms stand clear of everything (the paddles 0.6 mm apart, below)
    assert not bool(r.any[0]) and np.all(D[0] > 0)
    # the deliberately colliding configuration: arm-arm flagged, penetration deep enough
    assert bool(r.colliding[1, CATEGORIES.index("arm_arm")])
    assert D[1, CATEGORIES.index("arm_arm")] <= -2 * LINK_RADIUS + DIST_TOL
    assert not np.any(np.asarray(r.colliding)[:, CATEGORIES.index("arm_ground")])
    # every distance agrees with C MuJoCo's mj_geomDistance
    for k in range(qs.shape[0]):
        _assert_matches_c(D[k], qs[k], margin)


def test_arms_clear_the_body_at_rest():
    """At q = 0 no arm geom touches the body, the legs, the floor or the other arm.

    C MuJoCo's mj_geomDistance over every arm geom, tower 1 included, against NumPy:
    tower 1 (radius a/2) stands against the torso's side, its axis w = BODY_RADIUS + a/2
    from the midplane and its capsule's axis starting a/4 above the first joint (at the
    torso's axis height), so it clears the torso by hypot(w, a/4) - w; the upright
    paddles face each other across the midplane, 2 delta apart, delta being the plate's
    smallest distance from the midplane by Eq. 21 (mirror-image convex bodies).
    """
    m = _model("full")
    d = mujoco.MjData(m)
    _set_arm(m, d, np.zeros(3))
    mujoco.mj_kinematics(m, d)

    def dist(g1, g2):
        return mujoco.mj_geomDistance(m, d, m.geom(g1).id, m.geom(g2).id, 0.05, None)

    for s in "LR":
        for ga in ARM_GEOMS:
            for gb in (*BODY_GEOMS, *LEG_GEOMS, "floor"):
                assert dist(f"{ga}_{s}", gb) > 0, (ga, s, gb)
    for ga in ARM_GEOMS:
        for gb in ARM_GEOMS:
            assert dist(f"{ga}_L", f"{gb}_R") > 0, (ga, gb)
    a = float(ARM.a)
    w = BODY_RADIUS + 0.5 * a
    for s in "LR":
        assert dist(f"t0_{s}", "torso") == pytest.approx(np.hypot(w, 0.25 * a) - w, abs=1e-9)
    T = np.asarray(ojax.arm_fk(np.zeros(3), ARM))
    side = np.sqrt(float(ARM.plate_area))
    half = np.array([0.5 * PLATE_THICKNESS, 0.5 * side, 0.5 * side])  # along x, y, z_end
    delta = w + T[0, 3] - np.abs(T[0, :3]) @ half
    assert 0 < delta < 1e-3
    assert dist("plate_L", "plate_R") == pytest.approx(2 * delta, abs=1e-6)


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
    """The plain A* gait (n = 4) crosses the other arm: mid in-sweep it turns tower 2
    backwards (q_0 = 0) while tower 3 tilts over the body. avoid_contacts plans around it."""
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
#: One MJX batch for all crawl tests (one compilation): the default design's frictions
#: (toe 0.2, sole 0.5) first, then the 3 x 3 subset {0.1, 0.3, 0.5}^2 of the study's
#: 5 x 5 grid (toe slowest), both feet alike; default actuation, 3 cycles (the study's).
GRID_MU = np.array([0.1, 0.3, 0.5])
MU_TOE = np.r_[0.2, np.repeat(GRID_MU, 3)]
MU_SOLE = np.r_[0.5, np.tile(GRID_MU, 3)]
#: The default design's MJX stride agrees with the analytic one (mirror reading) this well.
STRIDE_RTOL = 0.15
#: At equal toe and sole friction a stride counts as zero below this fraction of the
#: no-slip stride (2.9 mm per cycle for the default design: the size of the anchor slip
#: the rollout measures at the default frictions, MODEL.md).
ZERO_FRACTION = 0.10


@pytest.fixture(scope="module")
def crawl_grid():
    return crawl_rollout(MU_TOE, MU_SOLE, CRAWL, ARM)


@pytest.fixture(scope="module")
def analytic_grid():
    """Analytic strides (mirror reading) of the batch, one jit(vmap) call (m)."""
    a = DEFAULT_ACTUATION._replace(n_half=32)
    th = a.profile()

    def one(mt, ms):
        d = CRAWL.replace(mu_toe_f=mt, mu_toe_r=mt, mu_sole_f=ms, mu_sole_r=ms)
        return crawl_cycle(th, a.dt, d, rear="mirror").stride

    mt, ms = jnp.asarray(MU_TOE, jnp.float32), jnp.asarray(MU_SOLE, jnp.float32)
    return np.asarray(jax.jit(jax.vmap(one))(mt, ms))


def test_toe_arc_rolls_as_eqs_8_to_16():
    """No-slip kinematics of the rigid legs = Eqs. 8-11, 15-16 (mirror reading), except
    the body chord: the MJCF's polyline of N_SEG equal capsules instead of Eq. 13's arc.

    Reference (NumPy): a symmetric robot keeps beta = 0, so alpha = theta and the stride
    is 2 [l (sin a'_1 - sin a'_0) + r (a'_1 - a'_0)] + (chord_0 - chord_1).
    """
    other = CRAWL.replace(
        h_f=np.float32(0.02), h_r=np.float32(0.02), b_f=np.float32(0.009),
        b_r=np.float32(0.009), r_f=np.float32(0.003), r_r=np.float32(0.003),
    )  # fmt: skip
    th = np.array([0.1, 0.5])
    for crawl in (CRAWL, other):
        h, H, b, r, L = (float(getattr(crawl, k)) for k in ("h_f", "H_f", "b_f", "r_f", "L"))
        l, a_eq = np.hypot(h + H + r, b - r), th + np.arctan2(b - r, h + H + r)  # Eqs. 8-9
        poly = L * np.sin(th) / (N_SEG * np.sin(th / N_SEG))
        legs = 2 * (l * (np.sin(a_eq[1]) - np.sin(a_eq[0])) + r * (a_eq[1] - a_eq[0]))
        np.testing.assert_allclose(no_slip_stride(crawl, ARM), legs + poly[0] - poly[1], atol=1e-7)
    # a symmetric robot stands level: the two offsets are mirror images
    f, r = no_slip_offsets(0.3, CRAWL, ARM)
    np.testing.assert_allclose(f, -r, atol=1e-9)


def test_crawl_agrees_with_analytic_default_design(crawl_grid, analytic_grid):
    r = crawl_grid
    assert bool(np.all(r.ok))
    assert np.all(np.asarray(r.z_min) > 0.8 * m_z0())  # stayed on its feet
    s_mjx, s_an = float(r.stride[0]), float(analytic_grid[0])
    assert s_an > 0.02  # mm per cycle: 29 mm
    assert abs(s_mjx / s_an - 1.0) <= STRIDE_RTOL


def test_crawl_sign_over_friction_grid(crawl_grid, analytic_grid):
    """Same direction as the analytic model in every cell; both ~0 on the diagonal."""
    s_mjx, s_an = np.asarray(crawl_grid.stride)[1:], analytic_grid[1:]
    mt, ms = MU_TOE[1:], MU_SOLE[1:]
    zero = ZERO_FRACTION * no_slip_stride(CRAWL, ARM)
    off = mt != ms
    np.testing.assert_array_equal(np.sign(s_mjx[off]), np.sign(s_an[off]))
    np.testing.assert_array_equal(np.sign(s_an[off]), np.sign(ms[off] - mt[off]))
    assert np.all(np.abs(s_mjx[~off]) < zero) and np.all(np.abs(s_an[~off]) < zero)


def test_crawl_slip_is_measured(crawl_grid):
    """The stride is the no-slip stride plus the measured slip of the scheduled anchors;
    where the sole grips 2.5 times better than the toe the anchors hold (slip below 10 %
    of the no-slip stride), stay loaded (no lift-off) and their toes roll."""
    r = crawl_grid
    bound = no_slip_stride(CRAWL, ARM)
    stride, slip = np.asarray(r.stride), np.asarray(r.slip_per_cycle())
    np.testing.assert_allclose(stride, bound + slip, atol=0.03 * bound)
    hold = np.flatnonzero(MU_SOLE >= 2.5 * MU_TOE - 1e-9)
    assert 0 in hold and hold.size == 3
    assert np.all(slip[hold] <= 0.0) and np.all(slip[hold] > -0.1 * bound)
    unloaded = np.asarray(r.unloaded)[hold]  # (n, 2 n_cycles, 2): front, rear
    assert np.all(unloaded[:, 0::2, 0] < 0.1) and np.all(unloaded[:, 1::2, 1] < 0.1)
    # each anchored toe rolls forward by about r (alpha'_1 - alpha'_0) = 0.4 r per half
    roll = np.asarray(r.roll)[hold]
    np.testing.assert_allclose(roll[:, 0::2, 0], 0.4 * float(CRAWL.r_f), rtol=0.1)
    np.testing.assert_allclose(roll[:, 1::2, 1], 0.4 * float(CRAWL.r_r), rtol=0.1)
    assert 0.0 < float(r.load_front()[0]) < 0.5  # the arms' mass sits behind the torso


def test_mjx_matches_c_mujoco(crawl_grid):
    ref = crawl_rollout_c(0.2, 0.5, CRAWL, ARM)
    x = np.asarray(crawl_grid.x[0])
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
