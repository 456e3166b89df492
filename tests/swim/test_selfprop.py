"""Self-propelled swimmer: body coefficients, symmetry, the fixed body, an independent
world-frame reference, gradients against central differences, jit / vmap / float32, bad input.

References are independent of the model's code path: Lamb's table of spheroid added-mass
coefficients, quadrature for the strip-theory yaw drag, :func:`ojax.cycle_metrics` for the
fixed body, and a SciPy (DOP853) integration of the momentum balance written in the *world*
frame (linear momentum and angular momentum about the world origin, no rotating-frame
terms), fed by cubic splines of the stroke kinematics with FFT time derivatives of the arm
masses. Compilation dominates: one jitted single run (``SIM``) and one jitted, vmapped value
and gradient (``BATCH``) serve most tests.
"""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp
from scipy.interpolate import CubicSpline

import ojax
from ojax.mjx import gait_reference
from ojax.mjx.arm_mjcf import arm_base_axes
from ojax.mjx.mjcf import arm_base_origin
from ojax.swim.body import SWIM_BODY_DEFAULTS, body_coefficients, spheroid_added_mass
from ojax.swim.selfprop import SwimConfig, simulate_core
from ojax.swim.selfprop_kin import arm_mass_points, mount_frames
from tests.swim.strokes import smooth_pair

ARM = ojax.ArmDesign.create(dtype=np.float64)
FL = ojax.Fluid.create(dtype=np.float64)
BODY = ojax.SwimBody.create(dtype=np.float64)
KW = dict(n_cycles=2, dt=1 / 64, newton_steps=6)
#: two smooth K = 2 strokes: a full first harmonic plus small random terms
_rng = np.random.default_rng(7)
C1, C2 = smooth_pair(2, _rng, noise=0.1, spread=0.25)


def _sim(cl, cr, arm, body):
    return ojax.swim_simulate(cl, cr, arm, body, FL, **KW)


SIM = jax.jit(_sim)


def _cruise(cl, cr, arm, body):
    r = _sim(cl, cr, arm, body)
    return r.cruise_speed, r


BATCH = jax.jit(jax.vmap(jax.value_and_grad(_cruise, argnums=(0, 1, 2, 3), has_aux=True)))


# ---------------------------------------------------------------------------- the body
def test_body_defaults_follow_the_dimensions_and_lambs_table():
    b = ojax.SwimBody()
    for f in dataclasses.fields(b):
        assert float(getattr(b, f.name)) == pytest.approx(SWIM_BODY_DEFAULTS[f.name], rel=1e-6)
    assert jnp.asarray(b.mass).dtype == jnp.asarray(ARM.a).dtype  # the default float dtype
    # Lamb (1932), Sec. 373, table of k1 (axial), k2 (lateral), k' (rotation) by a / b
    for ab, (k1, k2, kr) in {2: (0.210, 0.704, 0.240), 4: (0.082, 0.860, 0.608),
                             8: (0.029, 0.945, 0.840)}.items():  # fmt: skip
        b_ = 0.01
        mf = 1000.0 * 4.0 / 3.0 * np.pi * ab * b_**3
        If = mf * ((ab * b_) ** 2 + b_**2) / 5.0
        mu, mv, Ir = (float(x) for x in spheroid_added_mass(2 * ab * b_, 2 * b_))
        np.testing.assert_allclose([mu / mf, mv / mf, Ir / If], [k1, k2, kr], atol=1e-3)
    # near a sphere: 1/2, 1/2, 0
    mu, mv, Ir = (float(x) for x in spheroid_added_mass(0.02002, 0.02))
    mf = 1000.0 * 4.0 / 3.0 * np.pi * 0.01001 * 0.01**2
    np.testing.assert_allclose([mu / mf, mv / mf, Ir / mf / 4e-5], [0.5, 0.5, 0.0], atol=1e-3)
    # strip theory of the yaw drag: c D integral of |x|^3 over the hull
    d = body_coefficients()
    ell, D = 0.08, 0.02
    np.testing.assert_allclose(d["yaw_drag"], D * quad(lambda x: abs(x) ** 3, -ell / 2, ell / 2)[0])
    np.testing.assert_allclose(d["surge_drag"], np.pi * 0.01**2)  # MJX's C_BODY pi R^2
    # the mount is the MJCF's
    o, R = mount_frames(ARM)
    for i, s in enumerate("LR"):
        np.testing.assert_allclose(np.asarray(o[i]), arm_base_origin(ARM, s), atol=1e-15)
        np.testing.assert_array_equal(np.asarray(R[i]), arm_base_axes(s))
    # the plate centre of the mass layout is Eq. 21's paddle position
    q = _rng.uniform(0, 1.2, (4, 3))
    np.testing.assert_allclose(
        np.asarray(arm_mass_points(q, ARM))[:, 6],
        np.asarray(ojax.arm_fk(q, ARM))[:, :3, 3],
        atol=1e-15,
    )


