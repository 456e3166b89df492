"""Benchmark: contact checks of every design of an arm sweep on one batched MJX model.

Two measurements, each with its peer in the same run:

* **Contact part** (configurations/s): ``ojax.contact_node_mask`` of B designs x n^3 grid
  nodes on the batched MJX model (:mod:`ojax.mjx.batched`, one compilation for all
  designs) against the one-MJCF-per-design loop (``contact_node_mask`` of one design at a
  time: its own MJCF, its own MJX compilation, then the check), timed on a sample of
  designs. The loop's rate counts its compilations (what each design costs it); the notes
  give its rate without them. The batched rate is the run after its compilation (given
  apart).
* **Sweep end to end** (s): ``ojax.run_arm_sweep`` with contacts (every design's gait
  planned around its own contacts), sampling, compilation and run, against the
  per-design loop of the same work (per design: ``contact_node_mask`` on its MJCF, then
  ``ojax.plan_gait`` on the node mask), timed on the sample and scaled to all designs;
  the sweep without contacts for reference.

Sizes: CPU 64 designs, grid 8^3 (the loop on 2 designs); ``gpu``: 4096 designs, grid
12^3 (the loop on 2 designs). ``python -m benchmarks.bench_contacts`` runs it standalone
with any size (``--designs``, ``--grid``, ``--loop``).
"""

from __future__ import annotations

import time

import jax
import numpy as np

from benchmarks._util import row

#: (designs, grid, loop sample) per size.
SIZES = {"quick": (8, 4, 1), "cpu": (64, 8, 2), "gpu": (4096, 12, 2)}
#: Configurations per MJX batch of the batched contact check on an accelerator.
GPU_CHUNK = 1 << 16


def _designs(n_designs: int, grid: int, contacts: bool = True):
    from ojax import ARM_SWEEP_SCHEMA, sample_arm_designs, validate_config

    cfg = validate_config(
        {"n_designs": n_designs, "grid": grid, "chunk": n_designs, "seed": 1, "contacts": contacts},
        ARM_SWEEP_SCHEMA,
    )
    return cfg, sample_arm_designs(cfg)


def _feasible(designs):
    from ojax.swim.arm_sweep import design_at

    ok = []
    for i in range(int(np.shape(designs.a)[0])):
        try:
            design_at(designs, i).validate()
            ok.append(i)
        except ValueError:
            pass
    return jax.tree_util.tree_map(lambda x: np.asarray(x)[ok], designs)


def contact_part(n_designs: int, grid: int, n_loop: int, chunk: int | None = None) -> dict:
    """Batched contact masks of every node of every design vs the per-design MJCF loop."""
    import ojax
    from ojax.swim.arm_sweep import design_at

    chunk = chunk or (GPU_CHUNK if jax.default_backend() != "cpu" else 4096)
    _, designs = _designs(n_designs, grid)
    designs = _feasible(designs)
    B = int(np.shape(designs.a)[0])
    configs = B * grid**3
    t0 = time.perf_counter()
    first = ojax.contact_node_mask(designs, grid, chunk=chunk)
    compile_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    again = ojax.contact_node_mask(designs, grid, chunk=chunk)
    run_s = time.perf_counter() - t0
    assert np.array_equal(first, again)
    loop_s, loop_run_s, agree = 0.0, 0.0, True
    for i in range(n_loop):
        d = design_at(designs, i)
        t0 = time.perf_counter()
        m = ojax.contact_node_mask(d, grid)  # its MJCF, its compilation, its check
        loop_s += time.perf_counter() - t0
        t0 = time.perf_counter()
        m2 = ojax.contact_node_mask(d, grid)  # compiled: the check alone
        loop_run_s += time.perf_counter() - t0
        agree &= bool(np.array_equal(m, m2)) and int(np.sum(m != first[i])) <= 1
    return dict(designs=B, grid=grid, configs=configs, batched_s=run_s,
                batched_compile_s=compile_s - run_s, loop_designs=n_loop,
                loop_s_per_design=loop_s / n_loop, loop_run_s_per_design=loop_run_s / n_loop,
                masks_agree=agree, colliding_fraction=float(first.mean()))  # fmt: skip


