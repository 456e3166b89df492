"""The crawl design sweep (>= 1e6 designs), Pareto front, best designs, friction finding
and optax refinement; a thin wrapper of ``ojax sweep crawl`` (all its options pass on).

    python experiments/sweep_crawl.py --n-designs 1000000 --out results/sweep_crawl
    python experiments/sweep_crawl.py --rear printed ...   # Eqs. 15-16 as printed, to compare
    XLA_FLAGS=--xla_force_host_platform_device_count=4 python experiments/sweep_crawl.py ...

Multi-host: start one process per host with the usual JAX coordinator variables and call
``jax.distributed.initialize()`` first (``--distributed``); every process runs the same
command and seed, the sweep shards over all global devices.
"""

from __future__ import annotations

import sys

from ojax.cli.main import main as ojax_main


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if "--distributed" in argv:
        argv.remove("--distributed")
        import jax

        jax.distributed.initialize()
    return ojax_main(["sweep", "crawl", *argv])


if __name__ == "__main__":
    raise SystemExit(main())
