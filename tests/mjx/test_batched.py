"""One MJX model for a batch of designs (ojax.mjx.batched) against per-design MJCFs.

References are independent of the batched model: the MuJoCo compiler's fields of
``robot_mjcf(design)`` loaded on its own, MJX on that per-design model, and C MuJoCo's
``mj_collision`` on it. Eight random designs (arms and bodies) and the 4^3 nodes of each
design's joint grid; the batched checks of the three public entry points
(``check_contacts``, ``contact_node_mask``, ``crawl_arm_contacts``) share one compiled
function (8 designs, one chunk of 4096 rows).
"""

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

import ojax
from ojax.mjx import (
    BATCHED_FIELDS,
    CATEGORIES,
    TEMPLATE_FIELDS,
    batched_model,
    check_contacts,
    contact_node_mask,
    crawl_arm_contacts,
    model_axes,
    model_template,
    robot_mjcf,
    slide_exact,
)
from ojax.mjx.batched import mat2quat
from ojax.mjx.contact import _category_of, _distances

#: Fields of the batched model vs the MuJoCo compiler's: the MJCF prints 9 significant
#: digits (relative 5e-9 of values up to ~1.4 rad or 0.1 m), the compiler renormalizes quats.
FIELD_RTOL, FIELD_ATOL = 1e-8, 1e-10
#: Batched model vs MJX on the per-design MJCF (float64): the same computation on fields
#: that differ by the MJCF's 9 printed digits (lengths ~0.03 m -> ~1e-10 m).
SAME_MODEL_TOL = 1e-8
#: Where a paddle plate meets another arm geom, MJX computes the penetration by GJK/EPA,
#: whose result is reproducible only to its convergence: fields 1e-10 m apart moved 2 of
#: 313 such category minima by 4e-7 and 2.3e-4 m (the rest by < 2e-10 m). Such entries
#: agree in their collision flag and within this bound (m) ...
EPA_TOL = 3e-4
#: ... and all but this fraction of them within SAME_MODEL_TOL.
EPA_OUTLIERS = 0.02
#: MJX vs C MuJoCo signed distance (m) of the pairs MJX computes exactly (tests/mjx/test_mjx.py).
DIST_TOL = 2e-4
MARGIN = 0.02
N_DESIGNS, GRID = 8, 4


def _random_designs(seed=3):
    """8 feasible arm designs from the sweep's box and 8 bodies, 4 of them on very short
    legs (their arms touch the floor at rest)."""
    from ojax.sweep.config import validate_config
    from ojax.swim.arm_sweep import ARM_SWEEP_SCHEMA, sample_arm_designs

    cfg = validate_config({"n_designs": 64, "seed": seed}, ARM_SWEEP_SCHEMA)
    arms = sample_arm_designs(cfg)
    ok = []
    for i in range(64):
        try:
            jax.tree_util.tree_map(lambda x, i=i: np.asarray(x)[i], arms).validate()
            ok.append(i)
        except ValueError:
            pass
    arms = jax.tree_util.tree_map(lambda x: np.asarray(x, np.float64)[ok[:N_DESIGNS]], arms)
    rng = np.random.default_rng(seed)
    u = lambda lo, hi: rng.uniform(lo, hi, N_DESIGNS)  # noqa: E731
    # half of them so low (h + H + 2 r down to 1.4 mm) that tower 1 reaches the floor
    low = np.arange(N_DESIGNS) >= N_DESIGNS // 2
    hh = lambda lo, hi: np.where(low, u(0.0002, 0.001), u(lo, hi))  # noqa: E731
    r = lambda: np.where(low, u(0.0005, 0.0015), u(0.002, 0.007))  # noqa: E731
    crawls = ojax.CrawlDesign(
        h_f=hh(0.006, 0.02), H_f=hh(0.005, 0.015), b_f=u(0.006, 0.02), r_f=r(),
        h_r=hh(0.006, 0.02), H_r=hh(0.005, 0.015), b_r=u(0.006, 0.02), r_r=r(),
        L=u(0.03, 0.09), mass=u(0.05, 0.2), mu_toe_f=u(0.1, 0.5), mu_sole_f=u(0.1, 0.9),
        mu_toe_r=u(0.1, 0.5), mu_sole_r=u(0.1, 0.9),
    )  # fmt: skip
    return arms, crawls


def _row(tree, i):
    return jax.tree_util.tree_map(lambda x: np.asarray(x)[i], tree)


