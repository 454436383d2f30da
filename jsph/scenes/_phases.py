"""A second phase inside the fluid: ``SceneBuilder.phase`` moves the fluid particles in a region (a bubble,
a droplet) into another material, with its own initial pressure/density and mass (multiphase scenes)."""

from __future__ import annotations

import numpy as np

from ._parts import FluidPart, initial_density


def inside_spheres(centres, radius):
    """inside(x) -> [N] bool: within ``radius`` of any of ``centres`` ([k, d] or one [d] point)."""
    c = np.atleast_2d(np.asarray(centres, np.float64))
    r = float(radius)
    if not (np.isfinite(r) and r > 0):
        raise ValueError(f"radius: must be a finite number > 0, got {radius!r}")

    def inside(x):
        d2 = np.sum((np.asarray(x)[:, None, :] - c[None]) ** 2, axis=-1)
        return np.any(d2 < r * r, axis=1)

    return inside


class PhaseMixin:
    """``phase`` for :class:`jsph.scenes.SceneBuilder`."""

    def phase(self, inside, material: int, *, pressure=None, density=None, mass: str = "initial") -> int:
        """Move the fluid particles for which ``inside(position) -> [N] bool`` holds into ``material``; returns
        how many moved (a ValueError if none). ``pressure`` (callable position -> [N], without the background
        pressure) or ``density`` (as in :meth:`fluid`) set their initial density with the new material's EOS;
        masses are rho_initial spacing^d ("initial") or rho0 spacing^d ("reference")."""
        mi = self._material_index(material)
        m = self.materials[mi]
        if mass not in ("initial", "reference"):
            raise ValueError(f"mass: must be 'initial' or 'reference', got {mass!r}")
        moved = []
        for part in self.fluids:
            sel = np.asarray(inside(part.position), bool)
            if sel.shape != (len(part.position),):
                raise ValueError(f"inside: must return one bool per particle, got shape {sel.shape}")
            if sel.any():
                moved.append((part.position[sel], part.spacing[sel], part.velocity[sel], part.lo, part.hi))
                part.keep(~sel)
        if not moved:
            raise ValueError(f"phase: no fluid particle is inside the region of material {mi}; add the fluid "
                             "first, then the phase inside it")
        x = np.concatenate([a[0] for a in moved])
        s = np.concatenate([a[1] for a in moved])
        v = np.concatenate([a[2] for a in moved])
        rho = initial_density(x, m, density, pressure, float(x[:, -1].max()), self.gravity)
        rho_mass = rho if mass == "initial" else np.full(len(x), m.rho0)
        lo = np.min([a[3] for a in moved], axis=0)
        hi = np.max([a[4] for a in moved], axis=0)
        self.fluids = [f for f in self.fluids if len(f.position)]
        self.fluids.append(FluidPart(x, s, rho, rho_mass, v, mi, lo, hi))
        return len(x)
