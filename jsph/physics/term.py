"""A physics term: one pair's contribution, the neighbours it sees, and the quantity it produces.

A term is a small ``eqx.Module`` with

* ``pair(pi, pj, g, params)``: the value of ONE pair (scalars and [d] vectors; ``pi``/``pj`` are
  ``ParticleView``s of particle i and neighbour j, ``g`` the pair geometry, ``params`` the
  ``Params``), lifted over rows and neighbour slots by the scheme's pair stage;
* ``produces``: the name of the per-particle quantity it adds to: a field of ``Derivatives``
  (``density_rate``, ``acceleration``, ``energy_rate``, ``shift``) or the name of an auxiliary
  per-particle field that later stages read (e.g. a colour-gradient normal);
* ``neighbours``: which neighbours j contribute (a pair mask): ``"all"``, ``"fluid"`` (j is a fluid
  particle), ``"same_material"`` (j fluid of i's material), ``"other_material"``;
* ``row_scale(pi, params, dt)`` (optional): a per-row factor applied after the neighbour sum
  (e.g. the shifting prefactor -Ma c0 dt (2 h_i)^2 / h_i; dt is the step of the evaluation, 0 at init).

The rows a term acts on are those of its stage (``scheme.stages.PairStage.rows``).
"""

from __future__ import annotations

import abc
from typing import ClassVar

import equinox as eqx
import jax.numpy as jnp

NEIGHBOUR_MASKS = ("all", "fluid", "same_material", "other_material")


class AbstractTerm(eqx.Module):
    """Base class of pair terms (see the module docstring)."""

    produces: eqx.AbstractClassVar[str]
    neighbours: eqx.AbstractClassVar[str]
    #: False for a correction that is not a force between particles (it exerts no reaction on a rigid body)
    is_force: ClassVar[bool] = True
    #: auxiliary fields the term reads that an earlier stage must make (``scheme.wcsph.wcsph_stages`` adds it)
    reads: ClassVar[tuple[str, ...]] = ()

    @abc.abstractmethod
    def pair(self, pi, pj, g, params):
        """One pair's contribution to ``produces`` of particle i."""

    def row_scale(self, pi, params, dt):
        """Per-row factor applied to the neighbour sum (None: 1); ``dt`` the step of this evaluation."""
        return None

    @property
    def name(self) -> str:
        return type(self).__name__

    def masked_pair(self, pi, pj, g, params):
        """``pair`` times the neighbour mask (exactly zero for excluded neighbours)."""
        value = self.pair(pi, pj, g, params)
        mask = neighbour_mask(self.neighbours, pi, pj)
        return value if mask is None else mask * value


def neighbour_mask(which: str, pi, pj):
    """1.0 where neighbour j contributes to row i, 0.0 elsewhere (None: every neighbour)."""
    if which == "all":
        return None
    if which == "fluid":
        return pj.fluid
    same = (pi.material == pj.material).astype(pj.fluid.dtype)
    if which == "same_material":
        return pj.fluid * same
    if which == "other_material":
        return pj.fluid * (1.0 - same)
    raise ValueError(f"neighbours: must be one of {NEIGHBOUR_MASKS}, got {which!r}")


def dot(a, b):
    """a . b of two [d] vectors (or row-wise for [d, d] @ [d]) as a sum of products. Inside the lifted pair
    sum ``jnp.dot`` of [d] vectors becomes a batched ``dot_general`` that XLA's CPU backend runs as a
    separate, unfused kernel (0.3 ms per step each on the 10k Taylor-Green, ``jax.profiler``); a
    multiply-add fuses with the rest of the pair term."""
    return jnp.sum(a * b, axis=-1)


def total(values):
    """Sum of a list of equally shaped pair values (kept as a Python sum so XLA fuses it)."""
    out = values[0]
    for v in values[1:]:
        out = out + v
    return jnp.asarray(out)
