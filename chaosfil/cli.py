"""The ``chaosfil`` command: run a scene file, or reproduce the paper's figures.

Errors in the user's input print one line (``chaosfil: error: ...``) and exit with status 2.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="chaosfil",
        description="Chaos and transport of filaments in cellular vortical flows "
                    "(Hu, Chu, Shelley & Zhang). Units: L, U0, L/U0.",
    )
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run a scene TOML file and write its result as NetCDF")
    r.add_argument("scene", type=Path, help="scene file (see docs/scenes.md)")
    r.add_argument("-o", "--output", type=Path, required=True, help="output .nc file")
    r.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    q = sub.add_parser("reproduce", help="reproduce the paper's figures and a report page")
    mode = q.add_mutually_exclusive_group()
    mode.add_argument("--quick", action="store_true", default=True,
                      help="reduced sizes (default; minutes on a laptop)")
    mode.add_argument("--full", action="store_true", help="the paper's sizes (hours)")
    q.add_argument("-o", "--output", type=Path, default=Path("reproduce-out"),
                   help="output folder (default: ./reproduce-out)")
    q.add_argument("--only", nargs="*", default=None,
                   help="names of reproduction modules to run (default: all)")
    return p


def _run(args: argparse.Namespace) -> int:
    from chaosfil.results import write_netcdf
    from chaosfil.runner import run
    from chaosfil.scene import Scene

    if not args.scene.is_file():
        raise ValueError(f"scene file {str(args.scene)!r} does not exist")
    scene = Scene.from_toml(args.scene)
    ds = run(scene, progress=not args.no_progress)
    write_netcdf(ds, args.output)
    print(f"wrote {args.output} ({scene.n_members} members, observables: "
          f"{', '.join(scene.observe)})")
    return 0


def _reproduce(args: argparse.Namespace) -> int:
    from chaosfil.reproduce import run_all
    from chaosfil.reproduce.report import MODULES

    if args.only:
        bad = [m for m in args.only if m not in MODULES]
        if bad:
            raise ValueError(f"--only: unknown modules {bad}; choose from {list(MODULES)}")
    page = run_all(args.output, quick=not args.full, only=args.only)
    print(f"report: {page}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``chaosfil`` command; returns the exit status."""
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        return _run(args) if args.command == "run" else _reproduce(args)
    except ValueError as e:
        print(f"chaosfil: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
