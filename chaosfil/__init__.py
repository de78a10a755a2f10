"""chaosfil: chaos and transport of rigid and flexible filaments in cellular vortical flows.

After Hu, Chu, Shelley & Zhang, "Lévy walks and path chaos in the dispersal of elongated
structures moving across cellular vortical flows". Units: lengths on the filament length L,
velocities on U0, time on L/U0, angles in radians.

Public API: flows (:class:`CellularFlow`, :class:`StreamFunction`), the rigid field
(:func:`rigid_rhs`), scenes (:class:`Scene`, :class:`Rigid`, :class:`RandomIC`, :func:`run`)
and result I/O (:func:`write_netcdf`, :func:`read_netcdf`).
"""

from chaosfil.flows import CellularFlow, StreamFunction
from chaosfil.results import read_netcdf, write_netcdf
from chaosfil.rigid import rigid_rhs
from chaosfil.runner import run
from chaosfil.scene import RandomIC, Rigid, Scene

__version__ = "0.1.0"

__all__ = [
    "CellularFlow", "StreamFunction", "rigid_rhs", "Scene", "Rigid", "RandomIC", "run",
    "read_netcdf", "write_netcdf", "__version__",
]
