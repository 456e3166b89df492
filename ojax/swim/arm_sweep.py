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

With contacts (``contacts = true``, the default of ``ojax sweep arm``) every design's gait
avoids its own contacts: the MJX contact check of every node of the design's joint grid
on one batched MJX model (:func:`ojax.mjx.node_distances`, inside the same jitted
per-design function) gives its node mask, and the gait is planned on the allowed nodes
(:func:`arm_sweep_contact_metrics`). A design whose plain gait starts or ends on a
colliding node is masked infeasible (the breaststroke's end points are the workspace's
extremes); the plain gait is planned too, so the sweep reports what the mask changed.
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ojax.arm.kresling import circumradius
from ojax.design import PANEL_ANGLE, ArmDesign, Array, CrawlDesign
from ojax.mjx import CATEGORIES, ModelTemplate, model_template, node_distances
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
    "contacts": Param("bool", True, help="plan every gait around its design's MJX contacts"),
}
#: Contact model of a sweep with contacts: pair margin (m) and the clearance (m) below
#: which a node collides (every category of ``CATEGORIES`` counts).
CONTACT_MARGIN = 0.02
CONTACT_CLEARANCE = 0.0
#: Configurations per MJX batch in flight on a device (bounds the contact check's memory):
#: CPU, accelerators.
CONTACT_BUDGET = {"cpu": 4096, "other": 1 << 17}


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


class ArmContactRow(NamedTuple):
    """Per-design contact outputs of a sweep with contacts (scalars per design, but for
    ``node_bits`` and ``min_distance``).

    Attributes:
        contact_nodes: int32, colliding nodes of the design's joint grid.
        start_goal_contact: bool, the plain gait's start or goal node collides: the design
            is masked infeasible (``found`` False).
        found_plain: bool, the gait planned without the contact mask was found.
        net_plain: its net strength (m^3); 0 where not found.
        changed: bool, the contact mask changed the gait: the plain gait was found and
            visits a colliding node.
        min_distance: (4,) smallest signed distance per category of
            :data:`~ojax.mjx.mjcf.CATEGORIES` along the planned (contact-free) cycle (m),
            clipped to the margin; the margin where no gait was found.
        node_bits: (ceil(grid^3 / 8),) uint8, the colliding nodes bit-packed in flat node
            order (:func:`contact_node_masks` unpacks them): the node mask that the gait
            was planned around, so that it can be planned again without MJX.
    """

    contact_nodes: Array
    start_goal_contact: Array
    found_plain: Array
    net_plain: Array
    changed: Array
    min_distance: Array
    node_bits: Array


