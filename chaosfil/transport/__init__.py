"""Transport statistics: MSD exponents, turning-point steps, step-length fits (Hu et al.).

Public functions (see ``docs/transport.md``):

* :func:`msd`, :func:`msd_exponent` -- time-/ensemble-averaged MSD and its exponent ``nu``
  (from tracks or from the per-member MSD Dataset of :func:`msd`);
* :func:`turning_points`, :func:`step_lengths` -- the supplement's turning-point rule;
* :func:`fit_step_lengths` -- MLE of Eq. (S11) models with Akaike weights, KS distances and
  (``gof=True``) parametric-bootstrap p-values;
* :func:`scan_l_min` -- the same fits over a range of lower bounds ``l_min``;
* :func:`read_tracks_csv` -- tracked CoM positions from a CSV file;
* :func:`sample_step_lengths` -- draws from the Eq. (S11) models (synthetic checks).

Every function that takes tracks accepts an ``xarray.Dataset`` (``x, y`` on
``(member, time)``), an ``(x, y)`` pair of arrays with ``dt`` or ``t``, or a CSV path; the
single adapter is :func:`chaosfil.transport.tracks.as_tracks`.
"""

from chaosfil.transport.fits import GOF_LEVEL, StepLengthFit, fit_step_lengths
from chaosfil.transport.models import sample_step_lengths
from chaosfil.transport.msd import MSDExponent, msd, msd_exponent
from chaosfil.transport.scan import scan_l_min
from chaosfil.transport.steps import step_lengths, turning_points
from chaosfil.transport.tracks import Tracks, as_tracks, read_tracks_csv

__all__ = [
    "msd",
    "msd_exponent",
    "MSDExponent",
    "turning_points",
    "step_lengths",
    "fit_step_lengths",
    "StepLengthFit",
    "scan_l_min",
    "GOF_LEVEL",
    "read_tracks_csv",
    "sample_step_lengths",
    "as_tracks",
    "Tracks",
]
