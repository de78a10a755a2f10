"""``chaosfil run`` and ``chaosfil reproduce``: a scene (file or result) to NetCDF; the paper."""

from __future__ import annotations

import argparse
import os
from collections.abc import Callable
from pathlib import Path

#: First bytes of NetCDF classic/64-bit files and of HDF5 (NetCDF-4) files.
_NETCDF_MAGIC = (b"CDF\x01", b"CDF\x02", b"CDF\x05", b"\x89HDF\r\n\x1a\n")


def read_head(path: Path, what: str) -> bytes:
    """The first 8 bytes of the regular file ``path``; one-line ``ValueError`` otherwise
    (``what`` names the file in the message: ``"scene"``, ``"result"``)."""
    if path.exists() and not path.is_dir() and not path.is_file():
        raise ValueError(f"{what} file {str(path)!r} is not a regular file")
    try:
        with open(path, "rb") as f:
            return f.read(8)
    except FileNotFoundError:
        raise ValueError(f"{what} file {str(path)!r} does not exist") from None
    except IsADirectoryError:
        raise ValueError(f"{what} file {str(path)!r} is a directory") from None
    except OSError as e:
        raise ValueError(f"{what} file {str(path)!r} cannot be read: {e.strerror or e}") from None


def write_atomic(path: Path, write: Callable[[Path], None]) -> None:
    """``write(tmp)`` to a temporary name beside ``path``, then rename it to ``path``; an
    ``OSError`` becomes one-line ``ValueError`` and the temporary file is removed."""
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        write(tmp)
        os.replace(tmp, path)
    except OSError as e:
        raise ValueError(f"cannot write {str(path)!r}: {e.strerror or e}") from None
    finally:
        tmp.unlink(missing_ok=True)


def load_scene(path: Path) -> object:
    """The scene in ``path``: a scene TOML file, or the ``scene`` of a chaosfil NetCDF result."""
    # loaded when the command runs, so `chaosfil --help` answers at once
    from chaosfil.scene import Scene

    if read_head(path, "scene").startswith(_NETCDF_MAGIC):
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
    # loaded when the command runs, so `chaosfil --help` answers at once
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
    write_atomic(args.output, lambda tmp: write_netcdf(ds, tmp))
    print(
        f"wrote {args.output} ({scene.n_members} members, observables: {', '.join(scene.observe)})"
    )
    return 0


def _reproduce(args: argparse.Namespace) -> int:
    # loaded when the command runs, so `chaosfil --help` answers at once
    import matplotlib

    matplotlib.use("Agg")  # figures go to files only: no windows, whatever the default backend
    # loaded when the command runs, so `chaosfil --help` answers at once
    from chaosfil.reproduce import run_all
    from chaosfil.reproduce.report import MODULES, OPTIONAL_MODULES

    if args.only:
        known = MODULES + OPTIONAL_MODULES
        bad = [m for m in args.only if m not in known]
        if bad:
            raise ValueError(f"--only: unknown modules {bad}; choose from {list(known)}")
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
