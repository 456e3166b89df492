"""The two readings of Eqs. 15-16 (rear leg mirrored, the default, or as printed) and the
paper's no-slip anchoring of Fig. 6, against the geometric NumPy references of
``crawl_reference``."""

from functools import partial

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import ojax
from ojax.crawl import Actuation, fig6_forces
from tests.crawl import crawl_reference as ref
from tests.crawl.strategies import designs, to_design

MM = 1e-3

#: jitted once per reading (static), so the hypothesis examples reuse one compilation
_half_cycle = jax.jit(ojax.half_cycle_displacement, static_argnames="rear")


def _ends_up(theta, d):
    """Both body ends above the ground (the branch the library follows, arctan2 = Eq. 9);
    False where Eq. 12 has no root with both legs within +-90 deg of vertical (no body
    state: ``body_state``'s contract, tests/crawl/test_geometry.py)."""
    try:
        s = ref.state(theta, d, False)
    except ValueError:  # brentq: Eq. 12 keeps one sign over the bracket
        return False
    return s["vf"][1] > 0 and s["vr"][1] > 0


#: a design (hypothesis' shrunk find) without a body state at theta = 0.625 rad
NO_BODY_STATE = dict(
    h_f=0.015625, H_f=0.015625, b_f=0.01171875, r_f=0.00390625, h_r=0.0234375,
    H_r=0.01953125, b_r=0.0078125, r_r=0.00390625, L=0.0703125,
)  # fmt: skip


def test_a_design_without_a_body_state_is_not_compared():
    assert not _ends_up(0.625, NO_BODY_STATE)
    assert _ends_up(0.25, NO_BODY_STATE)
    assert not bool(ojax.body_state(jnp.float64(0.625), to_design(NO_BODY_STATE)).converged)


@settings(max_examples=12, deadline=None)
@given(d=designs, th=st.tuples(st.floats(0.05, 0.3), st.floats(0.35, 0.7)))
def test_half_cycle_matches_geometric_reference_both_readings(d, th):
    assume(all(_ends_up(t, d) for t in th))
    t0, t1 = jnp.float64(th[0]), jnp.float64(th[1])
    for rear, mirror in (("mirror", True), ("printed", False)):
        hc = _half_cycle(t0, t1, to_design(d), rear=rear)
        np.testing.assert_allclose(
            [hc.dx_1, hc.dx_2], ref.half_cycle(th[0], th[1], d, mirror), atol=1e-12
        )
    # the default is the mirror reading
    hc = _half_cycle(t0, t1, to_design(d))
    np.testing.assert_allclose(hc.dx_2, ref.half_cycle(th[0], th[1], d, True)[1], atol=1e-12)


def test_mirror_legs_are_perpendicular_to_the_body_ends():
    # the argument for the mirror reading: Eq. 14 (theta = alpha_f + beta = alpha_r - beta)
    # holds the legs perpendicular to the arc's end tangents only if the rear leg is mirrored
    d = dict(h_f=18e-3, H_f=12e-3, b_f=12e-3, r_f=5e-3, h_r=15e-3, H_r=10e-3, b_r=9e-3,
             r_r=4e-3, L=60e-3)  # fmt: skip
    for theta in (0.2, 0.5):
        front, rear_m = ref.end_tangent_dots(theta, d, True)
        _, rear_p = ref.end_tangent_dots(theta, d, False)
        assert abs(front) < 1e-14 and abs(rear_m) < 1e-14
        assert abs(rear_p) > 0.3  # printed: sin(2 alpha_r), not perpendicular


def test_symmetric_design_printed_stride_is_chord_change_mirror_is_not():
    d0 = ojax.CrawlDesign()
    d = {k: float(getattr(d0, k)) for k in ("h_f", "H_f", "b_f", "r_f", "h_r", "H_r", "b_r",
                                            "r_r", "L")}  # fmt: skip
    chord_change = 0.0
    for sign, th in ((1, 0.1), (-1, 0.5)):
        b = ref.beta_of(th, d)  # 0 for a symmetric robot
        chord_change += sign * ref.chord(th, d["L"]) * np.cos(b)
    t0, t1, dd = jnp.float64(0.1), jnp.float64(0.5), to_design(d)
    p = _half_cycle(t0, t1, dd, rear="printed")
    m = _half_cycle(t0, t1, dd, rear="mirror")
    np.testing.assert_allclose(p.dx_1 + p.dx_2, chord_change, rtol=1e-12)
    # mirror: both legs' swing adds (the halves are equal by the mirror symmetry)
    np.testing.assert_allclose(m.dx_1, p.dx_1, rtol=1e-14)  # the front terms are the same
    np.testing.assert_allclose(m.dx_2, m.dx_1, rtol=1e-12)
    assert float(m.dx_1 + m.dx_2) > 5 * chord_change > 0


