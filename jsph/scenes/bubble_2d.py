"""The seed's 2D air bubble rising in water at density ratio 1000:1, shapes at t sqrt(g/R) = 3.2 and 4.8.

No published SPH parameter set with reference data was found for this case (``../shared/reference/
02_bubble_sph_1000``: Sussman et al. 1994 / Colagrossi & Landrini 2003 / Grenier et al. 2009 give none in the
sources here), so, as the reference README recommends, it uses Hysing et al.'s (2009) test-case-2 numbers
(rho 1000/1, mu 10/0.1, sigma 1.96, g 0.98, box [0,1] x [0,2], r0 = 0.25 at (0.5, 0.5)) and runs to
t sqrt(g/R) = 4.8 (t = 2.42 s); frames at t* = 3.2 (1.62 s) and 4.8 are the seed's shape times
(``--set t_end=...``, ``--frames``). Default dx = r0/10. The formulation defaults are test case 2's
(``hysing_tc2.py``, validated there: the rotation-free viscous stress, the datum at the bubble, shift Ma 0.05).
"""

from __future__ import annotations

import math

from ._bubble import BubbleCase, build_bubble, options_for

R, G = 0.25, 0.98
DESCRIPTION = "2D air bubble rising in water, 1000:1 (Hysing TC2 numbers), to t sqrt(g/R) = 4.8"
CASE = BubbleCase(name="bubble_2d", dim=2, size=(1.0, 2.0), centres=((0.5, 0.5),), radius=R,
                  rho=(1000.0, 1.0), mu=(10.0, 0.1), sigma=1.96, g=G, t_end=4.8 * math.sqrt(R / G),
                  free_slip_axes=(0,), path_top=1.45, resolution=10.0, viscous_stress="rotation_free",
                  datum="bubble", shifting=0.05, description=DESCRIPTION, background=1.0)
OPTIONS = options_for(CASE)
SHAPE_TIMES = tuple(t * math.sqrt(R / G) for t in (3.2, 4.8))


def build(**given):
    return build_bubble(CASE, given)
