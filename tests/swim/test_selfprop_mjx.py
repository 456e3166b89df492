"""The self-propelled swimmer against MuJoCo: the arms' mass layout, the same arm motion in
C MuJoCo, the four strokes of the comparison against the MJX rollout (``swim_rollout``), and
the contact check of strokes over a period (``stroke_contacts``) against C MuJoCo's distances.

The model is set up as MJX swims (the robot's total mass read from the MuJoCo model, the
MJX body drag C_BODY pi R^2 along x, no added mass). The strokes are those of
``compare_swim_strokes()`` at its defaults (the impulse optimum of ``optimize_gait``, the
speed and efficiency optima of ``optimize_swim_stroke``), fixed here so that no optimizer
runs; both models play them as the same 100 joint samples per period. One MJX compilation.
"""

import math

import mujoco
import numpy as np
import pytest

import ojax
from ojax.mjx import robot_mjcf
from ojax.mjx.arm_mjcf import slide_exact
from ojax.mjx.contact import _category_of
from ojax.mjx.mjcf import BODY_RADIUS, CATEGORIES
from ojax.mjx.rollout import C_BODY
from ojax.swim.selfprop_compare import stroke_contacts
from ojax.swim.selfprop_kin import arm_mass_points, mount_frames
from tests.swim.strokes import EFFICIENCY, IMPULSE, SPEED

ARM = ojax.ArmDesign.create(dtype=np.float64)
FL = ojax.Fluid.create(dtype=np.float64)
MODEL = mujoco.MjModel.from_xml_string(robot_mjcf(ARM, mode="swim"))
#: the model as MJX swims: MJX's mass and body drag, no added mass
BODY_MJX = ojax.SwimBody.create(
    dtype=np.float64,
    mass=float(MODEL.body_mass.sum()),
    surge_drag=C_BODY * math.pi * BODY_RADIUS**2,
    added_mass_surge=0.0,
    added_mass_sway=0.0,
    added_inertia_yaw=0.0,
)

STROKES = (IMPULSE, SPEED, EFFICIENCY)


def samples(coef, m=100):
    return ojax.gait_trajectory(ojax.evaluate_trajectory(coef, ojax.time_grid(m), ARM), m)


def test_arm_mass_points_are_the_mjcf_geom_centres():
    d = mujoco.MjData(MODEL)
    names = ("t0", "l0", "t1", "l1", "t2", "l2", "plate")
    origin, axes = (np.asarray(x) for x in mount_frames(ARM))
    torso = MODEL.body("torso").id
    for q in np.random.default_rng(3).uniform(0.0, 1.2, (4, 3)):
        for s in "LR":
            for i in range(3):
                d.qpos[MODEL.jnt_qposadr[MODEL.joint(f"q{i}_{s}").id]] = q[i]
                d.qpos[MODEL.jnt_qposadr[MODEL.joint(f"s{i}_{s}").id]] = slide_exact(q[i], ARM)
        mujoco.mj_kinematics(MODEL, d)
        R_t = d.xmat[torso].reshape(3, 3)
        pts = np.asarray(arm_mass_points(q, ARM))
        for k, s in enumerate("LR"):
            got = [R_t.T @ (d.geom_xpos[MODEL.geom(f"{g}_{s}").id] - d.xpos[torso]) for g in names]
            np.testing.assert_allclose(origin[k] + pts @ axes[k].T, np.array(got), atol=1e-9)
            # each arm body weighs a seventh of the arm per geom it holds
            bodies = [MODEL.geom_bodyid[MODEL.geom(f"{g}_{s}").id] for g in names]
            for b in set(bodies):
                np.testing.assert_allclose(
                    MODEL.body_mass[b], bodies.count(b) * 0.015 / 7, rtol=1e-7
                )
    # the SwimBody default arm mass is the MJCF's
    np.testing.assert_allclose(float(ojax.SwimBody().arm_mass), 0.015, rtol=1e-12)
    np.testing.assert_allclose(MODEL.body_mass.sum(), 0.1, rtol=1e-8)


