"""Hysing et al. (2009) rising bubble, test case 2: density ratio 1000 (1000/1), viscosity ratio 100,
sigma = 1.96, g = 0.98 (Re = 35, Eo = 125); the same box, bubble and walls as test case 1; t_end = 3.
The bubble develops thin skirts (Hysing et al. 2009). The light phase's sound speed is 14.1x the liquid's
(the same Tait stiffness, ``scenes/_bubble.py``), so the step is ~10x shorter than test case 1's.
No reference series is shipped for this case (``../shared/reference/01_rising_bubble_hysing``).
Formulation defaults (session 25, as test case 1's, docs/multiphase.md): the rotation-free viscous stress, the
pressure's zero at the bubble's starting height and delta+-SPH shifting Ma 0.05 (on the liquid's sound speed,
``physics/shifting.py``): at r0/dx = 10 y_c(3) -1.0 % against TP2D's 1.1380 (-17.0 % with the Laplacian form
and the datum at the top: ``--set viscous_stress=laplacian --set datum=top --set shifting=0``).
"""

from __future__ import annotations

from ._bubble import BubbleCase, build_bubble, options_for

DESCRIPTION = "2D rising bubble, Hysing et al. (2009) test case 2 (1000/1, sigma 1.96)"
CASE = BubbleCase(name="hysing_tc2", dim=2, size=(1.0, 2.0), centres=((0.5, 0.5),), radius=0.25,
                  rho=(1000.0, 1.0), mu=(10.0, 0.1), sigma=1.96, g=0.98, t_end=3.0, free_slip_axes=(0,),
                  path_top=1.45, resolution=10.0, viscous_stress="rotation_free", datum="bubble", shifting=0.05,
                  description=DESCRIPTION, background=1.0)
OPTIONS = options_for(CASE)


def build(**given):
    return build_bubble(CASE, given)
