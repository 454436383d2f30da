"""Stoker (1957) dam break on a wet bed: the shallow-water Riemann problem (host side, pure NumPy).

Still water of depth H for x < 0 and of depth d (0 < d < H) for x > 0, released at t = 0 (x from the
gate). The solution is a rarefaction running upstream, a constant state (h_m, u_m) and a bore of speed
U running downstream (Stoker 1957, ch. 10.8; e.g. Chanson 2006, Wu & Chen 1999):

  rarefaction (Riemann invariant from the still column):   u_m + 2 sqrt(g h_m) = 2 sqrt(g H)
  bore (Rankine-Hugoniot, mass and momentum):              h_m / d = (sqrt(1 + 8 U^2 / (g d)) - 1) / 2,
                                                           u_m = U (1 - d / h_m)

One equation in U, f(U) = u_m(U) + 2 sqrt(g h_m(U)) - 2 sqrt(g H) = 0, monotone on
sqrt(g d) < U < 2 sqrt(g H) (f < 0 at the lower end, > 0 at the upper), solved by bisection.
Limits: d -> H gives U -> sqrt(g H) (a sound wave); d -> 0 gives U -> 2 sqrt(g H) (Ritter's dry-bed
front), slowly (the bore height h_m - d goes to 0 like the inverse of log(H/d)).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np


class StokerState(NamedTuple):
    """Scaled by H and sqrt(g H): bore speed U, middle depth h_m, middle velocity u_m."""

    bore_speed: float
    depth: float
    velocity: float


def _middle(U: float, r: float) -> tuple[float, float]:
    """(h_m, u_m) behind a bore of speed U running into still water of depth r (units H, sqrt(g H))."""
    hm = r * (math.sqrt(1.0 + 8.0 * U * U / r) - 1.0) / 2.0
    return hm, U * (1.0 - r / hm)


def stoker(depth_ratio: float) -> StokerState:
    """The bore of the wet-bed dam break for depth_ratio = d / H in (0, 1), in units of H and sqrt(g H).

    Bisection on f(U) above (100 halvings of [sqrt(r), 2]: to round-off)."""
    r = float(depth_ratio)
    if not (math.isfinite(r) and 0.0 < r < 1.0):
        raise ValueError(f"depth_ratio: {depth_ratio!r} is out of range; valid: 0 < d/H < 1")

    def f(U):
        hm, um = _middle(U, r)
        return um + 2.0 * math.sqrt(hm) - 2.0

    lo, hi = math.sqrt(r), 2.0
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if f(mid) < 0 else (lo, mid)
    U = 0.5 * (lo + hi)
    hm, um = _middle(U, r)
    return StokerState(U, hm, um)


def stoker_depth(x, t: float, depth_ratio: float) -> np.ndarray:
    """Water depth h(x, t) / H of the solution (x / H from the gate, t in sqrt(H / g); t > 0), [N]:
    H upstream of the rarefaction head x = -t, the fan h = (2 - x / t)^2 / 9, the middle state
    h_m up to the bore x = U t, then d."""
    s = stoker(depth_ratio)
    x = np.asarray(x, np.float64)
    xi = x / float(t)
    fan = (2.0 - xi) ** 2 / 9.0
    tail = s.velocity - math.sqrt(s.depth)  # the fan's downstream end, x / t = u_m - sqrt(h_m)
    return np.where(xi < -1.0, 1.0, np.where(xi < tail, fan, np.where(xi < s.bore_speed, s.depth,
                                                                         float(depth_ratio))))


def reflection_catches_bore(depth_ratio: float, column_length: float) -> float:
    """Time (in sqrt(H / g)) at which the rarefaction, reflected from the back wall of a column
    ``column_length`` (in H) long, overtakes the bore: the end of the Stoker solution at the bore.

    The reflected head leaves the wall x = -l at t = l, crosses the fan along dx/dt = u + c =
    4/3 + x / (3 t) (so x = 2 t - 3 l^(2/3) t^(1/3)), then runs through the middle state at
    u_m + sqrt(h_m) until it meets x = U t."""
    s = stoker(depth_ratio)
    ell = float(column_length)
    tail = s.velocity - math.sqrt(s.depth)
    # leaves the fan where x / t = tail: 2 - 3 (l / t)^(2/3) = tail
    t1 = ell / ((2.0 - tail) / 3.0) ** 1.5
    x1 = tail * t1
    speed = s.velocity + math.sqrt(s.depth)
    return t1 + (s.bore_speed * t1 - x1) / (speed - s.bore_speed)
