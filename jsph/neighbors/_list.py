"""The neighbour format shared by every search method and consumed by the pair terms.

Format: a padded dense matrix ``idx`` [N, K] of int32 neighbour indices per particle, padded
with N (one past the last particle). Each unordered pair appears in both rows (i lists j and
j lists i); a particle does not list itself.

Why dense [N, K] and not a pair list: the pair terms then gather ``x[idx]`` ([N, K, d]) and
reduce with a row sum, with no scatter-add. On CPU (and GPU) XLA's scatter is several times
slower than gather + row reduction, and the row layout vectorises over K. The price is that each
pair is evaluated twice; the pair functions are written so that the two evaluations give
exactly opposite forces (momentum is conserved to round-off).
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp

#: bits of ``NeighborList.overflow``; the host driver reallocates the named capacity and redoes the work.
OVERFLOW_NEIGHBORS = 1  # a particle has more than K neighbours
OVERFLOW_CELL = 2  # a cell (cell list) or leaf bucket holds more particles than its capacity
OVERFLOW_CELL_SIZE = 4  # kappa * h grew beyond the cell size the grid was allocated with
OVERFLOW_STACK = 8  # tree traversal stack / frontier (ADT) too small
VARIABLE_H = 16  # linked_list given non-constant h without opting in

OVERFLOW_NAMES = {
    OVERFLOW_NEIGHBORS: "neighbours per particle",
    OVERFLOW_CELL: "cell/leaf occupancy",
    OVERFLOW_CELL_SIZE: "cell size (h grew)",
    OVERFLOW_STACK: "tree traversal stack",
    VARIABLE_H: "linked_list used with variable h",
}


def describe_overflow(code: int) -> str:
    names = [name for bit, name in OVERFLOW_NAMES.items() if int(code) & bit]
    return ", ".join(names) if names else "none"


class NeighborList(eqx.Module):
    """Padded neighbour matrix plus what ``update`` needs to decide on a rebuild.

    idx [N, K] int32 (pad = N); reference_position [N, d] and reference_h [N]: the state at the
    last build (Verlet skin test); overflow: int32 bitmask (OVERFLOW_*), sticky until reallocation;
    n_builds: int32, number of builds since allocation (diagnostic);
    capacity: static, method-specific capacities (hashable tuple), changed only by reallocation.
    """

    idx: jnp.ndarray
    reference_position: jnp.ndarray
    reference_h: jnp.ndarray
    overflow: jnp.ndarray
    n_builds: jnp.ndarray
    capacity: tuple = eqx.field(static=True)

    @property
    def max_neighbors(self) -> int:
        return self.idx.shape[1]

    @property
    def mask(self):
        """[N, K] bool: True where the slot holds a real neighbour."""
        return self.idx < self.idx.shape[0]
