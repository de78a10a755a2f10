"""The supplement's five flexible-filament video cases, at reduced size.

Hu et al. (supplement, Videos 1-5) name the transport states of Fig. 5a: trapped
(gamma 1.2, eta 1000), ballistic along x (gamma 1, eta 50), ballistic along a diagonal
(gamma 1.2, eta 50), Lévy walk (gamma 0.9, eta 0.1) and Brownian walk (gamma 1.4, eta 0.5).
:func:`run_video_cases` runs a few filaments of each from random straight starts in one vortex
cell and returns their centre-of-mass tracks with an MSD exponent. Reduced size (few members,
``t_end`` of hundreds rather than the paper's 2e4, coarse grid) keeps it to seconds: the
exponents are indicative, not converged (Lévy/Brownian need far longer tracks).

Paper-specific, so it lives under :mod:`chaosfil.reproduce`; the solver is
:func:`chaosfil.flexible.simulate`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import xarray as xr

from chaosfil.flexible import Flexible, simulate
from chaosfil.flows import CellularFlow
from chaosfil.transport import msd_exponent

__all__ = ["VideoCase", "VIDEO_CASES", "run_video_cases"]


@dataclass(frozen=True)
class VideoCase:
    """One named case: ``gamma = L/W``, ``eta``, the state the paper reports, its video."""

    name: str
    gamma: float
    eta: float
    state: str
    video: int


VIDEO_CASES = (
    VideoCase("trapped", 1.2, 1000.0, "trapped", 1),
    VideoCase("ballistic_x", 1.0, 50.0, "ballistic along x", 2),
    VideoCase("ballistic_diagonal", 1.2, 50.0, "ballistic along a diagonal", 3),
    VideoCase("levy", 0.9, 0.1, "Lévy walk", 4),
    VideoCase("brownian", 1.4, 0.5, "Brownian walk", 5),
)


def run_video_cases(
    t_end: float = 300.0,
    members: int = 4,
    n: int = 51,
    dt_sample: float = 0.5,
    seed: int = 0,
    cases: tuple[VideoCase, ...] = VIDEO_CASES,
    progress: Callable[[str], None] | None = None,
    scheme: str = "bdf2",
) -> dict[str, xr.Dataset]:
    """Run each case and return ``{name: Dataset}`` of CoM tracks.

    Parameters
    ----------
    t_end, dt_sample
        Track length and sampling (units L/U0).
    members
        Filaments per case, straight, with CoM uniform in the vortex ``[0, W]^2`` and angle
        uniform in ``[0, pi)`` (``numpy.random.default_rng(seed)``).
    n
        Grid points per filament (51: ``ds = 0.02``, twice the paper's, for speed).
    seed, cases
        Generator seed; which cases to run.
    progress
        Called with the case name after each case (e.g. a progress line).
    scheme
        The solver's time stepping (``Flexible.scheme``).

    Returns
    -------
    dict of xarray.Dataset
        The :func:`chaosfil.flexible.simulate` output per case, with attrs ``case``,
        ``state`` (the paper's), ``gamma``, ``video`` and ``msd_exponent`` (``nu`` of the
        ensemble time-averaged MSD over lags ``[10, t_end/10]``, ``NaN`` if too short).
    """

    rng = np.random.default_rng(seed)
    out: dict[str, xr.Dataset] = {}
    for case in cases:
        w = 1.0 / case.gamma
        ic = np.column_stack([rng.uniform(0, w, (members, 2)), rng.uniform(0, np.pi, members)])
        ds = simulate(
            CellularFlow(case.gamma), Flexible(case.eta, n=n, scheme=scheme), ic, t_end, dt_sample
        )
        try:
            nu = float(msd_exponent(ds, n_boot=1).nu)
        except ValueError:
            nu = float("nan")
        ds.attrs.update(
            case=case.name, state=case.state, gamma=case.gamma, video=case.video, msd_exponent=nu
        )
        out[case.name] = ds
        if progress is not None:
            progress(case.name)
    return out
