"""Error flags -> words: the one place where overflow and blow-up bits become messages.

Flags travel as data (``StepInfo.bad``, ``StepInfo.overflow``, ``NeighborList.overflow``); the host
boundary (``rollout``, ``run_batch``, ``calibrate``, the driver) calls these to decide and to raise.
"""

from __future__ import annotations

import numpy as np

from ..integrator.flags import BAD_NAMES
from ..neighbors import describe_overflow


class SimulationError(RuntimeError):
    """A run stopped: blow-up (non-finite values, particles outside the domain, density out of band)
    or an error flag that the caller asked to raise."""


class RolloutError(SimulationError):
    """A non-traced ``rollout``/``run_batch`` ended with an error flag set (neighbour overflow or blow-up)."""


def describe_bad(code: int) -> str:
    names = [name for bit, name in BAD_NAMES.items() if int(code) & bit]
    return ", ".join(names) if names else "none"


def first_step(bits) -> int:
    """0-based index of the first non-zero entry of ``bits`` [n] (host), or -1."""
    nz = np.flatnonzero(np.asarray(bits) != 0)
    return int(nz[0]) if nz.size else -1


def blew_up_first(infos) -> bool:
    """A blow-up flagged before (or without) the first neighbour overflow: report it, do not reallocate
    (the overflow is then a consequence of the blow-up: particles clumping)."""
    kb, ko = first_step(infos.bad), first_step(infos.overflow)
    return kb >= 0 and (ko < 0 or kb <= ko)


def needs_reallocation(overflow: int, infos) -> bool:
    """The one rule for every host boundary: grow the neighbour list and rerun when the list overflowed
    and no blow-up came first (a blow-up before the overflow is reported, not retried)."""
    return bool(overflow) and not blew_up_first(infos)


def blowup_message(infos, step_offset: int = 0) -> str | None:
    """'blow-up at step S (t = T): what, N particles affected', or None if no step flagged one."""
    k = first_step(infos.bad)
    if k < 0:
        return None
    return (f"blow-up at step {step_offset + k + 1} (t = {float(np.asarray(infos.time)[k]):.6g}): "
            f"{describe_bad(int(np.asarray(infos.bad)[k]))}, {int(np.asarray(infos.n_bad)[k])} particles affected")


def overflow_message(code: int, step: int | None = None, capacity: str = "") -> str:
    """'neighbour list full (what) at step S: ...' for the overflow bits ``code``."""
    where = f" at step {step}" if step is not None and step > 0 else ""
    cap = f" (allocated for {capacity})" if capacity else ""
    return f"neighbour list full ({describe_overflow(code)}){where}{cap}"


def rollout_error(overflow: int, bad: int, infos, capacity: str = "") -> str | None:
    """The message for a finished rollout's flags (None if clean); a blow-up at or before the first
    overflow is reported as the blow-up."""
    if bad and (not overflow or blew_up_first(infos) or first_step(infos.overflow) < 0):
        msg = blowup_message(infos) or f"blow-up: {describe_bad(bad)}"
        return msg + (f" (then also a neighbour overflow: {describe_overflow(overflow)})" if overflow else "")
    if overflow:
        k = first_step(infos.overflow)
        return (overflow_message(overflow, k + 1 if k >= 0 else None, capacity)
                + "; pass a larger capacity_h_ratio or neighbor_slack (nothing was truncated silently: this "
                  "result is invalid)")
    return None
