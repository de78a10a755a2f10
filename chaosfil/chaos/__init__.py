"""Chaos analyses of the rigid model (and of any autonomous heyoka ODE).

* :func:`lyapunov_spectrum`, :func:`lyapunov_dataset` — variational equations with QR every tau
  (``docs/chaos_lyapunov.md``);
* :func:`poincare_section` — sections at ``theta = angle (mod pi)`` (roots on heyoka's
  continuous output); :func:`check_reversibility` — a reversing involution of any system;
  :func:`sticking_times`, :func:`box_visits`, :func:`fit_sticking` — stickiness to islands
  (``docs/chaos_sections.md``);
* :func:`indicator_map` — FLI, MEGNO, FTLE or SALI on a grid of starts of any system.
"""

from chaosfil.chaos.indicators import KINDS, IndicatorPart, SaliPart, indicator_map
from chaosfil.chaos.lyapunov import (
    LyapunovResult,
    TangentIntegrator,
    lyapunov_dataset,
    lyapunov_spectrum,
)
from chaosfil.chaos.poincare import poincare_section, to_cell
from chaosfil.chaos.reversibility import (
    SWAP,
    Involution,
    ReversibilityResult,
    check_reversibility,
    involution_of,
)
from chaosfil.chaos.sticking import PowerLawFit, box_visits, fit_sticking, sticking_times

__all__ = [
    "indicator_map",
    "IndicatorPart",
    "SaliPart",
    "KINDS",
    "LyapunovResult",
    "TangentIntegrator",
    "lyapunov_dataset",
    "lyapunov_spectrum",
    "poincare_section",
    "to_cell",
    "check_reversibility",
    "Involution",
    "involution_of",
    "SWAP",
    "ReversibilityResult",
    "sticking_times",
    "box_visits",
    "fit_sticking",
    "PowerLawFit",
]
