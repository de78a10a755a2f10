"""chaosfil: chaos and transport of rigid and flexible filaments in cellular vortical flows.

After Hu, Chu, Shelley & Zhang, "Lévy walks and path chaos in the dispersal of elongated
structures moving across cellular vortical flows". Units: lengths on the filament length L,
velocities on U0, time on L/U0, angles in radians.

Public API: systems, the first argument of every analysis (:class:`ODE`,
:class:`RigidFilament`, :class:`FlexibleFilament`; :mod:`chaosfil.systems`), flows
(:class:`CellularFlow`, :class:`StreamFunction`), the rigid field
(:func:`rigid_rhs`), scenes (:class:`Scene`, :class:`Rigid`, :class:`Flexible`,
:class:`RandomIC`, :class:`BoundedArray`, :func:`run`)
result I/O (:func:`write_netcdf`, :func:`read_netcdf`), transport statistics (:func:`msd`,
:func:`msd_exponent`, :func:`turning_points`, :func:`step_lengths`, :func:`fit_step_lengths`,
:func:`read_tracks_csv`), the transport-state classifier (:func:`classify`), ensembles
(:func:`run_ensemble`, :func:`open_ensemble`, :func:`sweep`), the (gamma, eta) phase diagram
(:func:`phase_diagram`), dispersal histograms (:func:`dispersal`) and the chaos analyses
(:func:`lyapunov_spectrum`, :func:`poincare_section`, :func:`check_reversibility`,
:func:`sticking_times`, :func:`indicator_map`; all of :mod:`chaosfil.chaos`), step-length fits
over thresholds (:func:`scan_l_min`), and periodic orbits (:func:`periodic_orbit`,
:func:`symmetric_orbits`, :func:`continue_orbit`; all of :mod:`chaosfil.orbits`).

Figures: :mod:`chaosfil.plots` (trajectories, Poincaré sections, MSD, step-length CCDFs, the
phase diagram, dispersal PDFs), loaded on first use of ``chaosfil.plots`` so that
``import chaosfil`` does not import matplotlib.
"""

import importlib

from chaosfil import chaos, orbits
from chaosfil.chaos import (
    check_reversibility,
    indicator_map,
    lyapunov_spectrum,
    poincare_section,
    sticking_times,
)
from chaosfil.classification import classify
from chaosfil.domain import BoundedArray
from chaosfil.ensemble import open_ensemble, run_ensemble, sweep
from chaosfil.flexible import Flexible
from chaosfil.flows import CellularFlow, StreamFunction
from chaosfil.orbits import continue_orbit, periodic_orbit, symmetric_orbits
from chaosfil.pipelines.dispersal import dispersal
from chaosfil.pipelines.phase_diagram import phase_diagram
from chaosfil.results import read_netcdf, write_netcdf
from chaosfil.rigid import rigid_rhs
from chaosfil.runner import run
from chaosfil.scene import RandomIC, Rigid, Scene
from chaosfil.systems import ODE, FlexibleFilament, RigidFilament
from chaosfil.transport import (
    fit_step_lengths,
    msd,
    msd_exponent,
    read_tracks_csv,
    scan_l_min,
    step_lengths,
    turning_points,
)

__version__ = "0.1.0"


def __getattr__(name: str) -> object:
    """``chaosfil.plots`` on first use (it imports matplotlib)."""
    if name == "plots":
        return importlib.import_module("chaosfil.plots")
    raise AttributeError(f"module 'chaosfil' has no attribute {name!r}")


__all__ = [
    "ODE",
    "RigidFilament",
    "FlexibleFilament",
    "CellularFlow",
    "StreamFunction",
    "rigid_rhs",
    "Scene",
    "Rigid",
    "Flexible",
    "RandomIC",
    "BoundedArray",
    "run",
    "read_netcdf",
    "write_netcdf",
    "msd",
    "msd_exponent",
    "turning_points",
    "step_lengths",
    "fit_step_lengths",
    "read_tracks_csv",
    "classify",
    "run_ensemble",
    "open_ensemble",
    "sweep",
    "dispersal",
    "phase_diagram",
    "lyapunov_spectrum",
    "poincare_section",
    "check_reversibility",
    "sticking_times",
    "chaos",
    "scan_l_min",
    "periodic_orbit",
    "symmetric_orbits",
    "continue_orbit",
    "indicator_map",
    "orbits",
    "plots",
    "__version__",
]
