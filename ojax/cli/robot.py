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

from ojax.cli._args import int_range, out_dir, out_file
from ojax.cli._io import note, quiet_mjx

PROG = "ojax robot"
#: The MJCF modes (``ojax.mjx.mjcf.MODES``; a test checks).
MODES = ("full", "crawl", "swim")


def _write_mjcf(path: Path, mode: str) -> dict:
    import mujoco

    from ojax.design import ArmDesign, CrawlDesign
    from ojax.mjx.mjcf import robot_mjcf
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
    if not (args.mjcf or args.contacts is not None or args.crawl or args.swim):
        raise ValueError("nothing to do: give --mjcf PATH, --contacts N, --crawl or --swim")
    if args.mjcf:
        _write_mjcf(Path(args.mjcf), args.mode)
    if args.contacts is not None or args.crawl or args.swim:
        quiet_mjx()
        from ojax.cli import studies
    if args.contacts is not None:
        note(PROG, f"MJX contact check of the {args.contacts}^3 joint grid and the A* gait ...")
        print(json.dumps(studies.contact_study(n=args.contacts), indent=2))
    if args.crawl:
        note(PROG, "MJX crawl rollouts over the toe x sole friction grid ...")
        res = studies.crawl_study(Path(args.out), quick=args.quick)
        print((Path(args.out) / "crawl_stride.md").read_text())
        print(f"wrote {res['figure']}")
    if args.swim:
        note(PROG, "MJX swimming rollouts of the A* and optimized gaits ...")
        res = studies.swim_study(Path(args.out), quick=args.quick)
        print((Path(args.out) / "swim_speed.md").read_text())
        print(f"wrote {res['figure']}")
    return 0


def register(sub) -> None:
    p = sub.add_parser("robot", help="MuJoCo/MJX model of the robot: MJCF, contacts, rollouts")
    p.add_argument(
        "--mjcf", metavar="PATH", type=out_file, help="write the robot's MJCF (XML) to PATH"
    )
    p.add_argument("--mode", choices=MODES, default="full", help="MJCF mode")
    p.add_argument(
        "--contacts",
        type=int_range(2, 64, "grid points per joint"),
        metavar="N",
        help="contact check of the N^3 joint grid and of the A* gait",
    )
    p.add_argument("--crawl", action="store_true", help="crawl rollouts vs friction (MJX)")
    p.add_argument("--swim", action="store_true", help="swimming rollouts per gait (MJX)")
    p.add_argument(
        "--out", type=out_dir, default="results/robot", help="output folder of --crawl/--swim"
    )
    p.add_argument("--quick", action="store_true", help="smaller grids and fewer cycles")
    p.set_defaults(func=_run)


def reproduce(out_dir: Path, quick: bool = False) -> dict:
    """MJCF, contact check of the A* gait, crawl and swim studies into ``out_dir``."""
    quiet_mjx()
    from ojax.cli import studies

    out_dir = Path(out_dir)
    res = {"mjcf": _write_mjcf(out_dir / "robot.xml", "full")}
    note(PROG, "MJX contact check of the joint grid and the A* gait ...")
    res["contacts"] = studies.contact_study(n=8 if quick else 16)
    note(PROG, "MJX crawl rollouts over the toe x sole friction grid ...")
    res["crawl"] = studies.crawl_study(out_dir, quick=quick)
    note(PROG, "MJX swimming rollouts of the A* and optimized gaits ...")
    res["swim"] = studies.swim_study(out_dir, quick=quick)
    return res
