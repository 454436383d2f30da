"""Neighbour searches behind one interface (``allocate`` on the host, ``update`` in jit).

All methods return the padded [N, K] ``NeighborList`` (see ``_list.py`` for why).
"""

from ._adt import BalancedADT
from ._all_pairs import AllPairs
from ._base import AbstractNeighborSearch
from ._improved_linked_list import ImprovedLinkedList
from ._linked_list import LinkedList
from ._list import (
    OVERFLOW_CELL,
    OVERFLOW_CELL_SIZE,
    OVERFLOW_NEIGHBORS,
    OVERFLOW_STACK,
    VARIABLE_H,
    NeighborList,
    describe_overflow,
)

METHODS = {
    "all_pairs": AllPairs,
    "linked_list": LinkedList,
    "improved_linked_list": ImprovedLinkedList,
    "adt": BalancedADT,
}


from .find_pairs import find_pairs  # noqa: E402  (uses METHODS)


def make_search(method: str, box, **kwargs) -> AbstractNeighborSearch:
    """The neighbour search named ``method`` (one of ``METHODS``) for ``box``."""
    if method not in METHODS:
        raise ValueError(f"nnps: unknown method {method!r}; valid: {', '.join(sorted(METHODS))}")
    return METHODS[method](box, **kwargs)


__all__ = ["AbstractNeighborSearch", "AllPairs", "BalancedADT", "ImprovedLinkedList", "LinkedList", "NeighborList",
           "METHODS", "find_pairs", "make_search", "describe_overflow", "OVERFLOW_CELL", "OVERFLOW_CELL_SIZE", "OVERFLOW_NEIGHBORS",
           "OVERFLOW_STACK", "VARIABLE_H"]
