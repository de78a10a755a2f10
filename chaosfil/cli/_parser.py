"""The argument parser of the ``chaosfil`` command: every subcommand and its options."""

from __future__ import annotations

import argparse
from pathlib import Path

from chaosfil import limits
from chaosfil.cli import jobqueue
from chaosfil.cli._args import _count_arg, _count_arg0, _Parser, _real_arg, _scheduler_args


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
        "ensemble store DIR/pointNNNN holding its classification (states, MSD exponents, "
        "wall time against the estimate), not its tracks: rerun the same command to resume.",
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
        "--scheme",
        choices=limits.FLEXIBLE_SCHEMES,
        default=limits.FLEXIBLE_SCHEMES[0],
        help=f"time-stepping scheme of a flexible filament (default "
        f"{limits.FLEXIBLE_SCHEMES[0]}; bdf2 is the "
        "paper's)",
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
    d.add_argument(
        "--first-disputed",
        action="store_true",
        help="run first the points of the grid where the smaller diagram of chaosfil reproduce "
        "--full differs from the paper or is inconclusive "
        "(chaosfil.reproduce.phase_diagram.DISPUTED); only the order of work changes",
    )
    d.add_argument(
        "--no-progress", action="store_true", help="hide the progress lines (one per point)"
    )
    jobqueue.add_arguments(d)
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
        help="names of reproduction modules to run (default: all but paper_diagram, the "
        "paper-size Fig. 5a read from its long run, which runs only when named, with --full)",
    )
    return p
