"""Arm design sweeps: thousands of tower and paddle designs, each with its planned gait.

Designs are sampled in a box of (a, b, L_s, L_p, plate_area, joint span) for one static
polygon side count ``n``; theta_int follows each design's panel geometry
(:func:`ojax.derive_theta_int`, vectorized here). For each design the sweep computes the
workspace and the A* breaststroke (:func:`ojax.plan_gait`), batched over designs with
``vmap`` inside the chunked, sharded driver :func:`ojax.sweep.run_sweep`, and stores
finished chunks in a :class:`ojax.sweep.ChunkStore`, so an interrupted sweep resumes where
it stopped (a stored chunk is used only if it passes the store's checks). Infeasible
designs (Eq. 18 not real over the joint range, or no gait found) are masked and counted;
their objective values are 0, never NaN, so the sweep declares its outputs finite.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ojax.arm.kresling import circumradius
from ojax.design import PANEL_ANGLE, ArmDesign, Array
from ojax.sweep.config import Param
from ojax.sweep.runner import run_sweep
from ojax.sweep.store import ChunkStore
from ojax.swim.gait import plan_gait

#: Sweep box parameters (SI) and their TOML keys ``range.<name>``.
ARM_SWEEP_PARAMS = ("a", "b", "L_s", "L_p", "plate_area", "q_span")

#: Schema of an arm-sweep TOML file (see :mod:`ojax.config`).
ARM_SWEEP_SCHEMA = {
    "n_designs": Param("int", 4096, 1, 10**7, help="designs in the sweep"),
    "method": Param("str", "random", choices=("random", "grid"), help="sampling of the box"),
    "seed": Param("int", 0, 0, 2**31 - 1, help="random seed (method = random)"),
    "sides": Param("int", 4, 3, 12, help="polygon sides n (static)"),
    "grid": Param("int", 12, 3, 64, help="joint-grid points per joint for the gait"),
    "chunk": Param("int", 512, 1, 10**6, help="designs per chunk (a resume point)"),
    "range.a": Param("interval", [0.012, 0.018], 0.005, 0.05, help="polygon side (m)"),
    "range.b": Param("interval", [0.013, 0.020], 0.005, 0.05, help="panel side (m)"),
    "range.L_s": Param("interval", [0.012, 0.020], 0.002, 0.05, help="support link (m)"),
    "range.L_p": Param("interval", [0.010, 0.030], 0.002, 0.08, help="paddle link (m)"),
    "range.plate_area": Param("interval", [4e-4, 1.6e-3], 1e-5, 1e-2, help="paddle (m^2)"),
    "range.q_span": Param("interval", [0.8, 1.4], 0.1, 3.0, help="joint range [0, span] (rad)"),
}


def theta_int_batch(a, b, n: int, panel_angle: float = PANEL_ANGLE) -> np.ndarray:
    """Vectorized :func:`ojax.derive_theta_int` (NumPy, host)."""
    R = np.asarray(a) / (2.0 * math.sin(math.pi / n))
    return 2.0 * np.arcsin(np.clip(np.asarray(b) * abs(math.cos(panel_angle)) / (2.0 * R), -1, 1))


def sample_arm_designs(config: dict) -> ArmDesign:
    """The batch of designs of a validated sweep configuration (float32 leaves, (N,) / (N, 3)).

    ``method = "random"``: uniform in the box (seeded). ``"grid"``: a full factorial with
    ``ceil(N^(1/6))`` levels per parameter, truncated to N in lexicographic order.
    """
    N, n = config["n_designs"], config["sides"]
    lo = np.array([config[f"range.{p}"][0] for p in ARM_SWEEP_PARAMS])
    hi = np.array([config[f"range.{p}"][1] for p in ARM_SWEEP_PARAMS])
    if config["method"] == "random":
        u = np.random.default_rng(config["seed"]).random((N, len(lo)))
    else:
        k = max(2, math.ceil(N ** (1 / len(lo))))
        levels = np.linspace(0.0, 1.0, k)
        idx = np.stack(np.unravel_index(np.arange(N), (k,) * len(lo)), -1)
        u = levels[idx]
    x = lo + (hi - lo) * u
    a, b, L_s, L_p, plate, span = (x[:, i] for i in range(len(lo)))
    f = np.float32
    return ArmDesign(
        a=a.astype(f),
        b=b.astype(f),
        L_s=L_s.astype(f),
        L_p=L_p.astype(f),
        theta_int=theta_int_batch(a, b, n).astype(f),
        q_min=np.zeros((N, 3), f),
        q_max=np.repeat(span[:, None], 3, 1).astype(f),
        plate_area=plate.astype(f),
        n=n,
    )


def arm_design_feasible(design: ArmDesign) -> Array:
    """jit-able twin of ``ArmDesign.validate`` for one design: a bool, never an exception.

    True when every length is positive, q_min < q_max, and Eq. 18 has a positive height
    over the whole twist range theta_int + [q_min, q_max] of every joint.
    """
    lo = design.theta_int + design.q_min
    hi = design.theta_int + design.q_max
    th = jnp.maximum(jnp.abs(lo), jnp.abs(hi))
    R = circumradius(design.a, design.n)
    eq18 = design.b**2 > 4.0 * R**2 * jnp.sin(0.5 * jnp.minimum(th, jnp.pi)) ** 2
    pos = (design.a > 0) & (design.b > 0) & (design.L_s > 0) & (design.L_p > 0)
    return (
        jnp.all(eq18 & (design.q_min < design.q_max) & (hi < jnp.pi) & (lo > -jnp.pi))
        & pos
        & (design.plate_area > 0)
    )


class ArmSweepRow(NamedTuple):
    """Per-design outputs of the arm sweep (each a scalar per design)."""

    feasible: Array
    found: Array
    thrust: Array
    drag: Array
    net: Array
    stroke_dy: Array
    max_area: Array


def arm_sweep_metrics(design: ArmDesign, grid: int, fluid=None) -> ArmSweepRow:
    """Per-design outputs: feasibility, the planned gait's thrust, drag and net (m^3).

    For one design (scalar leaves; batch with ``vmap``). Values are 0 where the design is
    infeasible or no gait was found, so a batch never carries NaN.
    """

    ok = arm_design_feasible(design)
    plan = plan_gait(design, n=grid, fluid=fluid)
    found = ok & plan.found
    last = jnp.maximum(plan.thrust.length - 1, 0)
    dy = plan.thrust.position[0, 1] - plan.thrust.position[last, 1]

    def z(v):
        return jnp.where(found, v, 0.0).astype(jnp.float32)

    return ArmSweepRow(
        feasible=ok,
        found=found,
        thrust=z(plan.thrust.strength),
        drag=z(plan.drag.strength),
        net=z(plan.net_strength),
        stroke_dy=z(dy),
        max_area=z(plan.area_max),
    )


class ArmSweep(NamedTuple):
    """Result of :func:`run_arm_sweep` (NumPy arrays of leading size N)."""

    designs: ArmDesign
    rows: ArmSweepRow
    n: int
    n_feasible: int
    n_found: int
    compile_s: float
    run_s: float


def run_arm_sweep(
    config: dict, store_dir=None, progress: bool = True, mesh=None, *, overwrite: bool = False
) -> ArmSweep:
    """Sample the designs of ``config`` and evaluate :func:`arm_sweep_metrics` on all.

    Arguments:
        config: a validated configuration (:data:`ARM_SWEEP_SCHEMA`).
        store_dir: folder for finished chunks; with it the sweep is resumable (re-running
            the same configuration skips the chunks already on disk that pass the
            store's checks; a folder of another configuration is refused).
        progress: tqdm progress bar.
        mesh: device mesh (default: all local devices).
        overwrite: with ``store_dir``, delete its chunks and start afresh.

    Raises:
        ValueError: ``store_dir`` holds a sweep of another configuration (without
            ``overwrite``), or a design's outputs are not finite.
    """

    designs = sample_arm_designs(config)
    grid = config["grid"]
    store = None
    if store_dir is not None:
        n_dev = len(jax.devices()) if mesh is None else mesh.size

        def store(n_chunks, overwrite=False):
            key = {**config, "n_devices": n_dev}
            return ChunkStore(store_dir, key, n_chunks, overwrite=overwrite)

    r = run_sweep(
        lambda d: arm_sweep_metrics(d, grid),
        designs,
        chunk=config["chunk"],
        mesh=mesh,
        progress=progress,
        desc="arm sweep",
        store=store,
        batch_size=default_batch_size(),
        overwrite=overwrite and store is not None,
        finite=True,
    )
    rows = ArmSweepRow(*(np.asarray(v) for v in r.outputs))
    return ArmSweep(
        designs=designs,
        rows=rows,
        n=r.n,
        n_feasible=int(rows.feasible.sum()),
        n_found=int(rows.found.sum()),
        compile_s=r.compile_s,
        run_s=r.run_s,
    )


def default_batch_size() -> int | None:
    """Designs evaluated together per device: vmap on accelerators, one by one on CPU.

    The A* search is a data-dependent while loop; vmapped, every design runs as many
    relaxation rounds as the slowest one, which costs ~5x on CPU (measured, BENCHMARKS.md)
    but pays on a GPU, where a batch fills the device.
    """
    return 1 if jax.default_backend() == "cpu" else None


def design_values(designs: ArmDesign) -> dict:
    """Sweep parameters of a batch as a dict of (N,) NumPy arrays (SI)."""
    return {
        "a": np.asarray(designs.a),
        "b": np.asarray(designs.b),
        "L_s": np.asarray(designs.L_s),
        "L_p": np.asarray(designs.L_p),
        "plate_area": np.asarray(designs.plate_area),
        "q_span": np.asarray(designs.q_max)[:, 0],
        "theta_int": np.asarray(designs.theta_int),
    }


def best_arm_designs(result: ArmSweep, k: int = 10, key: str = "net") -> list[dict]:
    """The ``k`` found designs with the largest ``key`` (SI values), best first."""
    score = np.where(result.rows.found, getattr(result.rows, key), -np.inf)
    order = np.argsort(-score, kind="stable")[: min(k, result.n_found)]
    vals = design_values(result.designs)
    out = []
    for i in order:
        row = {"index": int(i)}
        row.update({p: float(v[i]) for p, v in vals.items()})
        row.update({m: float(getattr(result.rows, m)[i]) for m in ("thrust", "drag", "net")})
        out.append(row)
    return out


def design_at(designs: ArmDesign, i: int) -> ArmDesign:
    """Design ``i`` of a batch, with scalar leaves."""
    return jax.tree_util.tree_map(lambda x: np.asarray(x)[i], designs)