@pytest.fixture(scope="module")
def case():
    arms, crawls = _random_designs()
    models = [
        mujoco.MjModel.from_xml_string(
            robot_mjcf(_row(arms, i), _row(crawls, i), mode="full", margin=MARGIN)
        )
        for i in range(N_DESIGNS)
    ]
    q = np.stack([np.asarray(ojax.workspace(_row(arms, i), GRID).q) for i in range(N_DESIGNS)])
    return arms, crawls, models, q


@pytest.fixture(scope="module")
def batched(case):
    """The three batched entry points: one compiled function (8 designs, <= 4096 rows)."""
    arms, crawls, _, q = case
    rep = check_contacts(q, arms, crawls, margin=MARGIN)
    mask = contact_node_mask(arms, GRID, crawls, margin=MARGIN)
    touch, rest = crawl_arm_contacts(crawls, _row(arms, 0), margin=MARGIN, categories=CATEGORIES)
    return rep, mask, touch, rest


def _per_design_mjx(m, arm, q):
    """MJX on the per-design MJCF loaded on its own (contact.py's single-design kernel).

    ``_impl.geom_rbound_hfield`` (a static field, read only by height fields, of which the
    robot has none) is set to one design's so that the 8 models share one compilation.
    """
    from mujoco import mjx

    t = model_template(4, MARGIN)
    mx = mjx.put_model(m)
    mx = mx.tree_replace({"_impl.geom_rbound_hfield": t.mx._impl.geom_rbound_hfield})
    s = np.asarray(slide_exact(q, arm))
    hinge, slide = t.hinge_adr, t.slide_adr
    dist = _distances(mx, jnp.asarray(m.qpos0), jnp.asarray(q), jnp.asarray(s), jnp.asarray(hinge),
                      jnp.asarray(slide), jnp.asarray(t.category), jnp.asarray(MARGIN),
                      n_cat=len(CATEGORIES))  # fmt: skip
    return np.asarray(dist)


def _c_collision(m, arm, q):
    """Per-category min distance of C MuJoCo's mj_collision at q (every contact), and the
    same without the plate pairs that MJX computes by another method (test_mjx.py's
    ``_c_distances``), with a flag per category where one of those lies within the margin."""
    d = mujoco.MjData(m)
    for s in "LR":
        for i in range(3):
            d.qpos[m.jnt_qposadr[m.joint(f"q{i}_{s}").id]] = q[i]
            d.qpos[m.jnt_qposadr[m.joint(f"s{i}_{s}").id]] = slide_exact(q[i], arm)
    mujoco.mj_kinematics(m, d)
    mujoco.mj_collision(m, d)
    every = np.full(len(CATEGORIES), MARGIN)
    exact = np.full(len(CATEGORIES), MARGIN)
    left_out = np.zeros(len(CATEGORIES), bool)
    for c in d.contact[: d.ncon]:
        k = _category_of(m, int(c.geom1), int(c.geom2))
        if k < 0:
            continue
        every[k] = min(every[k], c.dist)
        names = m.geom(int(c.geom1)).name + m.geom(int(c.geom2)).name
        if "plate" in names and (c.dist > 0 or "floor" not in names):
            left_out[k] = True
        else:
            exact[k] = min(exact[k], c.dist)
    return np.minimum(every, MARGIN), np.minimum(exact, MARGIN), left_out


# ------------------------------------------------------------------------- fields
def test_design_fields_equal_the_compiled_per_design_models(case):
    arms, crawls, models, _ = case
    t = model_template(4, MARGIN)
    mb = batched_model(t, arms, crawls)
    for i, m in enumerate(models):
        for name in BATCHED_FIELDS:
            np.testing.assert_allclose(
                np.asarray(getattr(mb, name)[i]), getattr(m, name), rtol=FIELD_RTOL, atol=FIELD_ATOL,
                err_msg=f"design {i}: {name}",
            )  # fmt: skip
    # every mjx.Model field that a design changes is batched or declared a template field
    from mujoco import mjx

    def flat(mx):
        return {jax.tree_util.keystr(p): np.asarray(v)
                for p, v in jax.tree_util.tree_leaves_with_path(mx)}  # fmt: skip

    ref = flat(mjx.put_model(models[0]))
    changed = set()
    for m in models[1:]:
        for k, v in flat(mjx.put_model(m)).items():
            if v.shape != ref[k].shape or not np.array_equal(v, ref[k]):
                changed.add(k.lstrip("."))
    static = {k for k in changed if k.split(".")[0] in TEMPLATE_FIELDS}
    assert changed - static <= set(BATCHED_FIELDS), sorted(changed - static)
    assert {"body_pos", "geom_size", "eq_data", "jnt_range", "qpos0"} <= changed
    # the batched model holds the fields with a leading design axis, the rest as is
    assert mb.geom_size.shape == (N_DESIGNS, *t.mx.geom_size.shape)
    assert mb.body_mass is t.mx.body_mass