def test_the_same_arm_motion_moves_the_body_as_in_mujoco():
    """C MuJoCo, swim_rollout's forces, arms that follow the stroke (stiff servos with a
    velocity feed-forward, slides held to Eq. 18 at 0.1 ms steps): x per cycle within 0.3 %.

    With MJX's own actuation (servos kp = 0.05 N m/rad lagging by kv / kp = 20 ms, a slide
    equality that the 1 ms step keeps soft) the arms do not follow the stroke exactly; see
    MODEL.md for how much that moves the speed.
    """
    tr = samples(STROKES[0])
    q_s, M = np.asarray(tr.q), 100
    ts, kp, kv, n_cyc = 1e-4, 50.0, 0.05, 3
    m = mujoco.MjModel.from_xml_string(robot_mjcf(ARM, mode="swim", timestep=ts))
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    m.eq_solref[:, 0] = 2 * ts
    m.actuator_gainprm[:, 0] = kp
    m.actuator_biasprm[:, 1] = -kp
    m.actuator_biasprm[:, 2] = -kv
    d = mujoco.MjData(m)
    adr = lambda j: m.jnt_qposadr[m.joint(j).id]  # noqa: E731
    for s in "LR":
        for i in range(3):
            d.qpos[adr(f"q{i}_{s}")] = q_s[0, i]
            d.qpos[adr(f"s{i}_{s}")] = slide_exact(q_s[0, i], ARM)
    mujoco.mj_forward(m, d)
    paddle = [m.body(f"paddle_{s}").id for s in "LR"]
    c_p = 0.5 * float(FL.C_d) * float(FL.rho) * float(ARM.plate_area)
    c_b = 0.5 * C_BODY * float(FL.rho) * math.pi * BODY_RADIUS**2
    jac = np.zeros((3, m.nv))
    n = round(1.0 / ts)
    x = [0.0]
    for k in range(n_cyc * n):
        ph = ((k + 1) * ts % 1.0) * M
        j = int(ph + 1e-9) % M
        dq = q_s[(j + 1) % M] - q_s[j]
        q = q_s[j] + (ph - int(ph + 1e-9)) * dq
        d.ctrl[:] = np.tile(q + kv / kp * dq * M, 2)
        d.xfrc_applied[:] = 0.0
        for b in paddle:
            mujoco.mj_jac(m, d, jac, None, d.xipos[b], b)
            v, nrm = jac @ d.qvel, d.xmat[b].reshape(3, 3)[:, 0]
            d.xfrc_applied[b, :3] = -c_p * abs(v @ nrm) * (v @ nrm) * nrm
        d.xfrc_applied[1, 0] -= c_b * abs(d.qvel[0]) * d.qvel[0]
        mujoco.mj_step(m, d)
        if (k + 1) % n == 0:
            x.append(d.qpos[0])
    r = ojax.swim_simulate(tr, tr, ARM, BODY_MJX, FL, dt=1 / 200)
    x_model = np.asarray(r.pose[:: 200 * 1, 0])[: n_cyc + 1]
    np.testing.assert_allclose(np.diff(x), np.diff(x_model), rtol=3e-3)


@pytest.fixture(scope="module")
def comparison():
    return ojax.compare_swim_strokes(ARM, BODY_MJX, FL, n=16, strokes=STROKES, mjx_cycles=8)


