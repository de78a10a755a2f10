"""The ``chaosfil`` command: run a scene or a sweep, a phase diagram, look at and classify results.

Commands: ``run`` (a scene file), ``sweep`` (a sweep file through the checkpointed ensemble
engine), ``phase-diagram`` (the (gamma, eta) diagram, checkpointed), ``info`` (what a result
holds), ``classify`` (the transport state per member) and ``reproduce`` (the paper's figures).
See ``docs/cli.md``.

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
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

#: First bytes of NetCDF classic/64-bit files and of HDF5 (NetCDF-4) files.
_NETCDF_MAGIC = (b"CDF\x01", b"CDF\x02", b"CDF\x05", b"\x89HDF\r\n\x1a\n")


class _Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line and exit status 2."""

    def error(self, message: str) -> NoReturn:
        _say(f"error: {message} (see '{self.prog} --help')")
        raise SystemExit(2)


def _say(text: str) -> None:
    print("chaosfil: " + " ".join(str(text).split()), file=sys.stderr)


def _real_arg(text: str) -> float:
    """An option value that must be a finite real number."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if v != v or v in (float("inf"), float("-inf")):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return v


def _int_arg(text: str, minimum: int) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if v < minimum:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= {minimum}")
    return v


def _count_arg(text: str) -> int:
    """An option value that must be an integer >= 1."""
    return _int_arg(text, 1)


def _count_arg0(text: str) -> int:
    """An option value that must be an integer >= 0."""
    return _int_arg(text, 0)


def _scheduler_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run the chunks on this Dask scheduler (e.g. tcp://host:8786); default: in "
        "this process",
    )
    p.add_argument(
        "--connect-timeout",
        type=_real_arg,
        default=10.0,
        metavar="SECONDS",
        help="give up connecting to --scheduler after this long (default 10)",
    )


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
    i = sub.add_parser(
        "info", parents=[common], help="what a result file holds: scene, variables, provenance"
    )
    i.add_argument("result", type=Path, help="a chaosfil result .nc (from chaosfil run)")
    c = sub.add_parser(
        "classify",
        parents=[common],
        help="the transport state (trapped, brownian, levy, ballistic) of every member",
    )
    c.add_argument("result", type=Path, help="a chaosfil result .nc with a trajectory")
    c.add_argument("--csv", type=Path, help="also write the table to this CSV file")
    c.add_argument(
        "--window",
        nargs=2,
        type=_real_arg,
        metavar=("TAU_MIN", "TAU_MAX"),
        help="MSD fit window in L/U0 (default (max(10, 10 dt), T/10))",
    )
    c.add_argument(
        "--W",
        type=_real_arg,
        dest="W",
        help="vortex side in L (default: from the result's CellularFlow)",
    )
    s = sub.add_parser(
        "sweep",
        parents=[common],
        help="run a sweep file (a base scene plus [sweep] values) into a checkpointed store",
        description="Run every scene of a sweep file through chaosfil.run_ensemble into the "
        "store DIR. Resumable: run the same command again after an interruption and only the "
        "unfinished chunks are computed (a store made for other scenes or another chunk size "
        "is refused). Read the result with chaosfil.open_ensemble(DIR).",
    )
    s.add_argument("sweep", type=Path, help="sweep TOML file (see docs/cli.md)")
    s.add_argument("--store", type=Path, required=True, help="store folder (created if absent)")
    _scheduler_args(s)
    s.add_argument(
        "--chunk-size",
        type=_count_arg,
        default=256,
        help="members per chunk (default 256; a resumed store needs the same value)",
    )
    s.add_argument(
        "--dry-run",
        action="store_true",
        help="check the sweep file and print its scenes, members, chunks and memory per chunk",
    )
    s.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    d = sub.add_parser(
        "phase-diagram",
        parents=[common],
        help="the (gamma, eta) diagram of transport states, checkpointed in a store",
        description="Simulate RandomIC(members, seed) filaments at every (gamma, eta) -- the "
        "rigid model where eta = 0, Flexible(eta, n=n_points) otherwise -- classify every "
        "member and print the dominant state per point. Every point is a checkpointed "
        "ensemble store DIR/pointNNNN: rerun the same command to resume.",
    )
    d.add_argument("--gammas", nargs="+", type=_real_arg, required=True, help="gamma = L/W values")
    d.add_argument(
        "--etas", nargs="+", type=_real_arg, required=True, help="eta values (0 = rigid)"
    )
    d.add_argument("--members", type=_count_arg, required=True, help="filaments per point")
    d.add_argument("--t-end", type=_real_arg, required=True, help="duration (L/U0)")
    d.add_argument(
        "--dt-sample", type=_real_arg, default=1.0, help="sampling interval (L/U0, default 1)"
    )
    d.add_argument("--tol", type=_real_arg, default=1e-8, help="rigid tolerance (default 1e-8)")
    d.add_argument("--seed", type=_count_arg0, default=0, help="RandomIC seed (default 0)")
    d.add_argument(
        "--n-points",
        type=_count_arg,
        default=51,
        help="grid points of a flexible filament (default 51)",
    )
    d.add_argument(
        "--window",
        nargs=2,
        type=_real_arg,
        metavar=("TAU_MIN", "TAU_MAX"),
        help="MSD fit window of the classifier in L/U0 (default (max(10, 10 dt), T/10))",
    )
    d.add_argument("--store", type=Path, required=True, help="store folder (created if absent)")
    d.add_argument("-o", "--output", type=Path, help="write the diagram Dataset to this .nc")
    _scheduler_args(d)
    d.add_argument(
        "--dry-run",
        action="store_true",
        help="check the grid and print the cost estimate (from the measured per-point costs "
        "of docs/classify.md) without running",
    )
    d.add_argument("--no-progress", action="store_true", help="hide the progress bars")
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


def _open_result(path: Path) -> tuple[Any, Any]:
    """``(scene, dataset)`` of a chaosfil result file; ``ValueError`` (one line) otherwise."""
    from chaosfil.results import read_netcdf

    try:
        with open(path, "rb") as f:
            head = f.read(8)
    except FileNotFoundError:
        raise ValueError(f"result file {str(path)!r} does not exist") from None
    except IsADirectoryError:
        raise ValueError(f"result file {str(path)!r} is a directory") from None
    except OSError as e:
        raise ValueError(f"result file {str(path)!r} cannot be read: {e.strerror or e}") from None
    if not head.startswith(_NETCDF_MAGIC):
        raise ValueError(f"{str(path)!r} is not a NetCDF file, so not a chaosfil result")
    scene = load_scene(path)
    try:
        ds = read_netcdf(path)
    except Exception as e:  # noqa: BLE001 - any reader failure means "not readable"
        raise ValueError(
            f"result file {str(path)!r} cannot be read as NetCDF ({type(e).__name__})"
        ) from None
    return scene, ds


def _one_line(value: Any, width: int = 70) -> str:
    text = " ".join(str(value).split())
    return text if len(text) <= width else text[: width - 3] + "..."


def _info(args: argparse.Namespace) -> int:
    scene, ds = _open_result(args.result)
    print(f"result: {args.result}")
    print("scene:")
    for line in scene.summary().splitlines():
        print("  " + line)
    print("dimensions: " + ", ".join(f"{k}={v}" for k, v in ds.sizes.items()))
    rows = []
    for kind, names in (("coordinate", list(ds.coords)), ("variable", list(ds.data_vars))):
        for name in names:
            var = ds[name]
            dims = "(" + ", ".join(str(d) for d in var.dims) + ")"
            rows.append(
                (
                    kind,
                    str(name),
                    dims,
                    _one_line(var.attrs.get("units", "-"), 12),
                    _one_line(var.attrs.get("long_name", ""), 60),
                )
            )
    print("variables:")
    print(_table(["", "name", "dims", "units", "long name"], rows, indent="  "))
    print("provenance:")
    for k in sorted(ds.attrs):
        if k == "scene":
            continue
        print(f"  {k}: {_one_line(ds.attrs[k])}")
    return 0


def _table(header: Sequence[str], rows: Sequence[Sequence[str]], indent: str = "") -> str:
    """Rows as a plain-text table with columns padded to their widest cell."""
    widths = [max(len(str(r[j])) for r in [header, *rows]) for j in range(len(header))]
    lines = [
        indent + "  ".join(str(c).ljust(w) for c, w in zip(r, widths, strict=True)).rstrip()
        for r in [header, *rows]
    ]
    return "\n".join(lines)


def _window(args: argparse.Namespace) -> tuple[float, float] | None:
    if not args.window:
        return None
    window = (float(args.window[0]), float(args.window[1]))
    if not 0 < window[0] < window[1]:
        raise ValueError(f"--window needs 0 < TAU_MIN < TAU_MAX, got {window}")
    return window


_CLASSIFY_COLUMNS = ("state", "nu", "nu_low", "nu_high", "excursion", "vortex_fraction", "rule")


def _classify(args: argparse.Namespace) -> int:
    import csv

    from chaosfil.classify import classify

    if args.csv is not None:
        _check_output_file(args.csv)
    _, ds = _open_result(args.result)
    if "x" not in ds or "y" not in ds:
        raise ValueError(
            f"{str(args.result)!r} holds no trajectory (x, y): run its scene with "
            f"observe = ['trajectory'] to classify it"
        )
    window = _window(args)
    if args.W is not None and not args.W > 0:
        raise ValueError(f"--W must be > 0, got {args.W}")
    c = classify(ds, W=args.W, window=window)
    header = ["member", *_CLASSIFY_COLUMNS]
    rows, exact = [], []
    for k in range(c.sizes["member"]):
        row, full = [str(int(c.member.values[k]))], [str(int(c.member.values[k]))]
        for col in _CLASSIFY_COLUMNS:
            v = c[col].values[k]
            row.append(str(v) if isinstance(v, str) else f"{float(v):.4g}")
            full.append(str(v) if isinstance(v, str) else repr(float(v)))
        rows.append(row)
        exact.append(full)
    print(_table(header, rows))
    states, counts = np.unique(c.state.values.astype(str), return_counts=True)
    print(
        f"{c.sizes['member']} members: "
        + ", ".join(f"{s} {n}" for s, n in zip(states, counts, strict=True))
        + f" (W = {float(c.attrs['W']):g} L, fit window "
        + f"{tuple(float(w) for w in c.attrs['window'])} L/U0)"
    )
    if args.csv is not None:
        tmp = args.csv.with_name(f".{args.csv.name}.tmp-{os.getpid()}")
        try:
            with open(tmp, "w", newline="") as f:
                w = csv.writer(f)
                w.writerow(header)
                w.writerows(exact)
            os.replace(tmp, args.csv)
        except OSError as e:
            raise ValueError(f"cannot write {str(args.csv)!r}: {e.strerror or e}") from None
        finally:
            tmp.unlink(missing_ok=True)
        print(f"wrote {args.csv}")
    return 0


# ------------------------------------------------------------------------------ sweeps
#: Most scenes one sweep file may expand to.
MAX_SWEEP_SCENES = 10_000


def _sweep_checks() -> dict[str, Any]:
    """Validators of the ``[sweep]`` keys: ``(name, value) -> value``."""
    from chaosfil import limits
    from chaosfil._validate import boolean, choice, integer, real

    def rng(check: Any, bounds: tuple[Any, Any]) -> Any:
        return lambda name, v: check(name, v, *bounds)

    return {
        "gamma": rng(real, limits.GAMMA),
        "t_end": rng(real, limits.T_END),
        "dt_sample": rng(real, limits.DT_SAMPLE),
        "tol": rng(real, limits.TOL),
        "method": lambda name, v: choice(name, v, ("auto", "quadrature", "closed")),
        "n_nodes": rng(integer, limits.N_NODES),
        "eta": rng(real, limits.ETA),
        "n": rng(integer, limits.FLEX_N),
        "dt": rng(real, limits.FLEX_DT),
        "adapt": boolean,
    }


#: Sweep keys that belong to each filament kind.
_FILAMENT_SWEEP_KEYS = {"rigid": ("method", "n_nodes"), "flexible": ("eta", "n", "dt", "adapt")}


def read_sweep(path: Path) -> list[Any]:
    """The scenes of a sweep file: a base scene (the tables of a scene file) and a ``[sweep]``
    table of arrays of values; strict like scene files, every error one ``ValueError``."""
    import tomllib

    from chaosfil._validate import describe
    from chaosfil.ensemble import sweep
    from chaosfil.scene import Scene, _read_text

    try:
        text = _read_text(path)
    except ValueError as e:
        raise ValueError(str(e).replace("scene file", "sweep file", 1)) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"sweep TOML is not valid: {e}") from None
    except RecursionError:
        raise ValueError("sweep TOML is nested too deeply") from None
    if "sweep" not in data:
        raise ValueError(
            "a sweep file needs a [sweep] table of values to vary, e.g. gamma = [0.7, 1.4]"
        )
    table = data.pop("sweep")
    if not isinstance(table, dict):
        raise ValueError(f"sweep must be a table, got {describe(table)}")
    if not table:
        raise ValueError("the [sweep] table is empty; give at least one key, e.g. gamma = [...]")
    base = Scene.from_dict(data)
    checks = _sweep_checks()
    kind = base.filament.to_dict()["kind"]
    allowed = ["gamma", "t_end", "dt_sample", "tol", *_FILAMENT_SWEEP_KEYS[kind]]
    if not hasattr(base.flow, "with_gamma"):
        allowed.remove("gamma")
    bad = sorted(set(table) - set(allowed))
    if bad:
        raise ValueError(
            f"unknown sweep keys {bad} for a {kind} filament and flow "
            f"{type(base.flow).__name__}; allowed: {sorted(allowed)}"
        )
    values: dict[str, list[Any]] = {}
    total = 1
    for key, vals in table.items():
        if not isinstance(vals, list) or not vals:
            raise ValueError(f"sweep.{key} must be a non-empty array, got {describe(vals)}")
        total *= len(vals)
        if total > MAX_SWEEP_SCENES:
            raise ValueError(
                f"the sweep expands to more than {MAX_SWEEP_SCENES} scenes; split it into "
                f"several sweep files"
            )
        values[key] = [checks[key](f"sweep.{key}[{j}]", v) for j, v in enumerate(vals)]
        if len({repr(v) for v in values[key]}) != len(values[key]):
            raise ValueError(f"sweep.{key} lists a value twice: {vals}")
    try:
        return sweep(base, **values)
    except ValueError as e:
        raise ValueError(f"a scene of the sweep is not valid: {e}") from None


def _check_store(path: Path) -> None:
    """Refuse a store path that is a file or cannot be created, before any work is done."""
    if path.exists() and not path.is_dir():
        raise ValueError(f"store {str(path)!r} exists and is not a folder")
    existing = path
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir() or not os.access(existing, os.W_OK | os.X_OK):
        raise ValueError(
            f"store {str(path)!r} cannot be created: {str(existing)!r} is not writable"
        )


def _connect(args: argparse.Namespace) -> Any:
    """A ``dask.distributed.Client`` for ``--scheduler`` (``None`` without it)."""
    if args.scheduler is None:
        return None
    if not args.connect_timeout > 0:
        raise ValueError(f"--connect-timeout must be > 0, got {args.connect_timeout}")
    try:
        from distributed import Client
    except ImportError:
        raise ValueError("--scheduler needs dask.distributed: pip install distributed") from None
    import logging

    logging.getLogger("distributed").setLevel(logging.CRITICAL)
    try:
        return Client(args.scheduler, timeout=args.connect_timeout)
    except Exception as e:  # noqa: BLE001 - any failure to connect is a bad address
        raise ValueError(
            f"cannot connect to the Dask scheduler {args.scheduler!r} within "
            f"{args.connect_timeout:g} s ({type(e).__name__}: {e})"
        ) from None


def _chunk_memory(scene: Any, chunk_size: int) -> int:
    """Peak bytes of the largest chunk of ``scene`` (``ValueError`` over the budget)."""
    from chaosfil.scene import RandomIC

    m = min(chunk_size, scene.n_members)
    ic = scene.ic
    part = RandomIC(m, ic.seed, ic.box) if isinstance(ic, RandomIC) else np.asarray(ic)[:m]
    return scene.replace(ic=part).check_memory()


def _show_warning(message: Any, category: Any, *a: Any, **k: Any) -> None:
    """Warnings (e.g. a store resumed with other package versions) as one line each."""
    _say(f"warning: {message}")


def _sweep(args: argparse.Namespace) -> int:
    from chaosfil.ensemble import plan_chunks, read_log, run_ensemble, varying_fields
    from chaosfil.scene import _gib

    scenes = read_sweep(args.sweep)
    _check_store(args.store)
    chunks = plan_chunks(scenes, args.chunk_size)
    peaks = [_chunk_memory(sc, args.chunk_size) for sc in scenes]
    varying = varying_fields(scenes)
    if args.dry_run:
        print(f"sweep: {len(scenes)} scenes, {len(chunks)} chunks of up to {args.chunk_size}")
        print("scene 0 (the others differ in the columns of the table below):")
        for line in scenes[0].summary().splitlines():
            print("  " + line)
        header = ["scene", *varying, "members", "chunks", "peak memory per chunk"]
        rows = [
            [
                str(k),
                *(str(v[k]) for v in varying.values()),
                str(sc.n_members),
                str(sum(c.scene == k for c in chunks)),
                _gib(peaks[k]),
            ]
            for k, sc in enumerate(scenes)
        ]
        print(_table(header, rows))
        done = 0
        if (args.store / "manifest.json").exists():
            done = sum((args.store / "chunks" / f"{c.name}.nc").exists() for c in chunks)
        print(f"store {args.store}: {done} of {len(chunks)} chunks already done")
        print("ok: the sweep is valid; nothing was run")
        return 0
    before = sum(e.get("event") == "done" for e in read_log(args.store))
    client = _connect(args)
    try:
        run_ensemble(
            scenes,
            store=args.store,
            chunk_size=args.chunk_size,
            client=client,
            progress=not args.no_progress,
            lazy=True,
        )
    finally:
        if client is not None:
            client.close()
    computed = sum(e.get("event") == "done" for e in read_log(args.store)) - before
    print(
        f"store {args.store}: {len(scenes)} scenes, {len(chunks)} chunks "
        f"({computed} computed now, {len(chunks) - computed} already done); "
        f"read it with chaosfil.open_ensemble({str(args.store)!r})"
    )
    return 0


# ------------------------------------------------------------------------ phase diagram
def _phase_diagram(args: argparse.Namespace) -> int:
    from chaosfil import limits
    from chaosfil._validate import real
    from chaosfil.phase_diagram import cost_estimate, phase_diagram, phase_scenes

    for name, vals in (("--gammas", args.gammas), ("--etas", args.etas)):
        if len(set(vals)) != len(vals):
            raise ValueError(f"{name} lists a value twice: {vals}")
    for g in args.gammas:
        real("--gammas", g, *limits.GAMMA)
    for e in args.etas:
        if e != 0:
            real("--etas (0 = rigid, else eta)", e, *limits.ETA)
    if args.members > limits.MEMBERS[1]:
        raise ValueError(f"--members must be at most {limits.MEMBERS[1]}, got {args.members}")
    if args.output is not None:
        _check_output_file(args.output)
    _check_store(args.store)
    scenes = phase_scenes(
        args.gammas,
        args.etas,
        args.members,
        args.t_end,
        args.dt_sample,
        args.tol,
        args.seed,
        args.n_points,
    )
    for sc in scenes:
        sc.check_memory()
    window = _window(args)
    if window is not None and window[1] > args.t_end:
        raise ValueError(
            f"--window: TAU_MAX must be at most --t-end {args.t_end:g}, got {window[1]:g}"
        )
    if args.dry_run:
        est = cost_estimate(args.etas, len(args.gammas), args.members, args.t_end, args.n_points)
        print(
            f"phase diagram: {len(args.gammas)} gammas x {len(args.etas)} etas = "
            f"{len(scenes)} points, {args.members} filaments each, t_end {args.t_end:g} L/U0"
        )
        rows = [
            [f"{e:g}", "rigid" if e == 0 else "flexible", _duration(s)]
            for e, s in zip(args.etas, est["per_point_seconds"], strict=True)
        ]
        print(_table(["eta", "filament", "estimated time per point"], rows))
        print(
            f"estimated total: {_duration(est['total_seconds'])} on this kind of 2-core "
            f"machine; the points run one after another, also with --scheduler (which "
            f"spreads only the chunks of one point, {-(-args.members // 256)} per point)"
        )
        print("source: " + est["source"])
        print("ok: the grid is valid; nothing was run")
        return 0
    client = _connect(args)
    try:
        pd = phase_diagram(
            args.gammas,
            args.etas,
            args.members,
            args.t_end,
            dt_sample=args.dt_sample,
            tol=args.tol,
            seed=args.seed,
            n_points=args.n_points,
            window=window,
            store=args.store,
            client=client,
            progress=not args.no_progress,
        )
    finally:
        if client is not None:
            client.close()
    header = ["gamma \\ eta", *(f"{e:g}" for e in args.etas)]
    rows = []
    for i, g in enumerate(args.gammas):
        cells = []
        for j in range(len(args.etas)):
            cell = str(pd.dominant.values[i, j])
            if bool(pd.coexisting.values[i, j]):
                cell += "*"
            cells.append(cell)
        rows.append([f"{g:g}", *cells])
    print("dominant transport state (* = coexisting states, >= 10 % of members each):")
    print(_table(header, rows))
    if args.output is not None:
        from chaosfil.results import write_netcdf

        tmp = args.output.with_name(f".{args.output.name}.tmp-{os.getpid()}")
        try:
            write_netcdf(pd, tmp)
            os.replace(tmp, args.output)
        except OSError as e:
            raise ValueError(f"cannot write {str(args.output)!r}: {e.strerror or e}") from None
        finally:
            tmp.unlink(missing_ok=True)
        print(f"wrote {args.output}")
    print(f"store {args.store}: rerun the same command to resume or to re-read it")
    return 0


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


_COMMANDS = {
    "run": _run,
    "reproduce": _reproduce,
    "info": _info,
    "classify": _classify,
    "sweep": _sweep,
    "phase-diagram": _phase_diagram,
}


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``chaosfil`` command; returns the exit status."""
    try:
        args = _parser().parse_args(argv)
    except SystemExit as e:  # --help (0) or a usage error, already printed as one line (2)
        return e.code if isinstance(e.code, int) else 0
    debug = getattr(args, "debug", False)
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _show_warning
            return _COMMANDS[args.command](args)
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