def contact_node_masks(contact: ArmContactRow, grid: int) -> np.ndarray:
    """The colliding nodes (B, grid^3) bool of a sweep's designs, from ``node_bits``.

    Arguments:
        contact: :attr:`ArmSweep.contact` (or its rows of some designs), ``node_bits``
            (B, ceil(grid^3 / 8)).
        grid: the sweep's joint-grid points per joint.

    Returns:
        NumPy bool (B, grid^3): True where the node collides (``~`` of it is the
        ``node_mask`` of :func:`ojax.plan_gait`).

    Raises:
        ValueError: ``grid`` is not an integer >= 2 or not the sweep's grid.
    """
    bits = np.asarray(contact.node_bits, np.uint8)
    if isinstance(grid, bool) or not isinstance(grid, int | np.integer) or grid < 2:
        raise ValueError(f"grid (points per joint) must be an integer >= 2, got {grid!r}")
    if bits.shape[-1] != -(-(grid**3) // 8):
        raise ValueError(
            f"grid = {grid} needs {-(-(grid**3) // 8)} bytes of node_bits per design, the "
            f"sweep's rows have {bits.shape[-1]}: give the sweep's own grid"
        )
    return np.unpackbits(bits, axis=-1, count=grid**3).astype(bool)


def _row(ok, plan, found) -> ArmSweepRow:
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


def arm_sweep_metrics(design: ArmDesign, grid: int, fluid=None) -> ArmSweepRow:
    """Per-design outputs: feasibility, the planned gait's thrust, drag and net (m^3).

    For one design (scalar leaves; batch with ``vmap``). Values are 0 where the design is
    infeasible or no gait was found, so a batch never carries NaN.
    """

    ok = arm_design_feasible(design)
    plan = plan_gait(design, n=grid, fluid=fluid)
    return _row(ok, plan, ok & plan.found)


def arm_sweep_contact_metrics(
    design: ArmDesign,
    grid: int,
    template: ModelTemplate,
    body: CrawlDesign | None = None,
    fluid=None,
    block: int | None = None,
    clearance: float = CONTACT_CLEARANCE,
) -> tuple[ArmSweepRow, ArmContactRow]:
    """Per-design outputs of a sweep with contacts: the contact-free gait and what changed.

    One design (scalar leaves; batch with ``vmap``), traceable. Every node of the
    design's ``grid^3`` joint grid is checked on the batched MJX model
    (:func:`ojax.mjx.node_distances`, ``block`` configurations at a time); a node
    collides where a category's distance is ``< clearance`` or not finite. The plain and
    the contact-avoiding gait are planned by one :func:`ojax.plan_gait` (a ``lax.map``
    over the two node masks). The row's gait is the contact-avoiding one; it counts as
    found only if the plain gait's start and goal are free (else the design is masked
    infeasible, ``start_goal_contact``). Never NaN: 0 (or the margin) where masked.

    Arguments:
        design: :class:`~ojax.ArmDesign` (scalar leaves).
        grid: joint-grid points per joint (static).
        template: :func:`ojax.mjx.model_template` of ``design.n`` sides.
        body: :class:`~ojax.CrawlDesign` of the body and legs; default ``CrawlDesign()``.
        fluid: :class:`~ojax.Fluid`; default water.
        block: configurations per MJX batch (static); default all ``grid^3``.
        clearance: collision threshold (m), in [0, margin].

    Returns:
        ``(ArmSweepRow, ArmContactRow)``.
    """
    ok = arm_design_feasible(design)
    dist = node_distances(template, design, body, grid, block)  # (grid^3, 4)
    hit = ok & jnp.any(~(dist >= clearance), axis=1)  # NaN counts as a contact
    masks = jnp.stack([jnp.ones_like(hit), ~hit])
    both = jax.lax.map(lambda m: plan_gait(design, n=grid, fluid=fluid, node_mask=m), masks)
    plain = jax.tree_util.tree_map(lambda x: x[0], both)
    plan = jax.tree_util.tree_map(lambda x: x[1], both)
    ends = jnp.stack([plain.start, plain.goal])
    start_goal = jnp.any((ends >= 0) & hit[jnp.maximum(ends, 0)])
    found = ok & plan.found & ~start_goal
    found_plain = ok & plain.found
    rows = jnp.arange(plain.cycle.node.shape[0])
    visits = rows < plain.cycle.length
    changed = found_plain & jnp.any(visits & hit[plain.cycle.node])
    on_cycle = (rows < plan.cycle.length)[:, None]
    margin = jnp.asarray(template.margin, dist.dtype)
    d_cycle = jnp.min(jnp.where(on_cycle, dist[plan.cycle.node], margin), axis=0)
    contact = ArmContactRow(
        contact_nodes=jnp.sum(hit).astype(jnp.int32),
        start_goal_contact=ok & start_goal,
        found_plain=found_plain,
        net_plain=jnp.where(found_plain, plain.net_strength, 0.0).astype(jnp.float32),
        changed=changed,
        min_distance=jnp.where(found, d_cycle, margin).astype(jnp.float32),
        node_bits=jnp.packbits(hit),
    )
    return _row(ok, plan, found), contact


def contact_block(grid: int, in_flight: int, backend: str | None = None) -> int:
    """Configurations per MJX batch of one design when ``in_flight`` designs run together.

    :data:`CONTACT_BUDGET` configurations per device in all (CPU or accelerator), at
    least 1, at most ``grid^3``.
    """
    backend = jax.default_backend() if backend is None else backend
    budget = CONTACT_BUDGET["cpu" if backend == "cpu" else "other"]
    return int(max(1, min(grid**3, budget // max(1, in_flight))))


class ArmSweep(NamedTuple):
    """Result of :func:`run_arm_sweep` (NumPy arrays of leading size N).

    ``rows`` are the contact-avoiding gaits when ``contact`` is not None (a sweep with
    contacts), the plain gaits otherwise.
    """

    designs: ArmDesign
    rows: ArmSweepRow
    n: int
    n_feasible: int
    n_found: int
    compile_s: float
    run_s: float
    contact: ArmContactRow | None = None


@functools.lru_cache(maxsize=16)
def _design_fn(grid: int, sides: int | None = None, block: int | None = None):
    """The per-design function of a sweep: :func:`arm_sweep_metrics` (``sides`` None), else
    :func:`arm_sweep_contact_metrics` on the ``sides``-gon template. One function object per
    setting, so that another sweep of the same setting reuses its compiled program."""
    if sides is None:
        return lambda d: arm_sweep_metrics(d, grid)
    body = CrawlDesign()

    def fn(d):
        # the MJX template is built when first traced, after the store took the folder
        # (a refused folder imports no MJX), with concrete arrays
        with jax.ensure_compile_time_eval():
            template = model_template(sides, CONTACT_MARGIN)
        return arm_sweep_contact_metrics(d, grid, template, body, block=block)

    return fn


def run_arm_sweep(
    config: dict, store_dir=None, progress: bool = True, mesh=None, *, overwrite: bool = False
) -> ArmSweep:
    """Sample the designs of ``config`` and evaluate :func:`arm_sweep_metrics` on all
    (with ``config["contacts"]``: :func:`arm_sweep_contact_metrics`, the body and legs of
    ``CrawlDesign()``, :data:`CONTACT_MARGIN` and :data:`CONTACT_CLEARANCE`).

    Arguments:
        config: a validated configuration (:data:`ARM_SWEEP_SCHEMA`).
        store_dir: folder for finished chunks; with it the sweep is resumable (re-running
            the same configuration skips the chunks already on disk that pass the
            store's checks; a folder of another configuration is refused). The store's
            key is the configuration (``contacts`` included), the device count and, with
            contacts, the contact model's margin, clearance, categories and MJX block.
        progress: tqdm progress bar.
        mesh: device mesh (default: all local devices).
        overwrite: with ``store_dir``, delete its chunks and start afresh.

    Raises:
        ValueError: ``store_dir`` holds a sweep of another configuration (without
            ``overwrite``), or a design's outputs are not finite.
    """

    designs = sample_arm_designs(config)
    grid = config["grid"]
    contacts = config.get("contacts", False)
    n_dev = len(jax.devices()) if mesh is None else mesh.size
    batch_size = default_batch_size()
    fn = _design_fn(grid)  # the plain gaits
    key = {**config, "n_devices": n_dev}
    if contacts:
        chunk = -(-min(config["chunk"], config["n_designs"]) // n_dev) * n_dev
        block = contact_block(grid, batch_size or chunk // n_dev)
        fn = _design_fn(grid, config["sides"], block)
        # the contact model belongs to the configuration (the block to the computation)
        key.update(contact_margin=CONTACT_MARGIN, contact_clearance=CONTACT_CLEARANCE,
                   contact_block=block, contact_categories=list(CATEGORIES),
                   contact_fields=list(ArmContactRow._fields))  # fmt: skip
    store = None
    if store_dir is not None:

        def store(n_chunks, overwrite=False):
            return ChunkStore(store_dir, key, n_chunks, overwrite=overwrite)

    r = run_sweep(
        fn,
        designs,
        chunk=config["chunk"],
        mesh=mesh,
        progress=progress,
        desc="arm sweep",
        store=store,
        batch_size=batch_size,
        overwrite=overwrite and store is not None,
        finite=True,
    )
    out = r.outputs if contacts else (r.outputs, None)
    rows = ArmSweepRow(*(np.asarray(v) for v in out[0]))
    contact = None if out[1] is None else ArmContactRow(*(np.asarray(v) for v in out[1]))
    return ArmSweep(
        designs=designs,
        rows=rows,
        n=r.n,
        n_feasible=int(rows.feasible.sum()),
        n_found=int(rows.found.sum()),
        compile_s=r.compile_s,
        run_s=r.run_s,
        contact=contact,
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
    """The ``k`` found designs with the largest ``key`` (SI values), best first.

    With contacts (``result.contact``) only contact-free gaits are found, and each row
    gains ``contact_free`` (True) and ``min_distance_m`` (per category, along its cycle).
    """
    score = np.where(result.rows.found, getattr(result.rows, key), -np.inf)
    order = np.argsort(-score, kind="stable")[: min(k, result.n_found)]
    vals = design_values(result.designs)
    out = []
    for i in order:
        row = {"index": int(i)}
        row.update({p: float(v[i]) for p, v in vals.items()})
        row.update({m: float(getattr(result.rows, m)[i]) for m in ("thrust", "drag", "net")})
        if result.contact is not None:
            dist = result.contact.min_distance[i]
            row["contact_free"] = bool(np.all(dist >= CONTACT_CLEARANCE))
            row["min_distance_m"] = {c: float(v) for c, v in zip(CATEGORIES, dist, strict=True)}
        out.append(row)
    return out


def contact_summary(result: ArmSweep) -> dict | None:
    """What the contact masks of a sweep with contacts changed (None without contacts).

    Returns:
        dict: ``n_with_contact_nodes`` (designs with a colliding grid node),
        ``n_start_goal_contact`` (masked infeasible: the plain gait's start or goal
        collides), ``n_changed`` (plain gait found and visiting a colliding node),
        ``n_changed_lost`` (of those, no contact-free gait), ``n_changed_kept`` (a
        contact-free gait found), and over the kept ones the net strength before and after
        (``net_plain_m3``, ``net_m3``: sums) and the relative change ``net / net_plain - 1``
        (``net_change_median``, ``net_change_min``, ``net_change_max``; None when no
        design was kept); ``n_found_plain`` and ``n_found`` (gaits without and with the
        mask).
    """
    c = result.contact
    if c is None:
        return None
    rows = result.rows
    kept = c.changed & rows.found
    rel = None
    if kept.any():
        base = c.net_plain[kept].astype(np.float64)
        rel = rows.net[kept].astype(np.float64) / np.where(base != 0, base, np.nan) - 1.0
        rel = rel[np.isfinite(rel)]
    stat = lambda f: float(f(rel)) if rel is not None and rel.size else None  # noqa: E731
    return {
        "n_with_contact_nodes": int(np.sum(c.contact_nodes > 0)),
        "n_start_goal_contact": int(np.sum(c.start_goal_contact)),
        "n_changed": int(np.sum(c.changed)),
        "n_changed_lost": int(np.sum(c.changed & ~rows.found)),
        "n_changed_kept": int(np.sum(kept)),
        "net_plain_m3": float(np.sum(c.net_plain[kept], dtype=np.float64)),
        "net_m3": float(np.sum(rows.net[kept], dtype=np.float64)),
        "net_change_median": stat(np.median),
        "net_change_min": stat(np.min),
        "net_change_max": stat(np.max),
        "n_found_plain": int(np.sum(c.found_plain)),
        "n_found": int(np.sum(rows.found)),
    }


def design_at(designs: ArmDesign, i: int) -> ArmDesign:
    """Design ``i`` of a batch, with scalar leaves."""
    return jax.tree_util.tree_map(lambda x: np.asarray(x)[i], designs)
