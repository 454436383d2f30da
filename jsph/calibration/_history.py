"""Calibration history on the host: one row per iteration, saved as JSON + CSV, and its plot."""

from __future__ import annotations

import csv
import json
import os

import numpy as np


def flat_values(values: dict) -> dict:
    """{'h_ratio': 1.3, 'c0': [10.0]} -> {'h_ratio': 1.3, 'c0[0]': 10.0} (CSV columns)."""
    out = {}
    for k, v in values.items():
        a = np.asarray(v, np.float64)
        if a.ndim == 0:
            out[k] = float(a)
        else:
            for i, x in enumerate(a.ravel()):
                out[f"{k}[{i}]"] = float(x)
    return out


def save_history(rows: list[dict], meta: dict, out_dir: str, stem: str) -> tuple[str, str]:
    """Write ``stem.json`` (meta + rows) and ``stem.csv`` (rows, flattened) into ``out_dir``."""
    os.makedirs(out_dir, exist_ok=True)
    json_path = os.path.join(out_dir, f"{stem}.json")
    csv_path = os.path.join(out_dir, f"{stem}.csv")
    with open(json_path, "w") as f:
        json.dump({**meta, "history": rows}, f, indent=1, default=_jsonable)
    flat = [{"iteration": r["iteration"], "loss": r["loss"], **flat_values(r["params"]),
             **{f"grad_{k}": v for k, v in flat_values(r["grads"]).items()}, "seconds": r["seconds"]} for r in rows]
    cols = list(flat[0]) if flat else ["iteration", "loss"]
    with open(csv_path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols)
        w.writeheader()
        w.writerows(flat)
    return json_path, csv_path


def plot_history(rows: list[dict], path: str, title: str = "", sweep: tuple | None = None) -> str:
    """Loss and parameter values against iteration (+ an optional brute-force sweep (x, loss, name))."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    it = [r["iteration"] for r in rows]
    flat = [flat_values(r["params"]) for r in rows]
    names = list(flat[0]) if flat else []
    n = 2 + (sweep is not None)
    fig, ax = plt.subplots(1, n, figsize=(4.2 * n, 3.4))
    ax[0].semilogy(it, [r["loss"] for r in rows], "o-", ms=3)
    ax[0].set_xlabel("iteration")
    ax[0].set_ylabel("loss")
    for k in names:
        ax[1].plot(it, [f[k] for f in flat], "o-", ms=3, label=k)
    ax[1].set_xlabel("iteration")
    ax[1].set_ylabel("parameter")
    ax[1].legend()
    if sweep is not None:
        x, y, name = sweep
        ax[2].semilogy(x, y, "s-", ms=3, label="batched sweep")
        if name in names:
            ax[2].semilogy([f[name] for f in flat], [r["loss"] for r in rows], "o", ms=3, alpha=0.6,
                           label="calibration iterates")
            ax[2].axvline(flat[-1][name], color="k", lw=0.8, ls="--")
        ax[2].set_xlabel(name)
        ax[2].set_ylabel("loss")
        ax[2].legend()
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _jsonable(v):
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    return str(v)
