"""Chaos analyses of the rigid model (and of any autonomous heyoka ODE).

* :func:`lyapunov_spectrum`, :func:`lyapunov_dataset` — variational equations with QR every tau
  (``docs/chaos_lyapunov.md``).
"""

from chaosfil.chaos.lyapunov import (
    LyapunovResult,
    TangentIntegrator,
    lyapunov_dataset,
    lyapunov_spectrum,
)

__all__ = ["LyapunovResult", "TangentIntegrator", "lyapunov_dataset", "lyapunov_spectrum"]
