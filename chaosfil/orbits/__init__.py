"""Periodic orbits of any ODE and of the rigid filament.

* :func:`periodic_orbit` — Newton shooting on a Poincaré surface (or over the period) for
  orbits of any :class:`~chaosfil.ODE` (:class:`ODEOrbit`), and for the filament's orbits that
  close up to a lattice shift or another symmetry of the flow (:class:`PeriodicOrbit`), with
  Floquet multipliers;
* :func:`symmetric_orbits` — whole families of symmetric orbits from a reversing involution
  (DeVogelaere's method), without a guess;
* :func:`continue_orbit` — continuation in gamma with stability and bifurcations;
* :func:`flow_symmetries`, :func:`reversing_involutions`, :func:`lattice_vectors` — the
  symmetries these use, found and confirmed symbolically.

Units: lengths in L, time in L/U0, angles in radians; ``W = 1/gamma``.
"""

from chaosfil.orbits.continuation import continue_orbit
from chaosfil.orbits.devogelaere import SymmetricOrbits, symmetric_orbits
from chaosfil.orbits.flow_group import (
    FlowSymmetry,
    flow_symmetries,
    lattice_vectors,
    reversing_involutions,
)
from chaosfil.orbits.ode_shooting import ODEOrbit
from chaosfil.orbits.shooting import PeriodicOrbit, periodic_orbit, reduce_state

__all__ = [
    "PeriodicOrbit",
    "ODEOrbit",
    "periodic_orbit",
    "symmetric_orbits",
    "SymmetricOrbits",
    "continue_orbit",
    "FlowSymmetry",
    "flow_symmetries",
    "lattice_vectors",
    "reversing_involutions",
    "reduce_state",
]
