"""Flexible (semi-rigid) filaments in steady Stokes flows: a numba solver.

Tangent-angle formulation of Tornberg & Shelley (2004), *J. Comput. Phys.* 196, 8-40, as used
by Hu, Chu, Shelley & Zhang; validated against the rigid limit and the buckling threshold of
Young & Shelley (2007), *Phys. Rev. Lett.* 99, 058303. Units: lengths in L, time in L/U0.
"""

from chaosfil.flexible.filament import Flexible
from chaosfil.flexible.rates import FilamentRates, filament_rates
from chaosfil.flexible.simulate import simulate

__all__ = ["Flexible", "FilamentRates", "filament_rates", "simulate"]
