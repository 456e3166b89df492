"""Benchmark: MJX env-steps/s of the robot and contact-check throughput (``ojax bench``).

Subject: the crawling robot of ``ojax.robot_mjcf(mode="crawl")`` (free body and 4 hinges,
nv = 10; rigid legs ending in rolling toe arcs, no ankle; 5 capsule-floor pairs = 10
contact slots), stepped by ``mjx.step`` under ``jit(vmap(lax.scan))`` with a shared
open-loop control sequence (the crawl actuation profile). Peer: C MuJoCo's
``mujoco.rollout.rollout`` on the CPU, same model, same controls, with one thread per CPU
core and with one thread.

Contact check: ``ojax.check_contacts`` (``mjx.kinematics`` + ``mjx.collision`` of the
114-pair "full" model) on B random arm configurations; peer: a Python loop over
``mujoco.mj_kinematics`` + ``mujoco.mj_collision`` (C MuJoCo, one thread).

Timings: the first call (compile + run) is reported as compile time; then the median of
``--repeats`` calls, each blocked with ``jax.block_until_ready``.

``python -m benchmarks.bench_mjx`` runs :func:`measure` standalone (``--gpu`` on an H100).
"""

from __future__ import annotations

import os
import platform
import statistics
import time


def _median_time(fn, repeats):
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def measure(
    gpu: bool = False,
    batches=None,
    steps=None,
    repeats: int = 3,
    contact_batches=None,
    peer_batches=None,
) -> dict:
    """MJX stepping and contact checks against C MuJoCo (rollout and a Python loop)."""
    import jax
    import jax.numpy as jnp
    import mujoco
    import numpy as np
    from mujoco import mjx
    from mujoco import rollout as mj_rollout

    import ojax

    backend = jax.default_backend()
    # CPU: 1024+ hung XLA:CPU's thread pool on this 2-core machine (BENCHMARKS.md, MJX)
    batches = batches or ([1, 64, 1024, 4096, 32768] if gpu else [1, 64, 256])
    steps = steps or (100 if gpu else 20)
    c_batches = (
        contact_batches
        if contact_batches is not None
        else ([512, 4096, 32768] if gpu else [512, 4096])
    )

    m = mujoco.MjModel.from_xml_string(ojax.robot_mjcf(mode="crawl", timestep=0.002))
    mx = mjx.put_model(m)
    dtype = jnp.asarray(mx.qpos0).dtype
    th = 0.1 + 0.2 * (1 - np.cos(np.linspace(0, 2 * np.pi, steps)))
    ctrl_np = np.stack([2 * th / 3, th / 3, 2 * th / 3, th / 3], axis=1)  # bend_ctrl
    ctrl = jnp.asarray(ctrl_np, dtype)

    @jax.jit
    def rollout(d, ctrl):
        def one(d):
            def step(d, u):
                d = mjx.step(mx, d.replace(ctrl=u))
                return d, None

            return jax.lax.scan(step, d, ctrl)[0]

        return jax.vmap(one)(d)

    results = {"mjx_step": [], "c_rollout": [], "contact_check": [], "c_contact_loop": []}
    rng = np.random.default_rng(0)
    for B in batches:
        d0 = mjx.make_data(mx)
        d = jax.tree_util.tree_map(lambda x, B=B: jnp.broadcast_to(x, (B,) + x.shape), d0)
        qpos = np.tile(m.qpos0, (B, 1))
        qpos[:, 2] += 1e-4 * rng.random(B)  # distinct initial states
        d = d.replace(qpos=jnp.asarray(qpos, dtype))
        t0 = time.perf_counter()
        out = jax.block_until_ready(rollout(d, ctrl))
        compile_s = time.perf_counter() - t0
        ok = bool(np.all(np.isfinite(np.asarray(out.qpos))))
        t = _median_time(lambda d=d: jax.block_until_ready(rollout(d, ctrl)), repeats)
        rate = B * steps / t
        results["mjx_step"].append(
            dict(
                batch=B,
                steps=steps,
                seconds=t,
                env_steps_per_s=rate,
                compile_s=compile_s,
                finite=ok,
            )  # fmt: skip
        )
        print(
            f"MJX   batch {B:6d}: {rate:12.0f} env-steps/s  (compile+first {compile_s:.1f} s)",
            flush=True,
        )

    # peer: C MuJoCo rollout (threads = cores, and 1 thread), same model and controls
    nstate = mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    d_c = mujoco.MjData(m)
    s0 = np.empty(nstate)
    mujoco.mj_getState(m, d_c, s0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    ncpu = os.cpu_count() or 1
    c_sizes = peer_batches or [b for b in batches if b <= 4096]
    for B in c_sizes:
        init = np.tile(s0, (B, 1))
        ctrl_c = np.broadcast_to(ctrl_np, (B, steps, m.nu)).copy()
        for nthread in sorted({1, ncpu}):
            datas = [mujoco.MjData(m) for _ in range(nthread)]
            mj_rollout.rollout(m, datas, init[:1], ctrl_c[:1])  # warm-up
            t = _median_time(
                lambda datas=datas, init=init, ctrl_c=ctrl_c: mj_rollout.rollout(
                    m, datas, init, ctrl_c
                ),
                repeats,
            )
            rate = B * steps / t
            results["c_rollout"].append(
                dict(batch=B, steps=steps, threads=nthread, seconds=t, env_steps_per_s=rate)
            )
            print(f"C     batch {B:6d}, {nthread:2d} threads: {rate:12.0f} env-steps/s", flush=True)

    # contact check throughput
    arm = ojax.ArmDesign()
    for B in c_batches:
        q = rng.uniform(0.0, 1.2, (B, 3))
        t0 = time.perf_counter()
        jax.block_until_ready(ojax.check_contacts(q, arm).distance)
        compile_s = time.perf_counter() - t0
        t = _median_time(
            lambda q=q: jax.block_until_ready(ojax.check_contacts(q, arm).distance), repeats
        )
        results["contact_check"].append(
            dict(batch=B, seconds=t, configs_per_s=B / t, compile_s=compile_s)
        )
        print(
            f"check batch {B:6d}: {B / t:12.0f} configurations/s (compile+first {compile_s:.1f} s)"
        )
    if c_batches:  # the C peer of the contact check
        mf = mujoco.MjModel.from_xml_string(ojax.robot_mjcf(mode="full", margin=0.02))
        df = mujoco.MjData(mf)
        hinge = [mf.jnt_qposadr[mf.joint(f"q{i}_{s}").id] for s in "LR" for i in range(3)]
        slide = [mf.jnt_qposadr[mf.joint(f"s{i}_{s}").id] for s in "LR" for i in range(3)]
        nC = 2000
        q = rng.uniform(0.0, 1.2, (nC, 3))
        H = np.asarray(ojax.tower_height(arm.theta_int + q, arm)) - float(
            ojax.tower_height(arm.theta_int, arm)
        )

        def c_loop():
            for k in range(nC):  # bounded
                df.qpos[hinge] = np.tile(q[k], 2)
                df.qpos[slide] = np.tile(H[k], 2)
                mujoco.mj_kinematics(mf, df)
                mujoco.mj_collision(mf, df)

        t = _median_time(c_loop, repeats)
        results["c_contact_loop"].append(dict(batch=nC, seconds=t, configs_per_s=nC / t, threads=1))
        print(f"C contact loop: {nC / t:12.0f} configurations/s (1 thread)")

    dev = jax.devices()[0]
    results["meta"] = dict(
        backend=backend,
        device=str(getattr(dev, "device_kind", dev)),
        dtype=str(dtype),
        cpu_count=ncpu,
        machine=platform.machine(),
        processor=platform.processor(),
        python=platform.python_version(),
        jax=jax.__version__,
        mujoco=mujoco.__version__,
        model="ojax.robot_mjcf(mode='crawl', timestep=0.002)",
        nv=m.nv,
        npair=m.npair,
        steps_per_call=steps,
        repeats=repeats,
    )
    return results


def run(quick: bool = False, gpu: bool = False) -> list[dict]:
    """Rows for ``ojax bench``: env-steps/s vs ``mujoco.rollout``; contact checks vs a C loop."""
    if quick:
        # a smoke run: one MJX compilation; the contact check only in full runs
        return rows(measure(gpu, [1024] if gpu else [64], 10, 2, [], [64]))
    return rows(measure(gpu))


def rows(res: dict) -> list[dict]:
    """Suite rows from a :func:`measure` record (also from a saved JSON of one)."""
    from benchmarks._util import row

    out = []
    c = {(r["batch"], r["threads"]): r for r in res["c_rollout"]}
    for r in res["mjx_step"]:
        B = r["batch"]
        peer = max((v for k, v in c.items() if k[0] == min(B, 4096)),
                   key=lambda v: v["threads"], default=None)  # fmt: skip
        out.append(
            row("mjx", f"batch {B}, {r['steps']} steps", "env-steps/s", r["env_steps_per_s"],
                None if peer is None else f"C mujoco.rollout, batch {peer['batch']}, "
                f"{peer['threads']} threads", None if peer is None else peer["env_steps_per_s"],
                compile_s=r["compile_s"], notes="" if r["finite"] else "non-finite state!")
        )  # fmt: skip
    loop = res["c_contact_loop"][0]["configs_per_s"] if res["contact_check"] else None
    for r in res["contact_check"]:
        out.append(
            row("mjx_contacts", f"batch {r['batch']}", "configurations/s", r["configs_per_s"],
                "C mj_kinematics + mj_collision loop (1 thread)", loop, compile_s=r["compile_s"])
        )  # fmt: skip
    return out
