"""The ``chaosfil`` command: run a scene file, or reproduce the paper's figures.

Error rules, the same for every command: bad input (a scene or result file, an option, an output
path) prints one line ``chaosfil: error: ...`` to stderr and exits with status 2; an unexpected
internal error prints one line ``chaosfil: internal error: ...`` with a hint to rerun with
``--debug`` (which shows the traceback) and exits with status 1; Ctrl-C exits with status 130.
No traceback is printed without ``--debug``, whatever the input files contain.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

#: First bytes of NetCDF classic/64-bit files and of HDF5 (NetCDF-4) files.
_NETCDF_MAGIC = (b"CDF\x01", b"CDF\x02", b"CDF\x05", b"\x89HDF\r\n\x1a\n")


class _Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line and exit status 2."""

    def error(self, message: str) -> NoReturn:
        _say(f"error: {message} (see '{self.prog} --help')")
        raise SystemExit(2)


def _say(text: str) -> None:
    print("chaosfil: " + " ".join(str(text).split()), file=sys.stderr)


def _parser() -> argparse.ArgumentParser:
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument(
        "--debug",
        action="store_true",
        default=argparse.SUPPRESS,
        help="show the full traceback of an unexpected error",
    )
    p = _Parser(
        prog="chaosfil",
        parents=[common],
        description="Chaos and transport of filaments in cellular vortical flows "
        "(Hu, Chu, Shelley & Zhang). Units: L, U0, L/U0.",
    )
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    r = sub.add_parser(
        "run", parents=[common], help="run a scene file (or the scene of a result file) to NetCDF"
    )
    r.add_argument(
        "scene",
        type=Path,
        help="scene TOML file (see docs/scenes.md), or a chaosfil result .nc whose "
        "scene is run again",
    )
    r.add_argument("-o", "--output", type=Path, help="output .nc file (required unless --dry-run)")
    r.add_argument(
        "--dry-run",
        action="store_true",
        help="check the scene and print what it builds, its members and memory "
        "estimate, without running it",
    )
    r.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    q = sub.add_parser(
        "reproduce", parents=[common], help="reproduce the paper's figures and a report page"
    )
    mode = q.add_mutually_exclusive_group()
    mode.add_argument(
        "--quick",
        action="store_true",
        default=True,
        help="reduced sizes (default; minutes on a laptop)",
    )
    mode.add_argument("--full", action="store_true", help="the paper's sizes (hours)")
    q.add_argument(
        "-o",
        "--output",
        type=Path,
        default=Path("reproduce-out"),
        help="output folder (default: ./reproduce-out)",
    )
    q.add_argument(
        "--only",
        nargs="*",
        default=None,
        help="names of reproduction modules to run (default: all)",
    )
    return p


def load_scene(path: Path) -> object:
    """The scene in ``path``: a scene TOML file, or the ``scene`` of a chaosfil NetCDF result."""
    from chaosfil.scene import Scene

    try:
        with open(path, "rb") as f:
            head = f.read(8)
    except FileNotFoundError:
        raise ValueError(f"scene file {str(path)!r} does not exist") from None
    except IsADirectoryError:
        raise ValueError(f"scene file {str(path)!r} is a directory") from None
    except OSError as e:
        raise ValueError(f"scene file {str(path)!r} cannot be read: {e.strerror or e}") from None
    if head.startswith(_NETCDF_MAGIC):
        return Scene.from_result(path)
    return Scene.from_toml(path)


def _check_output_file(path: Path) -> None:
    """Refuse an output path that cannot be written, before any work is done."""
    if path.is_dir():
        raise ValueError(
            f"output {str(path)!r} is a directory; give a file name such as "
            f"{str(path / 'run.nc')!r}"
        )
    parent = path.parent
    if not parent.is_dir():
        raise ValueError(f"output folder {str(parent)!r} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ValueError(f"output folder {str(parent)!r} is not writable")


def _run(args: argparse.Namespace) -> int:
    from chaosfil.results import write_netcdf
    from chaosfil.runner import run

    scene = load_scene(args.scene)
    if args.dry_run:
        print(scene.summary())
        scene.check_memory()
        print("ok: the scene is valid; nothing was run")
        return 0
    if args.output is None:
        raise ValueError("run needs -o/--output FILE.nc (or --dry-run)")
    _check_output_file(args.output)
    scene.check_memory()
    ds = run(scene, progress=not args.no_progress)
    tmp = args.output.with_name(f".{args.output.name}.tmp-{os.getpid()}")
    try:
        write_netcdf(ds, tmp)
        os.replace(tmp, args.output)
    except OSError as e:
        raise ValueError(f"cannot write {str(args.output)!r}: {e.strerror or e}") from None
    finally:
        tmp.unlink(missing_ok=True)
    print(
        f"wrote {args.output} ({scene.n_members} members, observables: {', '.join(scene.observe)})"
    )
    return 0


def _reproduce(args: argparse.Namespace) -> int:
    from chaosfil.reproduce import run_all
    from chaosfil.reproduce.report import MODULES

    if args.only:
        bad = [m for m in args.only if m not in MODULES]
        if bad:
            raise ValueError(f"--only: unknown modules {bad}; choose from {list(MODULES)}")
    if args.output.exists() and not args.output.is_dir():
        raise ValueError(f"output {str(args.output)!r} exists and is not a folder")
    try:
        args.output.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ValueError(
            f"cannot create output folder {str(args.output)!r}: {e.strerror or e}"
        ) from None
    if not os.access(args.output, os.W_OK | os.X_OK):
        raise ValueError(f"output folder {str(args.output)!r} is not writable")
    page = run_all(args.output, quick=not args.full, only=args.only)
    print(f"report: {page}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``chaosfil`` command; returns the exit status."""
    args = _parser().parse_args(argv)
    debug = getattr(args, "debug", False)
    try:
        return _run(args) if args.command == "run" else _reproduce(args)
    except ValueError as e:
        if debug:
            raise
        _say(f"error: {e}")
        return 2
    except KeyboardInterrupt:
        _say("interrupted")
        return 130
    except Exception as e:  # noqa: BLE001 - the one place that turns any failure into a line
        if debug:
            raise
        _say(f"internal error: {type(e).__name__}: {e} (rerun with --debug for the traceback)")
        return 1


if __name__ == "__main__":
    sys.exit(main())
