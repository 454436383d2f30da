"""Console messages and the progress bar of a run (host side, plain words, no warnings).

* ``overflow_message(old_k, new_k, time, ...)``: a neighbour reallocation in words;
* ``adjusted_message(name, asked, used, reason)``: an option the scene or the driver changed;
* ``validation_skipped_message(error)``: a run without the reference data;
* ``ProgressBar(t_end)``: simulated-time progress that ends exactly at 100 % (the bar's total is
  the time the run really reaches, updates are clamped to it), never prints a ``TqdmWarning``, and
  uses the notebook widget only where ipywidgets is installed.
"""

from __future__ import annotations

import math
import sys


def _num(v: float) -> str:
    return f"{v:.4g}"


def overflow_message(old_k: int, new_k: int, time: float, *, what: str = "", rerun: str = "the last chunk") -> str:
    """E.g. ``neighbour list full (32 per particle) at t = 0.016 s: enlarged to 40, rerunning the last chunk``.

    ``what``: the overflow kinds other than the neighbour count (``describe_overflow(code)``, e.g.
    "cell/leaf occupancy"); they are named after the K change."""
    others = [w.strip() for w in what.split(",") if w.strip() and w.strip() not in ("neighbours per particle", "none")]
    if new_k != old_k:
        head = f"neighbour list full ({old_k} per particle) at t = {_num(time)} s: enlarged to {new_k}"
        if others:
            head += f"; also enlarged: {', '.join(others)}"
    else:
        head = (f"neighbour search capacity exceeded ({', '.join(others) or 'search buffers'}) at t = {_num(time)} s: "
                f"enlarged (still {new_k} neighbours per particle)")
    return f"{head}, rerunning {rerun}"


def adjusted_message(name: str, asked: float, used: float, reason: str = "") -> str | None:
    """E.g. ``dx 0.006 was adjusted to 0.005715 (the column width a = 0.05715 is a whole number of
    particles)``; None when nothing changed (relative difference below 1e-12)."""
    if asked == used or (asked and abs(used - asked) <= 1e-12 * abs(asked)):
        return None
    text = f"{name} {_num(asked)} was adjusted to {used:.7g}"
    return text + (f" ({reason})" if reason else "")


def validation_skipped_message(error: BaseException | str) -> str:
    return (f"validation skipped: {error}. The results are complete; to compare with the published data, "
            "set JSPH_REFERENCE to a copy of the shared/reference folder")


def _tqdm_class(notebook: bool | None):
    """tqdm's notebook bar only where it can draw (ipywidgets importable), else the text bar."""
    from tqdm.std import tqdm as text_tqdm

    if notebook is False:
        return text_tqdm
    try:
        from IPython import get_ipython

        in_kernel = get_ipython() is not None and "IPKernelApp" in get_ipython().config
    except Exception:  # IPython missing or not a kernel
        in_kernel = False
    if not in_kernel and notebook is None:
        return text_tqdm
    try:
        import ipywidgets  # noqa: F401
        from tqdm.notebook import tqdm as nb_tqdm
    except Exception:
        return text_tqdm
    return nb_tqdm


class ProgressBar:
    """Progress in simulated time: ``update_to(t)``, ``write(msg)``, ``close()`` (ends at 100 %).

    ``t_end`` should be the time the run really reaches (after rounding to whole chunks); a time
    past it is clamped, and ``close(t)`` sets the bar to exactly its total."""

    def __init__(self, t_end: float, *, enabled: bool = True, file=None, notebook: bool | None = None, desc: str = ""):
        self.total = float(t_end)
        self.bar = None
        self.file = file or sys.stderr
        if enabled:
            cls = _tqdm_class(notebook)
            self.bar = cls(total=self.total, unit="s(sim)", file=self.file, desc=desc or None, leave=True,
                           bar_format="{l_bar}{bar}| t={n:.4g}/{total:.4g} s [{elapsed}<{remaining}]")

    def update_to(self, t: float):
        if self.bar is None or not math.isfinite(t):
            return
        t = min(max(float(t), 0.0), self.total)
        if t > self.bar.n:
            self.bar.update(t - self.bar.n)

    def write(self, msg: str):
        if self.bar is None:
            print(msg, file=self.file)
        else:
            self.bar.write(msg, file=self.file)

    def close(self, t: float | None = None):
        if self.bar is None:
            return
        if t is not None and t >= self.total * (1 - 1e-9):
            self.bar.n = self.total  # exactly 100 %: no float residue
            self.bar.refresh()
        self.bar.close()
        self.bar = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
