"""Finite-difference coefficients of the flexible-filament solver (derived in a test).

Every number here is re-derived symbolically by ``tests/flexible/test_derivation.py``; change
one only together with that derivation.

Grid: ``s_j = -1/2 + j ds``, ``j = 0..n-1``, ``ds = 1/(n-1)`` (lengths in units of L).

Free ends, ``theta_s = theta_ss = 0`` (Tornberg & Shelley 2004, J. Comput. Phys. 196, 8-40),
are imposed with two ghost points per end. At the left end the ghosts solve the fourth-order
centred conditions

    (th[-2] - 8 th[-1] + 8 th[1] - th[2]) / (12 ds)            = 0   (theta_s = 0)
    (-th[-2] + 16 th[-1] - 30 th[0] + 16 th[1] - th[2]) / (12 ds^2) = 0   (theta_ss = 0)

which gives the ghost values below (exact for any quartic with theta_s = theta_ss = 0 at the
end); the right end is the mirror image. With the ghosts in place, plain second-order centred
stencils are used at every node.
"""

from __future__ import annotations

#: ``th[-1] = sum(GHOST1[k] * th[k], k = 0, 1, 2)``.
GHOST1 = (15.0 / 4.0, -3.0, 1.0 / 4.0)
#: ``th[-2] = sum(GHOST2[k] * th[k], k = 0, 1, 2)``.
GHOST2 = (30.0, -32.0, 3.0)

#: Centred second-order stencils on offsets -1..1 (first, second derivative) and -2..2
#: (third, fourth derivative), to be divided by ``ds**order``.
D1 = (-0.5, 0.0, 0.5)
D2 = (1.0, -2.0, 1.0)
D3 = (-0.5, 1.0, 0.0, -1.0, 0.5)
D4 = (1.0, -4.0, 6.0, -4.0, 1.0)

#: Second-order one-sided first derivative at a left end on offsets 0, 1, 2 (``/ds``); the
#: right end uses the negated mirror.
D1_END = (-1.5, 2.0, -0.5)

#: The first two rows of ``ds**4 * d_ssss`` after the ghosts are eliminated (columns 0..2 and
#: 0..3); the last two rows are their mirror images.
D4_ROW0 = (21.0, -24.0, 3.0)
D4_ROW1 = (-0.25, 3.0, -3.75, 1.0)