def test_bad_reading_or_anchoring_names_the_argument():
    d = ojax.CrawlDesign()
    th = ojax.actuation_profile(0.1, 0.5, 4)
    calls = [
        lambda: ojax.half_cycle_displacement(0.1, 0.5, d, rear="bogus"),
        lambda: ojax.crawl_cycle(th, 0.125, d, rear="bogus"),
        lambda: ojax.crawl_objectives(d, rear="bogus"),
        lambda: ojax.run_crawl_sweep(8, chunk=8, progress=False, rear="bogus"),
        lambda: fig6_forces(mus=(0.2,), rear="bogus"),
        lambda: ojax.refine_designs(
            jax.tree_util.tree_map(lambda x: np.asarray(x)[None], d),
            ojax.SWEEP_LO,
            ojax.SWEEP_HI,
            steps=0,
            rear=True,
        ),
    ]
    for call in calls:
        with pytest.raises(ValueError, match=r"rear must be one of \('mirror', 'printed'\)"):
            call()
    with pytest.raises(ValueError, match=r"anchoring must be one of \('slip', 'no_slip'\)"):
        ojax.crawl_cycle(th, 0.125, d, anchoring="sticky")
    with pytest.raises(ValueError, match="mus must lie in"):
        fig6_forces(mus=(0.0,))


def test_mirror_stride_gradient_matches_central_differences():
    d = ojax.CrawlDesign().astype(jnp.float64).replace(h_f=jnp.float64(0.018))
    th = ojax.actuation_profile(0.1, 0.5, 4)

    @jax.jit
    def stride(dd):
        return ojax.crawl_cycle(th, 0.125, dd, rear="mirror").stride

    g = jax.grad(stride)(d)
    for f in ("h_f", "b_r", "r_r", "L", "mu_sole_r"):
        x0, e = float(getattr(d, f)), 1e-6
        hi = float(stride(d.replace(**{f: jnp.float64(x0 + e)})))
        lo = float(stride(d.replace(**{f: jnp.float64(x0 - e)})))
        np.testing.assert_allclose(getattr(g, f), (hi - lo) / (2 * e), rtol=1e-5, atol=1e-10)
    assert abs(float(g.r_r)) > 1e-3  # the rear rolling term is in the stride


def test_no_slip_cycle_jit_equals_eager_and_is_the_half_cycle_sum():
    th64 = ojax.actuation_profile(0.1, 0.5, 4)
    for dtype, tol, rear in ((jnp.float64, 1e-12, "mirror"), (jnp.float32, 2e-5, "printed")):
        d = ojax.CrawlDesign().astype(dtype).replace(h_r=dtype(0.013))
        th = th64.astype(dtype)
        fn = partial(ojax.crawl_cycle, rear=rear, anchoring="no_slip")
        with jax.disable_jit():  # op by op (crawl_cycle's core is compiled)
            eager = fn(th, 0.125, d)
        jitted = jax.jit(fn)(th, 0.125, d)
        assert eager.stride.dtype == jitted.stride.dtype == dtype
        np.testing.assert_allclose(jitted.stride, eager.stride, rtol=tol)
        np.testing.assert_allclose(jitted.F_R_rear, eager.F_R_rear, rtol=tol)
        assert np.all(np.asarray(eager.hold) == 1.0)
        # the anchored foot's offsets telescope: the stride is Eqs. 15-16's dx_1 + dx_2
        hc = ojax.half_cycle_displacement(dtype(0.1), dtype(0.5), d, rear=rear)
        np.testing.assert_allclose(eager.stride, hc.dx_1 + hc.dx_2, rtol=tol, atol=tol * 1e-2)


def test_fig6_is_the_paper_no_slip_cycle():
    a = Actuation(n_half=6)
    mus = (0.2, 0.4)
    f = fig6_forces(mus=mus, actuation=a)
    d0 = ojax.CrawlDesign()
    d = {k: float(getattr(d0, k)) for k in ("h_f", "H_f", "b_f", "r_f", "h_r", "H_r", "b_r",
                                            "r_r", "L", "mass")}  # fmt: skip
    theta = np.asarray(a.profile(), dtype=np.float64)
    for i, mu in enumerate(mus):
        r = ref.no_slip_forces(theta, a.dt, d, float(np.float32(mu)), mirror=True)
        for k in ("F_R_front", "F_R_rear", "F_F_front", "F_F_rear"):
            np.testing.assert_allclose(getattr(f, k)[i], r[k], rtol=1e-6, atol=1e-9, err_msg=k)
    # with one mu everywhere the slip model would blend both anchorings 50/50: not Fig. 6
    m = np.float32(0.4)
    dm = d0.replace(mu_toe_f=m, mu_sole_f=m, mu_toe_r=m, mu_sole_r=m)
    slip = ojax.crawl_cycle(a.profile(), a.dt, dm)
    np.testing.assert_allclose(slip.hold, 0.5, atol=1e-6)
    assert np.ptp(f.F_R_front[1]) > 2 * np.ptp(np.asarray(slip.F_R_front))