def test_body_validate_names_the_field():
    ok = ojax.SwimBody.create(dtype=np.float64)
    assert ok.validate() is ok
    for field, value, msg in [
        ("surge_drag", -1e-4, "surge_drag must be >= 0"),
        ("sway_drag", np.nan, "sway_drag must be finite"),
        ("mass", 0.0, "mass must be > 0"),
        ("yaw_inertia", -1.0, "yaw_inertia must be > 0"),
        ("added_mass_sway", -0.01, "added_mass_sway must be >= 0"),
        ("arm_mass", 0.06, "arm_mass must lie in"),
    ]:
        with pytest.raises(ValueError, match=msg):
            ok.replace(**{field: np.float64(value)}).validate()
    with pytest.raises(ValueError, match="unknown field"):
        ojax.SwimBody.create(drag=1.0)


# ------------------------------------------------------------------------ the model
def test_one_stroke_on_both_arms_swims_straight_to_the_bit():
    r = SIM(C1, C1, ARM, BODY)
    assert bool(r.converged) and float(r.residual) < 1e-10
    assert float(r.cruise_speed) > 0.02
    assert np.all(np.asarray(r.pose[:, 1:]) == 0.0)
    assert np.all(np.asarray(r.velocity[:, 1:]) == 0.0)
    assert float(r.yaw_rate) == 0.0 and float(r.sway_speed) == 0.0
    np.testing.assert_array_equal(np.asarray(r.impulse[0]), np.asarray(r.impulse[1]))
    # the cost of transport is the work per weight and distance
    np.testing.assert_allclose(
        float(r.cost_of_transport),
        float(r.work) / (0.1 * 9.81 * float(r.cruise_speed) * 1.0),
        rtol=1e-12,
    )
    assert float(r.work) > 0
    # from rest: the body recoils as the arms start (total momentum zero)
    assert float(r.velocity[0, 0]) != 0.0 and float(r.pose[0, 0]) == 0.0


def test_swapped_strokes_mirror_the_motion():
    a, b = SIM(C1, C2, ARM, BODY), SIM(C2, C1, ARM, BODY)
    assert bool(a.converged) and bool(b.converged)
    assert abs(float(a.yaw_rate)) > 1e-2  # it turns
    np.testing.assert_allclose(float(a.cruise_speed), float(b.cruise_speed), rtol=1e-12)
    np.testing.assert_allclose(float(a.yaw_rate), -float(b.yaw_rate), rtol=1e-10)
    np.testing.assert_allclose(float(a.sway_speed), -float(b.sway_speed), rtol=1e-10, atol=1e-16)
    sign = np.array([1.0, -1.0, -1.0])
    np.testing.assert_allclose(np.asarray(a.pose), np.asarray(b.pose) * sign, atol=1e-13)
    np.testing.assert_allclose(np.asarray(a.impulse), np.asarray(b.impulse)[::-1], rtol=1e-10)


def test_held_fixed_the_impulse_per_cycle_is_cycle_metrics_per_arm():
    r = jax.jit(
        lambda cl, cr: ojax.swim_simulate(cl, cr, ARM, BODY, FL, fixed=True, n_cycles=1, dt=1 / 64)
    )(C1, C2)
    m1, m2 = (ojax.cycle_metrics(c, ARM, FL, m=512) for c in (C1, C2))
    # RK4 (Simpson's rule here) at 64 steps against the 512-point periodic rule: 1e-6 of
    # the cycle's gross impulse (|v_n| v_n is only C^1 where the normal velocity changes sign)
    for J, m in zip(np.asarray(r.impulse), (m1, m2), strict=True):
        gross = float(m.thrust_impulse + m.drag_impulse)
        assert abs(J - float(m.impulse)) <= 1e-6 * gross
    np.testing.assert_allclose(float(r.work), float(m1.work) + float(m2.work), rtol=1e-6)
    assert float(r.cruise_speed) == 0.0 and np.all(np.asarray(r.velocity) == 0.0)


