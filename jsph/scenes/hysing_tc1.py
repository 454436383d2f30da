"""Hysing et al. (2009) rising bubble, test case 1: density ratio 10 (1000/100), viscosity ratio 10,
sigma = 24.5, g = 0.98 (Re = 35, Eo = 10); box [0,1] x [0,2], r0 = 0.25 at (0.5, 0.5), no-slip top and
bottom, free-slip sides, t_end = 3. Parameters: ``../shared/reference/01_rising_bubble_hysing/
hysing2009_setup_parameters.csv`` (Table I of the paper). Validation (``experiments/validate_bubble.py``):
centroid y_c(t), rise velocity v(t), circularity c(t) against the MooNMD level-4 series and the finest-grid
values (c_min 0.9013, v_max 0.2417, y_c(3) 1.0813). Default dx = r0/10; ``--graded R`` refines the rise path
(x in [0.175, 0.825], y in [0.15, 1.4]: the bubble at t = 3 reaches 1.29) and grades the rest.
Formulation defaults (session 24, docs/multiphase.md): the rotation-free viscous stress (the full stress
div(mu (grad v + grad v^T)) of a fluid with a viscosity jump), the pressure's zero at the bubble's starting
height (``datum="bubble"``) and delta+-SPH shifting Ma 0.05 (on the liquid's sound speed, session 25): y_c(3)
-0.75 / +0.09 / -0.12 % at r0/dx = 10 / 20 / 40 against -2.1 / -1.8 / -1.7 % with the Laplacian form and the
datum at the top (``--set viscous_stress=laplacian --set datum=top --set shifting=0``).
"""

from __future__ import annotations

from ._bubble import BubbleCase, build_bubble, options_for

DESCRIPTION = "2D rising bubble, Hysing et al. (2009) test case 1 (1000/100, sigma 24.5)"
CASE = BubbleCase(name="hysing_tc1", dim=2, size=(1.0, 2.0), centres=((0.5, 0.5),), radius=0.25,
                  rho=(1000.0, 100.0), mu=(10.0, 1.0), sigma=24.5, g=0.98, t_end=3.0, free_slip_axes=(0,),
                  path_top=1.4, resolution=10.0, viscous_stress="rotation_free", datum="bubble", shifting=0.05,
                  description=DESCRIPTION)
OPTIONS = options_for(CASE)


def build(**given):
    return build_bubble(CASE, given)
