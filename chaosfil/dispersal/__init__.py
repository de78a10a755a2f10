"""Dispersal of many rigid filaments (Fig. 4): the driver and its statistics.

``chaosfil.dispersal`` is this package *and* callable: ``chaosfil.dispersal(gamma, n, ...)``
is :func:`chaosfil.dispersal.driver.dispersal` (streaming histograms), so the top-level name
does not hide a module. The statistics of its result are in :mod:`.statistics`
(:func:`diagonal_profile`, :func:`fit_levy_walk`, :func:`isotropy`, :func:`compare_histograms`,
:func:`symmetry_test`, :func:`coarsen`, :func:`angular_mass`).
"""

from chaosfil._callable import callable_module
from chaosfil.dispersal.driver import DEFAULT_TOL, MOMENTS, dispersal
from chaosfil.dispersal.statistics import (
    angular_mass,
    coarsen,
    compare_histograms,
    diagonal_profile,
    fit_levy_walk,
    isotropy,
    symmetry_test,
)

__all__ = [
    "dispersal",
    "diagonal_profile",
    "fit_levy_walk",
    "isotropy",
    "compare_histograms",
    "symmetry_test",
    "coarsen",
    "angular_mass",
    "MOMENTS",
    "DEFAULT_TOL",
]


callable_module(__name__, dispersal)
