"""chaosfil: chaos and transport of rigid and flexible filaments in cellular vortical flows.

After Hu, Chu, Shelley & Zhang, "Lévy walks and path chaos in the dispersal of elongated
structures moving across cellular vortical flows". Units: lengths on the filament length L,
velocities on U0, time on L/U0.
"""

from chaosfil.flows import CellularFlow, StreamFunction

__version__ = "0.1.0"

__all__ = ["CellularFlow", "StreamFunction", "__version__"]