def _world_frame_reference(cl, cr, arm, body, fluid, t_end, m=512):
    """NumPy / SciPy float64: momentum balance in the world frame, stroke by splines."""
    t = np.arange(m) / m
    rho, Cd, S = float(fluid.rho), float(fluid.C_d), float(arm.plate_area)
    mp = float(body.arm_mass) / 7.0
    w = 2.0 * np.pi * np.fft.fftfreq(m, 1.0 / m)
    cols = []
    for c, side in ((cl, "L"), (cr, "R")):
        tr = ojax.evaluate_trajectory(jnp.asarray(c), jnp.asarray(t), arm)
        st = ojax.paddle_state(tr.q, tr.qd, arm)
        o, R = arm_base_origin(arm, side), arm_base_axes(side)
        p = o + np.asarray(st.position) @ R.T
        v = np.asarray(st.velocity) @ R.T
        n = np.asarray(st.normal) @ R.T
        pts = o + np.asarray(arm_mass_points(tr.q, arm)) @ R.T  # (m, 7, 3)
        dpts = np.real(np.fft.ifft(1j * w[:, None, None] * np.fft.fft(pts, axis=0), axis=0))
        x, y, xd, yd = pts[..., 0], pts[..., 1], dpts[..., 0], dpts[..., 1]
        mass = np.stack([x.sum(1), y.sum(1), (x**2 + y**2).sum(1), xd.sum(1), yd.sum(1),
                         (x * yd - y * xd).sum(1)], 1)  # fmt: skip
        cols.append(np.concatenate([p, v, n, mass], 1))
    data = np.concatenate(cols, 1)  # (m, 2 * 15)
    spl = CubicSpline(np.append(t, 1.0), np.vstack([data, data[:1]]), bc_type="periodic")
    M, Ib = float(body.mass), float(body.yaw_inertia)
    mu, mv, Ir = (float(getattr(body, k)) for k in ("added_mass_surge", "added_mass_sway",
                                                     "added_inertia_yaw"))  # fmt: skip
    cd = np.array([float(body.surge_drag), float(body.sway_drag), float(body.yaw_drag)])

    def nu_of(tt, X):
        d = spl(tt % 1.0).reshape(2, 15)
        S_ = mp * d[:, 9:].sum(0)  # sx, sy, inertia, hx, hy, hr
        A = np.array([[M + mu, 0, -S_[1]], [0, M + mv, S_[0]], [-S_[1], S_[0], Ib + S_[2] + Ir]])
        c, s = np.cos(X[2]), np.sin(X[2])
        Pb = np.array([c * X[3] + s * X[4], -s * X[3] + c * X[4]])  # R^T P
        Hb = X[5] - (X[0] * X[4] - X[1] * X[3])  # about the body origin
        return np.linalg.solve(A, np.array([Pb[0], Pb[1], Hb]) - S_[3:]), d

    def rhs(tt, X):
        nu, d = nu_of(tt, X)
        u, v, r = nu
        Q = -0.5 * rho * cd * np.abs(nu) * nu
        for k in range(2):
            p, va, n = d[k, 0:3], d[k, 3:6], d[k, 6:9]
            vel = np.array([u - r * p[1], v + r * p[0], 0.0]) + va
            vn = vel @ n
            F = -0.5 * rho * Cd * S * abs(vn) * vn * n
            Q += np.array([F[0], F[1], p[0] * F[1] - p[1] * F[0]])
        c, s = np.cos(X[2]), np.sin(X[2])
        Fw = np.array([c * Q[0] - s * Q[1], s * Q[0] + c * Q[1]])
        return [c * u - s * v, s * u + c * v, r, Fw[0], Fw[1], Q[2] + X[0] * Fw[1] - X[1] * Fw[0]]

    sol = solve_ivp(rhs, (0.0, t_end), np.zeros(6), method="DOP853", rtol=1e-11, atol=1e-15)
    X = sol.y[:, -1]
    return X[:3], nu_of(t_end, X)[0]