def test_batched_model_kinematics_vmap_equals_c_mujoco(case):
    """jax.vmap over the batched model (model_axes) = C mj_kinematics of each MJCF."""
    from mujoco import mjx

    arms, crawls, models, q = case
    t = model_template(4, MARGIN)
    mb = batched_model(t, arms, crawls)
    d0 = mjx.make_data(t.mx)
    qpos = np.stack([m.qpos0 for m in models])
    qpos[:, t.hinge_adr] = q[:, 5][:, None, :]  # one node per design, both arms
    for i in range(N_DESIGNS):
        qpos[i, t.slide_adr] = slide_exact(q[i, 5], _row(arms, i))[None, :]
    xpos = jax.jit(
        jax.vmap(
            lambda m, p: mjx.kinematics(m, d0.replace(qpos=p)).geom_xpos, in_axes=(model_axes(t), 0)
        )  # fmt: skip
    )(mb, qpos)
    for i, m in enumerate(models):
        d = mujoco.MjData(m)
        d.qpos[:] = qpos[i]
        mujoco.mj_kinematics(m, d)
        np.testing.assert_allclose(np.asarray(xpos[i]), d.geom_xpos, atol=SAME_MODEL_TOL)


def test_mat2quat_is_mujocos_on_every_branch():
    rng = np.random.default_rng(0)
    axis = rng.normal(size=(400, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    ang = np.concatenate([rng.uniform(-np.pi, np.pi, 200), np.pi - rng.uniform(0, 0.5, 200)])
    Rs = []
    for a, t in zip(axis, ang, strict=True):
        q = np.r_[np.cos(t / 2), np.sin(t / 2) * a]
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, q)
        Rs.append(R.reshape(3, 3))
    Rs = np.array(Rs)
    assert np.sum(np.trace(Rs, axis1=1, axis2=2) < 0) > 100  # the non-w branches are hit
    got = np.asarray(jax.jit(jax.vmap(mat2quat))(Rs))
    for R, g in zip(Rs, got, strict=True):
        ref = np.zeros(4)
        mujoco.mju_mat2Quat(ref, R.reshape(9))
        np.testing.assert_allclose(g, ref, atol=1e-12)  # same sign as MuJoCo's


# ------------------------------------------------------------------------ contacts
def test_batched_distances_equal_per_design_mjcf_and_c_mujoco(case, batched):
    arms, crawls, models, q = case
    rep = batched[0]
    D = np.asarray(rep.distance)
    assert D.shape == (N_DESIGNS, GRID**3, 4) and np.asarray(rep.any).shape == (N_DESIGNS, 64)
    n_hit, epa = 0, []
    for i, m in enumerate(models):
        arm = _row(arms, i)
        ref = _per_design_mjx(m, arm, q[i])
        np.testing.assert_array_equal(D[i] < 0, ref < 0)
        for k in range(GRID**3):
            every, exact, left_out = _c_collision(m, arm, q[i, k])
            # the same model (up to the MJCF's digits): equal, but for GJK/EPA's plate pairs
            err = np.abs(D[i, k] - ref[k])
            assert np.all(err[~left_out] <= SAME_MODEL_TOL), (i, k, D[i, k], ref[k])
            assert np.all(err[left_out] <= EPA_TOL), (i, k, D[i, k], ref[k])
            epa.extend(err[left_out])
            np.testing.assert_array_equal(D[i, k] < 0, every < 0)  # the collision flags agree
            np.testing.assert_allclose(D[i, k][~left_out], every[~left_out], atol=DIST_TOL)
            assert np.all(D[i, k][left_out] <= exact[left_out] + DIST_TOL)
            assert np.all(D[i, k][left_out & (every >= 0)] >= 0)
            n_hit += bool(np.any(every < 0))
    assert 0 < n_hit < N_DESIGNS * GRID**3  # both colliding and free configurations
    assert len(epa) > 50 and np.mean(np.array(epa) > SAME_MODEL_TOL) <= EPA_OUTLIERS
    # numbers below the margin in every category somewhere (the check is not vacuous)
    assert np.all(np.min(D, axis=(0, 1)) < MARGIN)


def test_batched_node_mask_is_each_designs_mask(case, batched):
    arms, crawls, models, q = case
    rep, mask, _, _ = batched
    assert mask.shape == (N_DESIGNS, GRID**3) and mask.dtype == bool
    np.testing.assert_array_equal(mask, np.asarray(rep.any))
    for i, m in enumerate(models):  # each row: the per-design MJCF's own node mask
        np.testing.assert_array_equal(mask[i], (_per_design_mjx(m, _row(arms, i), q[i]) < 0).any(1))
    assert mask.any() and not mask.all()
    with pytest.raises(ValueError, match="chunk"):
        contact_node_mask(arms, GRID, crawls, chunk=0)
    with pytest.raises(ValueError, match="q must have shape"):
        check_contacts(np.zeros((3, 2, 3)), arms)
    with pytest.raises(ValueError, match="b"):  # a design that fails validate()
        contact_node_mask(arms.replace(b=np.full(N_DESIGNS, 0.005)), GRID)


def test_crawl_rest_pose_check_is_c_mujocos(case, batched):
    """Legs vs arms at the rest pose (q = 0), one configuration per crawl design."""
    arms, crawls, _, _ = case
    _, _, touch, rest = batched
    arm = _row(arms, 0)
    assert touch.shape == (N_DESIGNS,) and rest.shape == (N_DESIGNS, 4)
    for i in range(N_DESIGNS):
        m = mujoco.MjModel.from_xml_string(robot_mjcf(arm, _row(crawls, i), margin=MARGIN))
        every, exact, left_out = _c_collision(m, arm, np.zeros(3))
        np.testing.assert_array_equal(rest[i] < 0, every < 0)
        np.testing.assert_allclose(rest[i][~left_out], every[~left_out], atol=DIST_TOL)
        assert touch[i] == bool(np.any(every < 0))
    assert touch.any() and not touch.all()  # the low bodies' arms reach the floor
    one, dist = crawl_arm_contacts(_row(crawls, 0), arm, margin=MARGIN, categories=CATEGORIES)
    assert one.shape == () and bool(one) == bool(touch[0]) and dist.shape == (4,)
    # the default counts the legs only: none of these reaches the arms at rest
    legs = np.asarray(rest)[:, CATEGORIES.index("arm_leg")] < 0
    assert not legs.any()
    with pytest.raises(ValueError, match="q_arm"):
        crawl_arm_contacts(crawls, arm, q_arm=(0.0, 1.0))


def test_crawl_sweep_marks_designs_whose_arms_touch(case):
    """``ojax sweep crawl --arm-contacts``: the mask (C MuJoCo per design) and the marking."""
    from ojax.cli.sweep import ARM_CONTACT_CATEGORIES, crawl_arm_contact_mask, mark_arm_contacts
    from ojax.crawl.dynamics import CrawlObjectives
    from ojax.crawl.experiment import CrawlExperiment
    from ojax.crawl.sweep import CrawlSweep

    _, crawls, _, _ = case
    touch = crawl_arm_contact_mask(crawls, block=8)  # the shapes of the checks above
    arm = ojax.ArmDesign()
    for i in range(N_DESIGNS):
        m = mujoco.MjModel.from_xml_string(robot_mjcf(arm, _row(crawls, i), margin=MARGIN))
        every = _c_collision(m, arm, np.zeros(3))[0]
        assert touch[i] == any(every[CATEGORIES.index(c)] < 0 for c in ARM_CONTACT_CATEGORIES)
    assert touch.any() and not touch.all()
    rng = np.random.default_rng(1)
    n = N_DESIGNS
    obj = CrawlObjectives(*(rng.uniform(0.001, 0.01, n) for _ in range(5)),
                          *(np.ones(n, bool) for _ in range(5)))  # fmt: skip
    sweep = CrawlSweep(crawls, obj, np.ones(n, bool), n, n, 1, n, 0.0, 0.0)
    res = CrawlExperiment(sweep, None, {"best": [], "n_infeasible_by_reason": {"contact": 0}})
    out = mark_arm_contacts(res, touch, top_k=n)
    o = out.sweep.objectives
    np.testing.assert_array_equal(o.feasible, ~touch)
    assert np.all(o.stride[touch] == 0) and np.all(o.stride[~touch] == obj.stride[~touch])
    assert not out.sweep.pareto[touch].any() and out.sweep.pareto.any()
    assert {row["index"] for row in out.metrics["best"]} == set(np.flatnonzero(~touch))
    assert out.metrics["arm_contacts"]["n_touching"] == int(touch.sum())
    assert out.metrics["n_infeasible_by_reason"]["arm_contact"] == int(touch.sum())