def test_speeds_agree_with_the_mjx_rollout(comparison):
    """8 periods from rest in both models, each speed averaged over the last 4 (MJX's
    statistic; 20 periods and the cruise: MODEL.md, within 0.7, 1.2, 1.4 and 3.4 %)."""
    c = comparison
    u, v = np.asarray(c.startup_speed), np.asarray(c.mjx.speed)
    assert bool(np.all(c.model.converged)) and bool(np.all(c.mjx.ok))
    # A*, impulse optimum and speed optimum within 3 %, the efficiency optimum within 4 %
    # (the MJX arms lag their targets and its slides give: MODEL.md)
    np.testing.assert_allclose(u[:3], v[:3], rtol=0.03)
    np.testing.assert_allclose(u[3], v[3], rtol=0.04)
    # the speed ratios between the strokes
    np.testing.assert_allclose(u[1] / u[0], v[1] / v[0], rtol=0.03)
    np.testing.assert_allclose(u[2] / u[1], v[2] / v[1], rtol=0.03)
    # the ranking: speed optimum > impulse optimum > A* ~ efficiency optimum, in both
    cruise = np.asarray(c.model.cruise_speed)
    for w in (u, v, cruise):
        assert w[2] > w[1] > w[0] and w[2] > w[3]
    assert np.all(cruise > u)  # still accelerating after 8 periods
    # the efficiency optimum swims at the A* gait's speed for a fraction of its cost
    np.testing.assert_allclose(cruise[3], c.target_speed, rtol=5e-3)
    cot = np.asarray(c.model.cost_of_transport)
    assert cot[3] < 0.1 * cot[0] and cot[3] < cot[1] < cot[2]
    assert len(c.table.strip().splitlines()) == 6 and "efficiency optimum" in c.table
    assert c.model.pose.shape == (4, 8 * 200 + 1, 3)
    # the fixed-body impulse: the impulse optimum has the largest (it maximizes it)
    assert int(np.argmax(c.fixed_impulse)) == 1


def _c_least_distances(coef, m, margin=0.02):
    """(4,) least signed distance per category over m samples of a stroke on both arms, by
    C MuJoCo's mj_geomDistance on the contact pairs of the full model (reference)."""
    full = mujoco.MjModel.from_xml_string(robot_mjcf(ARM, mode="full", margin=margin))
    d = mujoco.MjData(full)
    out = np.full(len(CATEGORIES), margin)
    q = np.asarray(ojax.evaluate_trajectory(coef, ojax.time_grid(m), ARM).q)
    for qk in q:
        for s in "LR":
            for i in range(3):
                d.qpos[full.jnt_qposadr[full.joint(f"q{i}_{s}").id]] = qk[i]
                d.qpos[full.jnt_qposadr[full.joint(f"s{i}_{s}").id]] = slide_exact(qk[i], ARM)
        mujoco.mj_kinematics(full, d)
        for g1, g2 in zip(full.pair_geom1, full.pair_geom2, strict=True):
            c = _category_of(full, int(g1), int(g2))
            if c >= 0:
                dist = mujoco.mj_geomDistance(full, d, int(g1), int(g2), margin, None)
                out[c] = min(out[c], dist)
    return out


def test_stroke_contacts_agree_with_c_mujoco():
    """The speed optimum on both arms: its paddles pass through each other (arm-arm), clear
    of body, legs and ground, as C MuJoCo finds at the same samples; a pair's least distances
    are the smaller of its two strokes' (one MJX batch)."""
    m = 20
    r = stroke_contacts({"speed": STROKES[1], "impulse": STROKES[0],
                         "pair": (STROKES[1], STROKES[0])}, ARM, m=m)  # fmt: skip
    ref = _c_least_distances(STROKES[1], m)
    D = r.distance[0]
    np.testing.assert_array_equal(D < 0, ref < 0)  # the collision flags agree
    # arm-body (links, towers) and arm-arm (the plates' penetration) to 0.2 mm; MJX reads a
    # separated plate's gap (to a leg: 18 mm) as the margin (check_contacts' contract)
    np.testing.assert_allclose(D[:2], ref[:2], atol=2e-4)
    assert np.all(D[2:] >= ref[2:] - 2e-4) and np.all(ref[2:] > 0)
    assert D[CATEGORIES.index("arm_arm")] < -0.01 and D[CATEGORIES.index("arm_body")] > 0
    assert not bool(r.contact_free[0])
    np.testing.assert_array_equal(r.distance[2], np.minimum(r.distance[0], r.distance[1]))
    assert r.samples == m and len(r.table.strip().splitlines()) == 5