def test_against_a_world_frame_momentum_balance_with_scipy():
    r = SIM(C1, C2, ARM, BODY)
    pose, nu = _world_frame_reference(C1, C2, ARM, BODY, FL, t_end=float(r.t[-1]))
    # RK4 at 64 steps per period: 1e-5 (at 256 steps the two agree to 4e-8)
    np.testing.assert_allclose(np.asarray(r.pose[-1]), pose, rtol=3e-5, atol=2e-8)
    np.testing.assert_allclose(np.asarray(r.velocity[-1]), nu, rtol=3e-5, atol=2e-8)
    assert abs(pose[2]) > 1e-2 and abs(pose[1]) > 1e-4  # it turns and drifts


# -------------------------------------------------------- gradients, vmap, jit, float32
def _leaves(obj, names):
    return [(name, getattr(obj, name)) for name in names]


ARM_LEAVES = ("a", "b", "L_s", "L_p", "plate_area", "theta_int")
BODY_LEAVES = tuple(f.name for f in dataclasses.fields(ojax.SwimBody))


def test_gradients_match_central_differences_and_vmap_matches_the_loop():
    d1, d2 = _rng.normal(size=(5, 3)), _rng.normal(size=(5, 3))
    cases = [(C1, C2, ARM, BODY)]
    h = 1e-6
    for dl, dr in ((d1, 0 * d1), (0 * d2, d2)):
        for sgn in (1, -1):
            cases.append((C1 + sgn * h * dl, C2 + sgn * h * dr, ARM, BODY))
    for obj, names in ((ARM, ARM_LEAVES), (BODY, BODY_LEAVES)):
        for name, v in _leaves(obj, names):
            step = h * abs(float(v))
            for sgn in (1, -1):
                o = obj.replace(**{name: v + sgn * step})
                cases.append((C1, C2, o, BODY) if obj is ARM else (C1, C2, ARM, o))
    stack = jax.tree_util.tree_map(lambda *x: jnp.stack([jnp.asarray(a) for a in x]), *cases)
    (u, r), (gl, gr, ga, gb) = BATCH(*stack)
    u = np.asarray(u)
    assert bool(np.all(r.converged))
    fd = [(u[1] - u[2]) / (2 * h), (u[3] - u[4]) / (2 * h)]
    an = [float(np.sum(np.asarray(gl[0]) * d1)), float(np.sum(np.asarray(gr[0]) * d2))]
    k = 5
    for obj, g, names in ((ARM, ga, ARM_LEAVES), (BODY, gb, BODY_LEAVES)):
        for name, v in _leaves(obj, names):
            step = h * abs(float(v))
            fd.append((u[k] - u[k + 1]) / (2 * step) * float(v))  # d u / d log(leaf)
            an.append(float(np.asarray(getattr(g, name))[0]) * float(v))
            k += 2
    fd, an = np.array(fd), np.array(an)
    # relative 1e-5 (measured: 3e-7 at worst, the weakest leaf, added_mass_surge); the
    # absolute 1e-9 m/s per unit log is the differences' round-off
    np.testing.assert_allclose(an, fd, rtol=1e-5, atol=1e-9)
    assert np.sum(np.abs(fd) > 1e-6) >= 12  # the leaves do matter
    # vmap == loop (the single jitted function on three of the cases)
    for i in (0, 5, len(cases) - 1):
        one = SIM(*cases[i])
        for f in ("cruise_speed", "yaw_rate", "sway_speed", "work", "pose", "velocity"):
            np.testing.assert_allclose(
                np.asarray(getattr(r, f))[i], np.asarray(getattr(one, f)), rtol=1e-12, atol=1e-15
            )


def test_jit_equals_eager():
    # swim_simulate jits its core; here the core runs unjitted (op by op around its scans)
    cfg = SwimConfig(1.0, 64, KW["n_cycles"], KW["newton_steps"])
    eager = simulate_core(jnp.asarray(C1), jnp.asarray(C2), ARM, BODY, FL, cfg)
    jit = SIM(C1, C2, ARM, BODY)
    for f in ("cruise_speed", "yaw_rate", "pose", "velocity", "cycle_velocity", "impulse"):
        np.testing.assert_allclose(
            np.asarray(getattr(eager, f)), np.asarray(getattr(jit, f)), rtol=1e-11, atol=1e-16
        )


