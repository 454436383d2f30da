"""Static block layout of the particle rows: [fluid blocks | wall blocks | body blocks].

Every consumer (pair stages, integrator, diagnostics, HDF5 output, resume, calibration targets)
reads row ranges from one ``Layout`` instead of slicing ``[:n_fluid]`` itself. A block is a
contiguous, named range of rows of one kind (``FLUID``, ``WALL``, ``BODY``); several blocks of a
kind are allowed (two fluid phases, a tank and an obstacle, two bodies) and stay contiguous by
kind, so "all fluid rows" is one slice.
"""

from __future__ import annotations

import equinox as eqx
import numpy as np

from .state import BODY, FLUID, KIND_NAMES, WALL

_ORDER = (FLUID, WALL, BODY)


class Block(eqx.Module):
    """Rows ``[start, stop)`` of kind ``kind`` named ``name`` (all static)."""

    name: str = eqx.field(static=True)
    kind: int = eqx.field(static=True)
    start: int = eqx.field(static=True)
    stop: int = eqx.field(static=True)

    @property
    def n(self) -> int:
        return self.stop - self.start

    @property
    def rows(self) -> slice:
        return slice(self.start, self.stop)


class Layout(eqx.Module):
    """The blocks of a particle set, ordered fluid, walls, bodies (static; hashable)."""

    blocks: tuple[Block, ...] = eqx.field(static=True)

    def __check_init__(self):
        pos, last_kind = 0, -1
        for b in self.blocks:
            if b.kind not in _ORDER:
                raise ValueError(f"layout: block {b.name!r} has unknown kind {b.kind}")
            if b.start != pos or b.stop < b.start:
                raise ValueError(f"layout: block {b.name!r} rows [{b.start}, {b.stop}) do not follow row {pos}")
            if last_kind >= 0 and _ORDER.index(b.kind) < _ORDER.index(last_kind):
                raise ValueError(f"layout: block {b.name!r} ({KIND_NAMES[b.kind]}) after a later kind; "
                                 "rows must be ordered fluid, walls, bodies")
            pos, last_kind = b.stop, b.kind
        names = [b.name for b in self.blocks]
        if len(set(names)) != len(names):
            raise ValueError(f"layout: block names must be unique, got {names}")

    @classmethod
    def from_counts(cls, n_fluid: int, n_wall: int = 0, n_body: int = 0) -> "Layout":
        """One block per kind named 'fluid', 'walls', 'bodies' (empty kinds are left out)."""
        return cls.from_blocks([("fluid", FLUID, n_fluid), ("walls", WALL, n_wall), ("bodies", BODY, n_body)])

    @classmethod
    def from_blocks(cls, spec) -> "Layout":
        """From (name, kind, count) triples in row order; zero-count blocks are dropped."""
        blocks, pos = [], 0
        for name, kind, count in spec:
            count = int(count)
            if count < 0:
                raise ValueError(f"layout: block {name!r} has a negative count {count}")
            if count:
                blocks.append(Block(name, int(kind), pos, pos + count))
                pos += count
        return cls(tuple(blocks))

    def _count(self, kind: int) -> int:
        return sum(b.n for b in self.blocks if b.kind == kind)

    @property
    def n(self) -> int:
        return self.blocks[-1].stop if self.blocks else 0

    @property
    def n_fluid(self) -> int:
        return self._count(FLUID)

    @property
    def n_wall(self) -> int:
        return self._count(WALL)

    @property
    def n_body(self) -> int:
        return self._count(BODY)

    @property
    def fluid(self) -> slice:
        return slice(0, self.n_fluid)

    @property
    def walls(self) -> slice:
        return slice(self.n_fluid, self.n_fluid + self.n_wall)

    @property
    def bodies(self) -> slice:
        return slice(self.n_fluid + self.n_wall, self.n)

    @property
    def boundary(self) -> slice:
        """Wall and body rows (both are dummy particles of the Adami et al. 2012 wall BC)."""
        return slice(self.n_fluid, self.n)

    def rows(self, which: str) -> slice:
        """Row slice for 'fluid', 'walls', 'bodies', 'boundary', 'all' or a block name."""
        if which in ("fluid", "walls", "bodies", "boundary"):
            return getattr(self, which)
        if which == "all":
            return slice(0, self.n)
        return self.block(which).rows

    def block(self, name: str) -> Block:
        for b in self.blocks:
            if b.name == name:
                return b
        raise ValueError(f"block: no block named {name!r}; blocks: {', '.join(b.name for b in self.blocks)}")

    def kinds(self) -> np.ndarray:
        """[N] int32 kind of every row (what ``Particles.kind`` must hold)."""
        out = np.zeros(self.n, np.int32)
        for b in self.blocks:
            out[b.rows] = b.kind
        return out

    def describe(self) -> list[dict]:
        """JSON-ready block table (HDF5 attrs, ``jsph options``)."""
        return [{"name": b.name, "kind": KIND_NAMES[b.kind], "start": b.start, "stop": b.stop} for b in self.blocks]