def sweep(n_designs: int, grid: int, n_loop: int) -> dict:
    """``run_arm_sweep`` with and without contacts, end to end, vs the per-design loop."""
    import ojax
    from ojax.swim.arm_sweep import design_at

    out = {}
    for contacts in (True, False):
        t0 = time.perf_counter()
        cfg, _ = _designs(n_designs, grid, contacts)
        r = ojax.run_arm_sweep(cfg, progress=False)
        out["contacts" if contacts else "plain"] = dict(
            wall_s=time.perf_counter() - t0, compile_s=r.compile_s, run_s=r.run_s,
            found=int(r.n_found),
        )  # fmt: skip
    _, designs = _designs(n_designs, grid)
    designs = _feasible(designs)
    n_feasible = int(np.shape(designs.a)[0])
    loop = []
    for i in range(n_loop, 2 * n_loop):  # not the designs of contact_part: nothing cached
        d = design_at(designs, i)
        t0 = time.perf_counter()
        mask = ojax.contact_node_mask(d, grid)
        plan = ojax.plan_gait(d, n=grid, node_mask=~mask)
        jax.block_until_ready(plan.net_strength)
        loop.append(time.perf_counter() - t0)
    # the first design also compiles plan_gait (once for all designs): counted once; the
    # loop handles the feasible designs (an infeasible one fails its validate() at once)
    each = float(np.mean(loop[1:] if n_loop > 1 else loop))
    out["loop"] = dict(designs=n_loop, s_per_design=each, first_s=loop[0], n_feasible=n_feasible,
                       extrapolated_s=loop[0] + (n_feasible - 1) * each)  # fmt: skip
    return out


def measure(n_designs: int, grid: int, n_loop: int) -> dict:
    """Both measurements at one size (see the module docstring)."""
    import ojax.mjx  # noqa: F401  (imports mujoco.mjx before the clocks start)

    return {"n_designs": n_designs, "contact_part": contact_part(n_designs, grid, n_loop),
            "sweep": sweep(n_designs, grid, n_loop)}  # fmt: skip


def rows(res: dict) -> list[dict]:
    c, s = res["contact_part"], res["sweep"]
    batched = c["configs"] / c["batched_s"]
    per = c["grid"] ** 3
    loop = per / c["loop_s_per_design"]
    case = f"{c['designs']} feasible designs x {c['grid']}^3 nodes"
    out = [
        row("contacts", case, "configurations/s", batched,
            f"one MJCF per design (build, compile, check), {c['loop_designs']} designs", loop,
            compile_s=c["batched_compile_s"],
            notes=f"loop without its compilations {per / c['loop_run_s_per_design']:.3g}/s; "
                  f"{c['colliding_fraction']:.0%} of nodes collide; masks agree: "
                  f"{c['masks_agree']}"),
    ]  # fmt: skip
    sc, sp, lp = s["contacts"], s["plain"], s["loop"]
    out.append(
        row("contacts", f"arm sweep with contacts, {res['n_designs']} designs, grid {c['grid']}^3",
            "s end to end", sc["wall_s"],
            f"per-design loop (MJCF mask + plan_gait), {lp['designs']} designs scaled to "
            f"{lp['n_feasible']}",
            lp["extrapolated_s"], higher_is_better=False, compile_s=sc["compile_s"],
            notes=f"run {sc['run_s']:.2f} s, {sc['found']} contact-free gaits; without contacts "
                  f"{sp['wall_s']:.1f} s (compile {sp['compile_s']:.1f} s, {sp['found']} gaits)")
    )  # fmt: skip
    return out


def run(quick: bool = False, gpu: bool = False) -> list[dict]:
    """Rows for ``ojax bench``: quick 8 designs x 4^3, CPU 64 x 8^3, ``gpu`` 4096 x 12^3."""
    size = "quick" if quick else ("gpu" if gpu else "cpu")
    n_designs, grid, n_loop = SIZES[size]
    return rows(measure(n_designs, grid, n_loop))
