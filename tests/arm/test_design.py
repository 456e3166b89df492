"""ArmDesign defaults per n, the two readings of the 95 deg angle, and the arm's mount.

References are independent: the Kresling panel rebuilt from its vertex coordinates
(NumPy float64) with scipy's brentq for the twist at which an angle reaches 95 deg, the
flat fold from brentq on the same vertices, and C MuJoCo's kinematics of the MJCF mount.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.optimize import brentq, minimize_scalar

import ojax
from ojax.design import PANEL_ANGLE, arm_defaults, flat_fold_twist

A = B = 0.015
N_OFFERED = (*range(3, 13), 16, 24)  # the arm sweep offers 3..12; ArmDesign any n >= 3

#: theta_int (deg, 2 decimals) of MODEL.md's table, a = b = 15 mm, 95 deg; None: no root.
TABLE = {
    "panel": {3: None, 4: 11.14, 5: 7.65, 6: 5.96, 7: 4.92, 8: 4.20},
    "base_plane": {3: 8.66, 4: 7.07, 5: 5.87, 6: 5.00, 7: 4.33, 8: 3.82},
}


def _vertices(theta, a, b, n):
    """Bottom vertex V0, its neighbour against the twist Vm, and the top vertex T of b."""
    R = a / (2 * np.sin(np.pi / n))
    V0 = np.array([R, 0.0, 0.0])
    Vm = R * np.array([np.cos(-2 * np.pi / n), np.sin(-2 * np.pi / n), 0.0])
    top = R * np.array([np.cos(theta), np.sin(theta)])
    h2 = b * b - np.sum((top - V0[:2]) ** 2)
    return V0, Vm, np.array([*top, np.sqrt(max(h2, 0.0))]), h2


def _panel_angle(theta, a, b, n):
    V0, Vm, T, _ = _vertices(theta, a, b, n)
    u, v = Vm - V0, T - V0
    return np.arccos(u @ v / (np.linalg.norm(u) * np.linalg.norm(v)))


def _base_plane_angle(theta, a, b, n):
    """Angle between b and the base plane on its obtuse side (90 deg when b is vertical)."""
    V0, _, T, _ = _vertices(theta, a, b, n)
    v = T - V0
    return np.pi - np.arcsin(v[2] / np.linalg.norm(v))


def _flat(a, b, n):
    R = a / (2 * np.sin(np.pi / n))
    if b >= 2 * R:
        return np.pi
    return brentq(lambda t: _vertices(t, a, b, n)[3], 0.0, np.pi, xtol=1e-15)


def reference_roots(reading, n, a=A, b=B, angle=PANEL_ANGLE):
    """All twists in (0, flat fold) at which the angle of ``reading`` equals ``angle``."""
    flat = _flat(a, b, n) * (1 - 1e-12)
    f = {"panel": _panel_angle, "base_plane": _base_plane_angle}[reading]
    g = lambda t: f(t, a, b, n) - angle  # noqa: E731
    peak = minimize_scalar(lambda t: -g(t), bounds=(0.0, flat), method="bounded").x
    roots = []
    for lo, hi in ((1e-12, peak), (peak, flat)):
        if g(lo) * g(hi) < 0:
            roots.append(brentq(g, lo, hi, xtol=1e-15))
    return roots


@pytest.mark.parametrize("reading", ["panel", "base_plane"])
@pytest.mark.parametrize("n", range(3, 9))
def test_theta_int_matches_vertex_geometry(reading, n):
    roots = reference_roots(reading, n)
    expected = TABLE[reading][n]
    if expected is None:  # n = 3: the panel angle never reaches 95 deg (at most 94.4)
        assert roots == []
        with pytest.raises(ValueError, match=rf"^n = {n}\b"):
            ojax.derive_theta_int(A, B, n, reading=reading)
        return
    got = ojax.derive_theta_int(A, B, n, reading=reading)
    assert got == pytest.approx(roots[0], abs=1e-10)  # the smaller (extended) root
    assert round(np.rad2deg(got), 2) == expected
    if reading == "panel" and n == 4:  # the second, folded state of the bistable tower
        assert np.rad2deg(roots[1]) == pytest.approx(78.86, abs=5e-3)
    else:
        assert len(roots) == 1


def test_derive_theta_int_signature_and_bad_input():
    th = ojax.derive_theta_int(A, B, 4)
    assert ojax.derive_theta_int(A, B, 4, PANEL_ANGLE) == th  # positional, as before
    assert ojax.derive_theta_int(A, B, 4, PANEL_ANGLE, reading="base_plane") == th
    other = np.deg2rad(100.0)
    assert ojax.derive_theta_int(A, B, 5, other, reading="panel") == pytest.approx(
        reference_roots("panel", 5, angle=other)[0], abs=1e-10
    )
    for kw, field in [
        (dict(reading="rigid"), "reading"),
        (dict(n=2), "n"),
        (dict(n=4.0), "n"),
        (dict(a=0.0), "a"),
        (dict(b=1.0, a=0.001), "b"),
    ]:
        args = dict(a=A, b=B, n=4) | {k: v for k, v in kw.items() if k != "reading"}
        with pytest.raises(ValueError, match=rf"^{field}\b"):
            ojax.derive_theta_int(**args, reading=kw.get("reading", "base_plane"))


@pytest.mark.parametrize("n", N_OFFERED)
def test_default_range_is_feasible_for_every_n(n):
    d = ojax.ArmDesign(n=n).validate()
    th = float(d.theta_int)
    assert th == pytest.approx(reference_roots("base_plane", n)[0], abs=1e-12)
    q_max = np.asarray(d.q_max)
    flat = _flat(A, B, n)
    assert flat_fold_twist(A, B, n) == pytest.approx(flat, abs=1e-12)
    assert np.all(th + q_max < flat)  # Eq. 18 keeps a positive height
    if n <= 4:
        np.testing.assert_array_equal(q_max, 1.2)
    else:  # the n = 4 share (82.9 %) of the twist travel to the flat fold
        share = 1.2 / (np.pi / 2 - float(ojax.ArmDesign().theta_int))
        np.testing.assert_allclose(q_max, share * (flat - th), rtol=1e-12)
    c = ojax.ArmDesign.create(n=n)
    np.testing.assert_array_equal(c.q_max, d.q_max)
    assert float(c.theta_int) == th
    assert arm_defaults(n)["q_max"] == tuple(q_max.tolist())
    if n >= 5:  # the n = 4 range folds these towers flat: validate names q_max and n
        bound = flat - th
        with pytest.raises(ValueError, match=rf"^q_max \(joint range\).* n = {n} .*< {bound:.4f}"):
            ojax.ArmDesign(n=n, q_max=np.full(3, 1.2)).validate()
        with pytest.raises(ValueError, match=r"^q_max"):
            ojax.ArmDesign().replace(n=n).validate()
        ojax.ArmDesign(n=n, q_max=np.full(3, bound - 1e-9)).validate()
        with pytest.raises(ValueError, match=r"^q_max"):
            ojax.ArmDesign(n=n, q_max=np.full(3, bound + 1e-9)).validate()


def test_defaults_per_n_in_float32_and_under_transformations():
    with jax.enable_x64(False):
        d = ojax.ArmDesign(n=6)
        assert d.theta_int.dtype == np.float32 and d.q_max.dtype == np.float32
    d = ojax.ArmDesign(n=6)
    out = jax.jit(lambda x: x.replace(L_p=x.L_p * 2))(d)  # rebuilt from tracers
    np.testing.assert_array_equal(out.q_max, d.q_max)
    batch = jax.tree_util.tree_map(lambda *x: jnp.stack(x), d, d)
    assert batch.q_max.shape == (2, 3) and batch.validate() is batch


def test_arm_mount_and_the_in_sweep_start():
    """Where the arm base frame sits (C MuJoCo) and what the planner's "max x" selects.

    Tower 1 stands upright (z_arm up), y_arm points forward and x_arm laterally outward on
    both sides (the left arm is the mirror image of the right one); the first joint sits
    10 mm above the torso's underside. So the in-sweep start, the grid node of largest x,
    is the node whose paddle spreads out furthest sideways from the body's midplane, on
    both arms (the paper: "the point in the workspace that spreads out the furthest, with
    the maximum x value"); reference: C MuJoCo's paddle sites at every grid node.
    """
    mujoco = pytest.importorskip("mujoco")
    from ojax.mjx.arm_mjcf import arm_base_axes
    from ojax.mjx.mjcf import BODY_RADIUS, slide_exact

    arm = ojax.ArmDesign.create(jnp.float64)
    m = mujoco.MjModel.from_xml_string(ojax.robot_mjcf(arm, mode="full"))
    data = mujoco.MjData(m)
    mujoco.mj_kinematics(m, data)
    torso = m.body("torso").id
    np.testing.assert_allclose(data.xmat[torso].reshape(3, 3), np.eye(3), atol=1e-12)
    underside = data.xpos[torso][2] - BODY_RADIUS
    S = np.diag([1.0, -1.0, 1.0])  # the left arm's frame is the right one's mirror image
    for side, out in (("R", -1.0), ("L", 1.0)):
        base = m.body(f"arm_base_{side}").id
        R = data.xmat[base].reshape(3, 3)
        axes = R if side == "R" else R @ S  # columns x, y, z of the arm frame
        np.testing.assert_allclose(axes[:, 0], [0, out, 0], atol=1e-12)  # x: outward
        np.testing.assert_allclose(axes[:, 1], [1, 0, 0], atol=1e-12)  # y: forward
        np.testing.assert_allclose(axes[:, 2], [0, 0, 1], atol=1e-12)  # z: up
        np.testing.assert_allclose(arm_base_axes(side), axes, atol=1e-12)
        assert data.xpos[base][2] - underside == pytest.approx(0.010, abs=1e-12)
        # tower 1 (radius a/2) stands against the torso's side
        lateral = out * (data.xpos[base][1] - data.xpos[torso][1])
        assert lateral == pytest.approx(BODY_RADIUS + 0.5 * float(arm.a), abs=1e-12)

    n = 6
    ws = ojax.workspace(arm, n)
    Q = np.asarray(ws.q)
    site = {s: m.site(f"paddle_{s}").id for s in "LR"}
    spread = {s: np.empty(n**3) for s in "LR"}  # paddle distance from the midplane (m)
    height, ahead = np.empty(n**3), np.empty(n**3)  # left paddle from the first joint (m)
    joint = data.xpos[m.body("arm_base_L").id].copy()
    for k, q in enumerate(Q):
        for s in "LR":
            for i in range(3):
                data.qpos[m.jnt_qposadr[m.joint(f"q{i}_{s}").id]] = q[i]
                data.qpos[m.jnt_qposadr[m.joint(f"s{i}_{s}").id]] = slide_exact(q[i], arm)
        mujoco.mj_kinematics(m, data)
        for s, out in (("R", -1.0), ("L", 1.0)):
            spread[s][k] = out * (data.site_xpos[site[s]][1] - data.xpos[torso][1])
        height[k] = data.site_xpos[site["L"]][2] - joint[2]
        ahead[k] = data.site_xpos[site["L"]][0] - joint[0]
    np.testing.assert_allclose(spread["L"], spread["R"], atol=1e-12)  # mirror images
    pos = np.asarray(ws.position)
    np.testing.assert_allclose(spread["L"], BODY_RADIUS + 0.5 * float(arm.a) + pos[:, 0], atol=1e-9)
    np.testing.assert_allclose(ahead, pos[:, 1], atol=1e-9)  # Eq. 21's y: forward
    np.testing.assert_allclose(height, pos[:, 2], atol=1e-9)  # Eq. 21's z: up
    q_start, _ = ojax.stroke_endpoints(arm, n)
    i_wide = int(np.argmax(spread["L"]))
    np.testing.assert_array_equal(q_start, Q[i_wide])  # the start spreads out furthest
    assert np.sum(spread["L"] > spread["L"][i_wide] - 1e-9) == 1  # and uniquely so
    np.testing.assert_allclose(q_start, [float(arm.q_max[0]), 0.0, float(arm.q_max[2])])
    # the fabricated state q = 0 stands upright: the highest paddle, hardly spread
    assert int(np.argmax(height)) == 0 and spread["L"][0] < spread["L"][i_wide] - 0.015
