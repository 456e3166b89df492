"""``ojax robot``: the MuJoCo model of the whole robot (MJCF, contact checks, rollouts).

Examples::

    ojax robot --mjcf robot.xml              # the MJCF of the default designs
    ojax robot --mjcf swim.xml --mode swim
    ojax robot --contacts 16                 # colliding workspace nodes, A* gait check
    ojax robot --crawl --out results/robot   # stride vs toe/sole friction (MJX)
    ojax robot --swim --out results/robot    # forward speed of the A* / optimized gaits
"""

from __future__ import annotations

import json
from pathlib import Path

from ojax.design import ArmDesign, CrawlDesign
from ojax.mjx.mjcf import MODES, robot_mjcf


def _write_mjcf(path: Path, mode: str) -> dict:
    import mujoco

    from ojax.sweep.store import save_text_atomic

    xml = robot_mjcf(ArmDesign(), CrawlDesign(), mode=mode)
    m = mujoco.MjModel.from_xml_string(xml)  # fail here rather than in the viewer
    save_text_atomic(Path(path), xml)
    info = dict(
        path=str(path), mode=mode, nbody=m.nbody, njnt=m.njnt, ngeom=m.ngeom,
        npair=m.npair, neq=m.neq, nu=m.nu, mass_kg=float(m.body_subtreemass[0]),
    )  # fmt: skip
    print(f"wrote {path}: " + ", ".join(f"{k}={v}" for k, v in info.items() if k != "path"))
    print("view it with: python -m mujoco.viewer --mjcf " + str(path))
    return info


def _run(args) -> int:
    from ojax.cli import studies

    did = False
    if args.mjcf:
        _write_mjcf(Path(args.mjcf), args.mode)
        did = True
    if args.contacts is not None:
        if not 2 <= args.contacts <= 64:
            raise ValueError(
                f"--contacts (grid points per joint) must be in [2, 64], got {args.contacts}"
            )
        print(json.dumps(studies.contact_study(n=args.contacts), indent=2))
        did = True
    if args.crawl:
        res = studies.crawl_study(Path(args.out), quick=args.quick)
        print((Path(args.out) / "crawl_stride.md").read_text())
        print(f"wrote {res['figure']}")
        did = True
    if args.swim:
        res = studies.swim_study(Path(args.out), quick=args.quick)
        print((Path(args.out) / "swim_speed.md").read_text())
        print(f"wrote {res['figure']}")
        did = True
    if not did:
        raise ValueError("nothing to do: give --mjcf PATH, --contacts N, --crawl or --swim")
    return 0


def register(sub) -> None:
    p = sub.add_parser("robot", help="MuJoCo/MJX model of the robot: MJCF, contacts, rollouts")
    p.add_argument("--mjcf", metavar="PATH", help="write the robot's MJCF (XML) to PATH")
    p.add_argument("--mode", choices=MODES, default="full", help="MJCF mode (default full)")
    p.add_argument("--contacts", type=int, metavar="N", help="contact check of the n^3 grid")
    p.add_argument("--crawl", action="store_true", help="crawl rollouts vs friction (MJX)")
    p.add_argument("--swim", action="store_true", help="swimming rollouts per gait (MJX)")
    p.add_argument("--out", default="results/robot", help="output folder of --crawl/--swim")
    p.add_argument("--quick", action="store_true", help="smaller grids and fewer cycles")
    p.set_defaults(func=_run)


def reproduce(out_dir: Path, quick: bool = False) -> dict:
    """MJCF, contact check of the A* gait, crawl and swim studies into ``out_dir``."""
    from ojax.cli import studies

    out_dir = Path(out_dir)
    return {
        "mjcf": _write_mjcf(out_dir / "robot.xml", "full"),
        "contacts": studies.contact_study(n=8 if quick else 16),
        "crawl": studies.crawl_study(out_dir, quick=quick),
        "swim": studies.swim_study(out_dir, quick=quick),
    }