def test_float32_runs_and_agrees():
    arm, body, fluid = (x.astype(jnp.float32) for x in (ARM, BODY, FL))
    c1, c2 = C1.astype(np.float32), C2.astype(np.float32)
    r32 = jax.jit(lambda a, b: ojax.swim_simulate(a, b, arm, body, fluid, **KW))(c1, c2)
    r64 = SIM(C1, C2, ARM, BODY)
    assert r32.cruise_speed.dtype == jnp.float32 and r32.pose.dtype == jnp.float32
    assert bool(r32.converged)
    np.testing.assert_allclose(float(r32.cruise_speed), float(r64.cruise_speed), rtol=1e-4)
    np.testing.assert_allclose(float(r32.yaw_rate), float(r64.yaw_rate), rtol=1e-3)


def test_traced_nan_stroke_is_flagged_not_silent():
    r = SIM(C1 * np.nan, C2, ARM, BODY)
    assert not bool(r.ok) and not bool(r.converged)


# ------------------------------------------------------------------------ bad input
def test_bad_input_raises_value_error_naming_the_field():
    c = jnp.asarray(C1)
    with pytest.raises(ValueError, match="body: surge_drag must be >= 0"):
        ojax.swim_simulate(c, c, ARM, BODY.replace(surge_drag=np.float64(-1.0)))
    with pytest.raises(ValueError, match="left must be finite"):
        ojax.swim_simulate(c.at[0, 0].set(jnp.nan), c)
    with pytest.raises(ValueError, match="right must be .2K.1, 3. Fourier"):
        ojax.swim_simulate(c, c[:4])
    with pytest.raises(ValueError, match="arm: plate_area must be > 0"):
        ojax.swim_simulate(c, c, ARM.replace(plate_area=np.float64(-1.0)))
    with pytest.raises(ValueError, match="fluid: rho"):
        ojax.swim_simulate(c, c, fluid=FL.replace(rho=np.float64(0.0)))
    for kw, name in [(dict(n_cycles=0), "n_cycles"), (dict(dt=2.0), "dt"),
                     (dict(period=-1.0), "period"), (dict(newton_steps=0), "newton_steps"),
                     (dict(tol=0.0), "tol")]:  # fmt: skip
        with pytest.raises(ValueError, match=name):
            ojax.swim_simulate(c, c, **kw)
    tr = ojax.gait_trajectory(np.array([[0.1, 0.1, 0.1], [0.5, 0.9, 0.2], [1.0, 0.3, 0.7]]), 10)
    with pytest.raises(ValueError, match=r"left.q must lie within"):
        ojax.swim_simulate(tr._replace(q=tr.q + 2.0), tr)
    with pytest.raises(ValueError, match=r"right.t must be the periodic sample times"):
        ojax.swim_simulate(tr, tr._replace(t=tr.t * 0.5))
    with pytest.raises(ValueError, match=r"left.q must be finite"):
        ojax.swim_simulate(tr._replace(q=tr.q * np.nan), tr)


def test_gait_trajectory_is_what_mjx_plays():
    path = np.array([[0.1, 0.1, 0.1], [0.5, 0.9, 0.2], [1.0, 0.3, 0.7], [0.4, 0.2, 1.1]])
    tr = ojax.gait_trajectory(path, 20, period=2.0)
    np.testing.assert_array_equal(tr.q, gait_reference(path, 20))
    np.testing.assert_allclose(tr.t, np.arange(20) * 0.1)
    np.testing.assert_allclose(tr.qd, (np.roll(tr.q, -1, 0) - tr.q) / 0.1)


def test_the_unrolled_scan_of_accelerators_is_the_same_integration(monkeypatch):
    """``run_period`` unrolls its stage scan on accelerators (``scan_unroll``): forced here on
    the CPU, one period from a moving state matches the rolled loop to rounding (float64)."""
    from ojax.swim import selfprop_dyn as dyn
    from ojax.swim.selfprop_kin import cycle_kinematics

    kin = cycle_kinematics((C1, C2), ("fourier", "fourier"), ARM, 1.0, 16)
    y0 = jnp.zeros(11).at[3:6].set(jnp.array([0.01, -0.002, 1e-4]))
    ref = dyn.run_period(y0, kin, ARM, BODY, FL, 1.0)
    monkeypatch.setattr(dyn, "SCAN_UNROLL", {"cpu": 4})
    assert dyn.scan_unroll() == 4
    got = dyn.run_period(y0, kin, ARM, BODY, FL, 1.0)
    for a, b in zip(jax.tree_util.tree_leaves(got), jax.tree_util.tree_leaves(ref), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-15)
