"""Neighbour-search efficiency: the seed's comparison (Shi et al. 2017) reproduced, with peers.

    taskset -c 1 python experiments/bench_nnps.py            # full table + sweep (~30 min, 2 busy cores)
    taskset -c 1 python experiments/bench_nnps.py --quick    # the 300x300 models + 200k (the targets)
    taskset -c 1 python experiments/bench_nnps.py --interleaved-only   # ADT models round-robin (~5 min)
    python experiments/bench_nnps.py --no-peers              # jsph only
    python experiments/bench_nnps.py --worker model2@300 adt --profile   # one measurement (JSON line)

Point sets (``make_points``; h = 1.23 dx, kappa = 2; ``jsph.geometry.seed_nnps_model``: a
tensor-product lattice whose spacing grows geometrically along every axis from dx_min to dx_max,
dx of a particle = the geometric mean of its cell widths):

* ``uniform@S``: S x S lattice (ratio 1); ``model1@S``: dx 0.002..0.01 (ratio 5, the seed's
  Model 1 at S = 300); ``model2@S``: dx 0.001..0.1 (ratio 100, Model 2); ``uniform3d@S`` and
  ``model1_3d@S``: the same in 3D (S^3 particles).
* main cases: the three seed models at 300 x 300, uniform at 448 x 448 (200 704 particles: the
  issue's octree / PySPH targets), 3D uniform and ratio 5 at 46^3 (97 336);
* N sweep: uniform at S = 32, 100, 300, 448, 1000 (10^3 .. 10^6) with every method, and ratio 5
  at S = 32, 100, 300, 1000 with the ADT and the peers (the uniform and ratio-5 sweep points at
  300 and 448 are the main cases).

Methods: jsph ``adt``, ``improved_linked_list``, ``linked_list`` (constant h only; on graded sets it
refuses, and its opt-in run with h_const = median h is scored by the exact pairs it misses) and
``all_pairs`` (N <= 10^4: O(N^2)); peers on the same points in the same run: PySPH 1.0b2
LinkedListNNPS / OctreeNNPS and scipy cKDTree with per-particle radius
(``../shared/peers/pysph_nnps.py``, one thread, float64) and jax-md's cell list
(``partition.neighbor_list``, Dense, constant h only). A method that would take minutes at some
size is skipped there, with the reason written in the table (``SKIPS``).

Timing (every measurement in its own process): jsph ``allocate`` (sizing + compilation) untimed;
the jitted full rebuild ``search.build`` (what ``update`` runs) called once to warm up, then REPS
times: median. "build" and "query" are jitted halves timed the same way (ADT: build = presort +
median partitions + leaf tables + node boxes, query = traversal + pair tests + compaction; cell
lists: build = binning (+ pair words on the block path), query = the rest). Crowded cell lists
(generic path, ~N * 3^d * C candidate tests, minutes per call) are compiled ahead and run once
per stage (``SLOW_TESTS``). jsph runs in float32 (its default). Run the whole script under
``taskset -c 1``: the workers and peers inherit the affinity, XLA then runs on that one core.
The load (``os.getloadavg``) is recorded at the start and end of every case.

Flatness check (``INTERLEAVED``, at the end of the full run): the ADT on the 300 x 300 models
(and on the 3D pair) in one process, builds timed round-robin, so that the ratio between the
models does not depend on how the load of a shared machine changed between processes.

Writes docs/tables/bench_nnps.md (+ .json) and docs/figures/bench_nnps_sweep.png and prints the
tables and the measured ratios against the issue's targets.
"""

from __future__ import annotations

import _timing_env  # noqa: F401,I001  (first: no persistent compilation cache in timed runs)

import argparse
import importlib.util
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
PEERS = os.path.join(ROOT, "..", "shared", "peers")
TABLE = os.path.join(ROOT, "docs", "tables", "bench_nnps.md")
RAW = os.path.join(ROOT, "docs", "tables", "bench_nnps.json")
FIG = os.path.join(ROOT, "docs", "figures", "bench_nnps_sweep.png")
KAPPA, HDX = 2.0, 1.23
RATIOS = {"uniform": 1.0, "model1": 5.0, "model2": 100.0, "uniform3d": 1.0, "model1_3d": 5.0}
#: candidate tests per call above which a crowded cell list runs each stage once (no repeats)
SLOW_TESTS = 2e8

CASES_MAIN = ["uniform@300", "model1@300", "model2@300", "uniform@448", "uniform3d@46", "model1_3d@46"]
CASES_SWEEP = ["uniform@32", "uniform@100", "uniform@1000", "model1@32", "model1@100", "model1@1000"]
CASES_QUICK = ["uniform@300", "model1@300", "model2@300", "uniform@448"]
#: ADT builds timed round-robin in one process (``interleaved_worker``): the ratio targets
INTERLEAVED = [["uniform@300", "model1@300", "model2@300"], ["uniform3d@46", "model1_3d@46"]]
JSPH = ["adt", "improved_linked_list", "linked_list", "all_pairs"]
COLS = JSPH + ["pysph:LinkedListNNPS", "pysph:OctreeNNPS", "pysph:cKDTree", "jaxmd_cell_list"]
NAMES = {
    "adt": "jsph B-ADT",
    "improved_linked_list": "jsph improved LL",
    "linked_list": "jsph linked list",
    "all_pairs": "jsph all-pair",
    "pysph:LinkedListNNPS": "PySPH linked list",
    "pysph:OctreeNNPS": "PySPH octree",
    "pysph:cKDTree": "scipy cKDTree",
    "jaxmd_cell_list": "jax-md cell list",
}


# ---- point sets ------------------------------------------------------------------------------
def parse_case(case: str):
    """'model1@300' -> (kind, n_side, dim, ratio)."""
    kind, _, size = case.partition("@")
    return kind, int(size), (3 if kind.endswith("3d") else 2), RATIOS[kind]


def make_points(case: str):
    """(x [N, d] float64, h [N] float64) for a case name: h = 1.23 dx."""
    from jsph.geometry import seed_nnps_model

    _, n_side, dim, ratio = parse_case(case)
    dx_min = 0.001 if ratio == 100.0 else 0.002
    gs = seed_nnps_model(ratio, n_side=n_side, dx_min=dx_min, dim=dim)
    return gs.position, HDX * gs.spacing


def skip_reason(case: str, method: str) -> str | None:
    """Why ``method`` is not run on ``case`` (None: it runs). Reasons are quoted in the table."""
    _, n_side, dim, ratio = parse_case(case)
    n = n_side**dim
    if ratio > 1 and case not in CASES_MAIN and method in JSPH[1:]:
        return "graded sweep: ADT and peers only (cell lists at ratio 5: the 300 x 300 row)"
    if method == "all_pairs" and n > 10_000:
        return "O(N^2): > 10^4 particles"
    if method == "improved_linked_list" and ratio > 1 and (n > 200_000 or dim == 3):
        return "crowded cells (C ~ ratio^d): minutes per call"
    if method == "linked_list" and ratio > 1 and n > 200_000:
        return "opt-in (misses pairs) scored at 300 x 300 only"
    if method == "jaxmd_cell_list" and ratio > 1:
        return "constant h only"
    if method == "jaxmd_cell_list" and importlib.util.find_spec("jax_md") is None:
        return "skip (pip install 'jsph[jaxmd]': the comparison extra)"
    return None


# ---- jsph worker -------------------------------------------------------------------------------
def _timeit(f, args, reps):
    """Median wall time of f(*args) over reps calls, after one warm-up call."""
    import jax

    jax.block_until_ready(f(*args))
    ts = []
    for _ in range(reps):
        t0 = time.perf_counter()
        jax.block_until_ready(f(*args))
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def _once(compiled, args):
    import jax

    t0 = time.perf_counter()
    out = jax.block_until_ready(compiled(*args))
    return time.perf_counter() - t0, out


def _search_for(case, method, x64, h64):
    import numpy as np

    from jsph.neighbors import make_search
    from jsph.space import Box

    margin = KAPPA * h64.max()
    box = Box(x64.min(0) - margin, x64.max(0) + margin)
    kw = {}
    if method == "linked_list" and np.ptp(h64) > 1e-6 * h64.max():
        kw = {"allow_variable_h": True, "h_const": float(np.median(h64))}
    return make_search(method, box, kappa=KAPPA, **kw), kw


def _is_slow(search, method, n, dim, capacity):
    if method not in ("linked_list", "improved_linked_list"):
        return False
    return capacity[0] > 32 and n * 3**dim * capacity[0] > SLOW_TESTS


def _slow_cell_list(search, x, h, out):
    """Crowded cell list: stage 1 (sort + counts) and stage 2 (filter + compaction) compiled ahead,
    each run once; total = stage 1 + stage 2 (what ``build`` runs)."""
    import jax
    import numpy as np

    cap = search._initial_capacity(np.asarray(x), np.asarray(h))
    prep = jax.jit(lambda x, h: search._prepare(x, h, cap)[0])
    out["build_s"] = _timeit(prep, (x, h), 3)
    t1, (data, counts, overflow, _) = _once(
        jax.jit(lambda x, h: search._pairs(x, h, cap)).lower(x, h).compile(), (x, h)
    )
    if int(overflow) & ~1:
        raise RuntimeError(f"slow path: initial capacity {cap} overflowed ({int(overflow)})")
    k = max(1, int(math.ceil(1.25 * int(np.max(counts)))))
    t2, idx = _once(jax.jit(lambda d: search._compact(d, x, h, cap, k)).lower(data).compile(), (data,))
    out.update(
        total_s=t1 + t2,
        query_s=t1 + t2 - out["build_s"],
        capacity=list(cap),
        K=k,
        reps=1,
        split="build = cell sort; query = stage 1 + stage 2 - build (each stage run once)",
    )
    return np.asarray(idx)


def _cell_split(search, x, h, nbrs, reps, out):
    import jax

    cap = nbrs.capacity
    if cap[0] <= 32:  # block path: binning + pair words vs compaction
        s1 = jax.jit(lambda x, h: search._pairs(x, h, cap)[0])
        data = s1(x, h)
        out["build_s"] = _timeit(s1, (x, h), reps)
        out["query_s"] = _timeit(
            jax.jit(lambda d: search._compact(d, x, h, cap, nbrs.max_neighbors)), (data,), reps
        )
        out["split"] = "build = binning + pair words, query = compaction"
    else:
        out["build_s"] = _timeit(jax.jit(lambda x, h: search._prepare(x, h, cap)[0]), (x, h), reps)
        out["query_s"] = max(0.0, out["total_s"] - out["build_s"])
        out["split"] = "build = cell sort, query = total - build"


def _adt_split(search, x, h, nbrs, reps, out, profile: bool):
    """ADT build (tree) vs query (traversal + pair tests + compaction), and optionally the profile
    of every part, each jitted and timed alone."""
    import jax
    import jax.numpy as jnp

    from jsph.neighbors._adt import tree_layout
    from jsph.neighbors._blocks import block_compact, block_tables, block_words

    n = x.shape[0]
    levels, s, p = tree_layout(n, search.leaf_size)
    f_cap, k = nbrs.capacity[0], nbrs.max_neighbors

    def tree(x, h):
        xw = search.box.wrap(x)
        perm = search._build_tree(xw, levels, s, p)
        tables = block_tables(xw, h, perm.reshape(2**levels, s), n)
        return perm, tables, search._node_boxes(*tables, levels, n)

    def query(perm, tables, boxes):
        nbr_leaf, _, _ = search._traverse(*boxes, levels, f_cap)
        words = block_words(search, *tables, nbr_leaf, s, n)
        slot_of = jnp.zeros((p,), jnp.int32).at[perm].set(jnp.arange(p, dtype=jnp.int32))[:n]
        return block_compact(words, nbr_leaf, tables[2], slot_of, s, k)

    tj = jax.jit(tree)
    perm, tables, boxes = tj(x, h)
    out["build_s"] = _timeit(tj, (x, h), reps)
    out["query_s"] = _timeit(jax.jit(query), (perm, tables, boxes), reps)
    out["split"] = "build = sorts + partitions + node boxes, query = traversal + pair tests + compaction"
    out["tree"] = {"levels": levels, "leaf_slots": s, "frontier": f_cap}
    if not profile:
        return
    xw = search.box.wrap(x)
    prof = {
        "presort": _timeit(jax.jit(lambda x: search._build_tree(x, 0, p, p)), (xw,), reps),
        "tree (sorts + partitions)": _timeit(
            jax.jit(lambda x: search._build_tree(x, levels, s, p)), (xw,), reps
        ),
    }
    prof["partitions"] = prof["tree (sorts + partitions)"] - prof["presort"]
    prof["leaf tables + node boxes"] = _timeit(
        jax.jit(
            lambda x, h, perm: search._node_boxes(
                *block_tables(x, h, perm.reshape(2**levels, s), n), levels, n
            )
        ),
        (xw, h, perm),
        reps,
    )
    trav = jax.jit(lambda b: search._traverse(*b, levels, f_cap)[0])
    prof["traversal"] = _timeit(trav, (boxes,), reps)
    nbr_leaf = trav(boxes)
    wj = jax.jit(lambda t, nl: block_words(search, *t, nl, s, n))
    prof["pair tests (filter)"] = _timeit(wj, (tables, nbr_leaf), reps)
    words = wj(tables, nbr_leaf)
    slot_of = jnp.zeros((p,), jnp.int32).at[perm].set(jnp.arange(p, dtype=jnp.int32))[:n]
    prof["compaction"] = _timeit(
        jax.jit(lambda w, nl, t, so: block_compact(w, nl, t[2], so, s, k)),
        (words, nbr_leaf, tables, slot_of),
        reps,
    )
    out["profile"] = prof


def worker(case: str, method: str, reps: int, profile: bool, ref: str | None, save: str | None):
    """One jsph measurement; prints one JSON line."""
    import jax
    import jax.numpy as jnp
    import numpy as np

    x64, h64 = make_points(case)
    n, d = x64.shape
    search, kw = _search_for(case, method, x64, h64)
    out = {
        "case": case,
        "method": method,
        "n": n,
        "dim": d,
        "dtype": "float32",
        "affinity": sorted(os.sched_getaffinity(0)),
        "jax": jax.__version__,
        "reps": reps,
    }
    if kw:
        out["opt_in_h_const"] = kw["h_const"]
    x, h = jnp.asarray(x64, jnp.float32), jnp.asarray(h64, jnp.float32)
    guess = search._initial_capacity(x64, h64)
    if _is_slow(search, method, n, d, guess):
        idx = _slow_cell_list(search, x, h, out)
    else:
        t0 = time.perf_counter()
        nbrs = search.allocate(x, h)
        out["allocate_s"] = time.perf_counter() - t0
        out["capacity"], out["K"] = list(nbrs.capacity), nbrs.max_neighbors
        build = jax.jit(search.build)
        out["total_s"] = _timeit(build, (x, h, nbrs), reps)
        idx = np.asarray(build(x, h, nbrs).idx)
        if method == "adt":
            _adt_split(search, x, h, nbrs, reps, out, profile)
        elif method in ("linked_list", "improved_linked_list"):
            _cell_split(search, x, h, nbrs, reps, out)
    out["neighbours_per_particle"] = float((idx < n).sum() / n)
    out["max_neighbours"] = int((idx < n).sum(1).max(initial=0))
    if save:
        np.save(save, idx)
    if "opt_in_h_const" in out and ref and os.path.exists(ref):
        a, b = _pair_set(np.load(ref)), _pair_set(idx)
        out["exact_pairs"], out["missed_pairs"], out["spurious_pairs"] = len(a), len(a - b), len(b - a)
    print(json.dumps(out), flush=True)


def _pair_set(idx):
    """Set of i * N + j (i < j) from a padded [N, K] neighbour matrix."""
    import numpy as np

    n = idx.shape[0]
    rows = np.repeat(np.arange(n, dtype=np.int64), idx.shape[1])
    cols = idx.ravel().astype(np.int64)
    m = (cols < n) & (rows < cols)
    return set((rows[m] * n + cols[m]).tolist())


def interleaved_worker(cases: list[str], method: str, rounds: int):
    """One process, several point sets: the full build of each timed round-robin (``rounds``
    rounds, medians). Load changes on a shared machine then hit every case alike, so the ratios
    between cases are robust (separate processes can run minutes apart under different load)."""
    import jax
    import jax.numpy as jnp

    fns = {}
    for case in cases:
        x64, h64 = make_points(case)
        search, _ = _search_for(case, method, x64, h64)
        x, h = jnp.asarray(x64, jnp.float32), jnp.asarray(h64, jnp.float32)
        nbrs = search.allocate(x, h)
        build = jax.jit(search.build)
        jax.block_until_ready(build(x, h, nbrs))
        fns[case] = (build, (x, h, nbrs))
    ts = {c: [] for c in cases}
    for _ in range(rounds):
        for c, (f, args) in fns.items():
            t0 = time.perf_counter()
            jax.block_until_ready(f(*args))
            ts[c].append(time.perf_counter() - t0)
    print(
        json.dumps(
            {
                "method": method,
                "rounds": rounds,
                "cases": cases,
                "median_s": {c: statistics.median(v) for c, v in ts.items()},
                "min_s": {c: min(v) for c, v in ts.items()},
            }
        ),
        flush=True,
    )


def jaxmd_worker(case: str, reps: int):
    """jax-md's cell list (Dense neighbour list, cut-off kappa h) on a constant-h case."""
    import jax
    import jax.numpy as jnp
    import numpy as np
    from jax_md import partition, space

    x64, h64 = make_points(case)
    lo = x64.min(0)
    x = jnp.asarray(x64 - lo + KAPPA * h64.max(), jnp.float32)
    box_size = float((x64.max(0) - lo).max() + 2 * KAPPA * h64.max()) + 1e-6
    disp, _ = space.free()
    nfn = partition.neighbor_list(
        disp,
        jnp.float32(box_size),
        float(KAPPA * h64[0]),
        capacity_multiplier=1.25,
        format=partition.NeighborListFormat.Dense,
    )
    t0 = time.perf_counter()
    nb = nfn.allocate(x)
    alloc = time.perf_counter() - t0
    upd = jax.jit(nfn.update)
    total = _timeit(upd, (x, nb), reps)
    new = upd(x, nb)
    idx = np.asarray(new.idx)
    n = len(x64)
    print(
        json.dumps(
            {
                "case": case,
                "method": "jaxmd_cell_list",
                "n": n,
                "total_s": total,
                "allocate_s": alloc,
                "neighbours_per_particle": float((idx < n).sum() / n),
                "reps": reps,
                "split": "update only (no build/query split)",
                "overflow": bool(new.did_buffer_overflow),
            }
        ),
        flush=True,
    )


# ---- driver ------------------------------------------------------------------------------------
def run_json(cmd, timeout):
    t0 = time.time()
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"error": f"timeout after {timeout} s"}
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith("{")]
    if p.returncode or not lines:
        return {"error": (p.stderr or p.stdout)[-800:]}
    r = json.loads(lines[-1])
    r["wall_process_s"] = time.time() - t0
    return r


def run_pysph(venv, npz, reps, timeout):
    """PySPH LinkedListNNPS / OctreeNNPS and scipy cKDTree on the same points (one process)."""
    cmd = [
        os.path.join(venv, "bin", "python"),
        os.path.join(PEERS, "pysph_nnps.py"),
        npz,
        "--reps",
        str(reps),
    ]
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"error": f"timeout after {timeout} s"}
    res = {}
    for ln in p.stdout.splitlines():
        f = ln.split()
        if len(f) == 7 and f[0] == "pysph_nnps":
            res[f[1]] = {
                "n": int(f[2]),
                "build_s": float(f[3]),
                "query_s": float(f[4]),
                "total_s": float(f[5]),
                "neighbours_per_particle": float(f[6]) - 1.0,
                "reps": reps,
            }  # PySPH counts self
    if not res:
        res["error"] = p.stderr[-800:]
    return res


def pysph_venv():
    try:
        out = subprocess.run(
            ["bash", os.path.join(PEERS, "pysph.sh")], capture_output=True, text=True, timeout=900
        )
        v = out.stdout.strip().splitlines()[-1] if out.stdout.strip() else ""
        return v if v and os.path.isdir(v) else None
    except (OSError, subprocess.SubprocessError):
        return None


def _say(case, method, r):
    txt = f"total {r['total_s']:.4f} s" if "total_s" in r else r.get("error", r.get("skipped", ""))[:200]
    print(f"{case:14s} {method:22s} {txt}", flush=True)


def run_case(case, a, venv, tmp):
    """Every method on one case; returns the case's result dict."""
    import numpy as np

    x, h = make_points(case)
    n = len(x)
    res = {"n": n, "dim": x.shape[1], "ratio": float(h.max() / h.min()), "load_start": os.getloadavg()[0]}
    reps = a.reps if n <= 300_000 else max(1, a.reps // 2)
    ref = os.path.join(tmp, case.replace("@", "_") + "_adt.npy")
    main = case in CASES_MAIN
    for m in JSPH:
        why = skip_reason(case, m)
        if why:
            res[m] = {"skipped": why}
            continue
        cmd = [sys.executable, __file__, "--worker", case, m, "--reps", str(reps)]
        cmd += ["--profile"] if (m == "adt" and (main or n >= 10**6)) else []
        if res["ratio"] > 1 + 1e-9:  # the ADT's exact pairs score the opt-in linked list
            cmd += ["--save", ref] if m == "adt" else ["--ref", ref] if m == "linked_list" else []
        res[m] = run_json(cmd, a.timeout)
        _say(case, m, res[m])
    if venv:
        npz = os.path.join(tmp, case.replace("@", "_") + ".npz")
        np.savez(npz, x=x, h=h, kappa=KAPPA)
        for k, v in run_pysph(venv, npz, reps, a.timeout).items():
            res["pysph:" + k] = v
            _say(case, k, v)
    if not a.no_peers:
        why = skip_reason(case, "jaxmd_cell_list")
        res["jaxmd_cell_list"] = (
            {"skipped": why}
            if why
            else run_json([sys.executable, __file__, "--jaxmd", case, "--reps", str(reps)], a.timeout)
        )
        _say(case, "jaxmd_cell_list", res["jaxmd_cell_list"])
    res["load_end"] = os.getloadavg()[0]
    return res


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--worker", nargs=2, metavar=("CASE", "METHOD"), help="one jsph measurement (JSON line)")
    ap.add_argument("--jaxmd", metavar="CASE", help="one jax-md cell-list measurement (JSON line)")
    ap.add_argument(
        "--reps", type=int, default=5, help="timed calls per measurement (median); halved at N > 3e5"
    )
    ap.add_argument("--profile", action="store_true", help="worker: time every part of the ADT")
    ap.add_argument("--save", help="worker: save the neighbour matrix (.npy)")
    ap.add_argument("--ref", help="worker: exact neighbour matrix (.npy) that scores an opt-in linked list")
    ap.add_argument("--quick", action="store_true", help="only the 300x300 models and 200k (the targets)")
    ap.add_argument("--cases", nargs="+", help="run these cases only (e.g. model2@300 uniform@1000)")
    ap.add_argument("--no-peers", action="store_true", help="jsph only (no PySPH, scipy, jax-md)")
    ap.add_argument("--timeout", type=int, default=900, help="seconds per measurement process")
    ap.add_argument(
        "--interleaved", nargs="+", metavar="CASE", help="worker: ADT builds of CASEs round-robin"
    )
    ap.add_argument("--rounds", type=int, default=15, help="rounds of the interleaved check")
    ap.add_argument(
        "--interleaved-only",
        action="store_true",
        help="run only the interleaved ADT check and add it to the existing bench_nnps.json / table",
    )
    a = ap.parse_args()
    if a.worker:
        return worker(a.worker[0], a.worker[1], a.reps, a.profile, a.ref, a.save)
    if a.jaxmd:
        return jaxmd_worker(a.jaxmd, a.reps)
    if a.interleaved:
        return interleaved_worker(a.interleaved, "adt", a.rounds)
    if a.interleaved_only:
        with open(RAW) as f:
            results = json.load(f)
        results["interleaved"] = run_interleaved(a)
        return _write(results, final=True)

    cases = a.cases or (CASES_QUICK if a.quick else CASES_MAIN + CASES_SWEEP)
    venv = None if a.no_peers else pysph_venv()
    tmp = tempfile.mkdtemp(prefix="jsph_nnps_")
    results = {
        "affinity": sorted(os.sched_getaffinity(0)),
        "started": time.strftime("%Y-%m-%d %H:%M:%S"),
        "uptime_start": _uptime(),
        "command": " ".join(["python"] + sys.argv),
        "cases": {},
    }
    t0 = time.time()
    for case in cases:
        results["cases"][case] = run_case(case, a, venv, tmp)
        _write(results)
    if not a.cases:
        results["interleaved"] = run_interleaved(a)
    results["uptime_end"], results["wall_s"] = _uptime(), time.time() - t0
    _write(results, final=True)


def run_interleaved(a):
    """The ADT on the models of each ``INTERLEAVED`` group, timed round-robin in one process."""
    out = {
        "command": " ".join(["python"] + sys.argv),
        "started": time.strftime("%Y-%m-%d %H:%M:%S"),
        "uptime_start": _uptime(),
        "groups": [],
    }
    for group in INTERLEAVED if not a.quick else INTERLEAVED[:1]:
        cmd = [sys.executable, __file__, "--interleaved", *group, "--rounds", str(a.rounds)]
        r = run_json(cmd, a.timeout)
        out["groups"].append(r)
        print("interleaved " + " ".join(group) + ": " + json.dumps(r.get("median_s", r)), flush=True)
    out["uptime_end"] = _uptime()
    return out


def _uptime():
    try:
        return subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    except OSError:
        return "load {:.2f} {:.2f} {:.2f}".format(*os.getloadavg())


# ---- report ------------------------------------------------------------------------------------
def _t(res, key, field="total_s"):
    v = res.get(key)
    return v.get(field) if isinstance(v, dict) else None


def _fmt(v):
    if v is None:
        return "-"
    return f"{v:.3g}" if v < 100 else f"{v:.0f}"


def _cell(res, key, notes):
    """Table cell: time, bracketed opt-in run, 'skip [n]' with a numbered reason, or 'error'."""
    v = res.get(key)
    if not isinstance(v, dict):
        return "-"
    if "skipped" in v:
        if v["skipped"] not in notes:
            notes.append(v["skipped"])
        return f"skip [{notes.index(v['skipped']) + 1}]"
    if "error" in v:
        return "error" if "timeout" not in v["error"] else v["error"]
    if "opt_in_h_const" in v:
        if "exact_pairs" not in v:
            return f"({_fmt(v.get('total_s'))}, opt-in, not scored)"
        return (
            f"({_fmt(v.get('total_s'))}, misses {100 * v['missed_pairs'] / max(1, v['exact_pairs']):.0f} %)"
        )
    return _fmt(v.get("total_s"))


def _header(results):
    r = results
    return [
        "# Neighbour search benchmark (`experiments/bench_nnps.py`)",
        "",
        f"Command: `taskset -c {','.join(map(str, r['affinity']))} {r['command']}`; started {r['started']}"
        + (f", {r['wall_s'] / 60:.1f} min" if "wall_s" in r else " (partial)")
        + ".",
        "",
        f"Load at the start: `{r['uptime_start']}`"
        + (f"; at the end: `{r['uptime_end']}`" if "uptime_end" in r else "")
        + ".",
        "",
        (
            "Seconds per full neighbour-list build (build + query), median of repeats after compilation. "
            "jsph float32 on the allowed core (XLA CPU); PySPH and scipy float64, one thread. The machine "
            "(2 cores) is shared with other jobs: compare methods within a row (same run, same points), "
            "not across runs."
        ),
        "",
    ]


def _main_table(C, notes):
    lines = [
        "## Seed models, 200k and 3D",
        "",
        "| case | N | h ratio | " + " | ".join(NAMES[c] for c in COLS) + " | load (start/end) |",
        "|" + "---|" * (4 + len(COLS)),
    ]
    for case in [c for c in C if c in CASES_MAIN]:
        res = C[case]
        lines.append(
            f"| {case} | {res['n']} | {res['ratio']:.3g} | "
            + " | ".join(_cell(res, c, notes) for c in COLS)
            + f" | {res.get('load_start', 0):.1f} / {res.get('load_end', 0):.1f} |"
        )
    lines += [
        "",
        (
            "Linked list on graded sets: it refuses variable h; the bracket is its opt-in run with "
            "h_const = median h and the share of the exact pairs it misses."
        ),
    ]
    return lines


def _shape_table(C):
    """Measured ratios t(ratio 100) / t(ratio 5) and / t(ratio 1), next to the seed's."""
    seed = {"adt": 1079 / 1063, "improved_linked_list": 33872 / 856}
    keys = [
        "adt",
        "improved_linked_list",
        "linked_list",
        "pysph:LinkedListNNPS",
        "pysph:OctreeNNPS",
        "pysph:cKDTree",
    ]
    lines = [
        "",
        "## Shape against the seed (300 x 300): time ratios between the models",
        "",
        (
            "| method | t(ratio 5) / t(ratio 1) | t(ratio 100) / t(ratio 1) | t(ratio 100) / t(ratio 5) | "
            "seed t(ratio 100) / t(ratio 5) |"
        ),
        "|---|---|---|---|---|",
    ]
    for k in keys:
        t1, t5, t100 = (_t(C.get(c, {}), k) for c in ("uniform@300", "model1@300", "model2@300"))
        r = [f"{b / a:.3g}" if a and b else "-" for a, b in ((t1, t5), (t1, t100), (t5, t100))]
        s = f"{seed[k]:.3g}" if k in seed else "-"
        lines.append(f"| {NAMES[k]} | " + " | ".join(r) + f" | {s} |")
    lines += [
        "",
        (
            "Seed (Shi et al. 2017, their code, 300 x 300): B-ADT 1063 s (ratio 5) vs 1079 s (ratio 100); "
            "improved linked list 856 s vs 33,872 s; all-pair 47,200 s. The opt-in linked list (bracketed "
            "above) uses one h and is not exact."
        ),
    ]
    return lines


def _split_table(C):
    lines = [
        "",
        "## Build / query split (seconds)",
        "",
        "| case | method | build | query | total | repeats | neighbours/particle | max | K | capacity |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for case, res in C.items():
        for key in COLS:
            v = res.get(key)
            if isinstance(v, dict) and "total_s" in v:
                lines.append(
                    f"| {case} | {NAMES[key]} | {_fmt(v.get('build_s'))} | {_fmt(v.get('query_s'))} | "
                    f"{_fmt(v['total_s'])} | {v.get('reps', '-')} | "
                    f"{v.get('neighbours_per_particle', float('nan')):.2f} | {v.get('max_neighbours', '-')} | "
                    f"{v.get('K', '-')} | {v.get('capacity', '-')} |"
                )
    lines += [
        "",
        (
            "Splits: ADT build = presort + median partitions + leaf tables + node boxes, query = traversal "
            "+ pair tests + compaction; jsph cell lists (block path) build = binning + pair words, query = "
            "compaction; crowded cell lists build = cell sort, query = the rest (each stage run once); "
            "PySPH build = update_domain + update (binning / tree), query = find_all_neighbors; cKDTree build "
            "= cKDTree(x), query = query_ball_point with r_i = kappa h_i; jax-md: update only. "
            "neighbours/particle excludes the particle itself for every method."
        ),
    ]
    return lines


def _profile_table(C):
    rows = [
        (case, res["adt"])
        for case, res in C.items()
        if isinstance(res.get("adt"), dict) and "profile" in res["adt"]
    ]
    if not rows:
        return []
    keys = list(rows[0][1]["profile"])
    lines = [
        "",
        "## Where the ADT spends its time (seconds, each part jitted and timed alone)",
        "",
        "| case | N | levels | leaf slots | frontier F | K | " + " | ".join(keys) + " | full build |",
        "|" + "---|" * (7 + len(keys)),
    ]
    for case, r in rows:
        t = r["tree"]
        lines.append(
            f"| {case} | {r['n']} | {t['levels']} | {t['leaf_slots']} | {t['frontier']} | {r['K']} | "
            + " | ".join(_fmt(r["profile"][k]) for k in keys)
            + f" | {_fmt(r['total_s'])} |"
        )
    return lines


def _sweep_cases(C, kind):
    cs = [c for c in C if c.split("@")[0] == kind]
    return sorted(cs, key=lambda c: C[c]["n"])


def _slope(C, cases, key, n_min=10_000):
    """Least-squares exponent b of t ~ N^b over the sweep points with N >= n_min."""
    import numpy as np

    pts = [(C[c]["n"], _t(C[c], key)) for c in cases if C[c]["n"] >= n_min and _t(C[c], key)]
    if len(pts) < 2:
        return None
    n, t = np.log(np.array(pts, float)).T
    return float(np.polyfit(n, t, 1)[0])


def _sweep_table(C, notes):
    lines = []
    for kind, title in (("uniform", "uniform lattice (ratio 1)"), ("model1", "graded lattice, ratio 5")):
        cases = _sweep_cases(C, kind)
        if len(cases) < 2:
            continue
        cols = [c for c in COLS if any(isinstance(C[x].get(c), dict) and "total_s" in C[x][c] for x in cases)]
        lines += [
            "",
            f"## N sweep, 2D {title} (seconds per full build)",
            "",
            "| N | " + " | ".join(NAMES[c] for c in cols) + " |",
            "|" + "---|" * (1 + len(cols)),
        ]
        for c in cases:
            lines.append(f"| {C[c]['n']} | " + " | ".join(_cell(C[c], k, notes) for k in cols) + " |")
        sl = [(_slope(C, cases, k), k) for k in cols]
        lines.append(
            "| fitted exponent b (t ~ N^b, N >= 10^4) | "
            + " | ".join(f"{b:.2f}" if b is not None else "-" for b, _ in sl)
            + " |"
        )
    if lines:
        lines += [
            "",
            (
                "N log N from 10^4 to 10^6 corresponds to b = 1.09; O(N) to b = 1; O(N^2) to b = 2. "
                "Figure: [bench_nnps_sweep.png](../figures/bench_nnps_sweep.png)."
            ),
        ]
    return lines


def _targets(C, results):
    rows = []
    r = _interleaved_ratio(results, "model2@300")
    if r:
        rows.append(
            ("ADT time ratio 100 / ratio 1 (300x300), round-robin in one process", r, "<= 1.2", r <= 1.2)
        )

    def get(case, key):
        return _t(C.get(case, {}), key)

    a1, a100 = get("uniform@300", "adt"), get("model2@300", "adt")
    if a1 and a100:
        rows.append(
            (
                "ADT time ratio 100 / ratio 1 (300x300), separate processes",
                a100 / a1,
                "<= 1.2",
                a100 / a1 <= 1.2,
            )
        )
    ill100 = get("model2@300", "improved_linked_list")
    if ill100 and a100:
        rows.append(
            ("improved linked list / ADT at ratio 100 (300x300)", ill100 / a100, ">= 30", ill100 / a100 >= 30)
        )
    a, o = get("uniform@448", "adt"), get("uniform@448", "pysph:OctreeNNPS")
    if a and o:
        rows.append(("ADT / PySPH octree, uniform 200704 particles", a / o, "<= 1.5", a / o <= 1.5))
    for m in ("linked_list", "improved_linked_list"):
        c, ll = get("uniform@448", m), get("uniform@448", "pysph:LinkedListNNPS")
        if c and ll:
            rows.append((f"{NAMES[m]} / PySPH linked list, ratio 1 (200704)", c / ll, "<= 2", c / ll <= 2))
    if not rows:
        return []
    return ["", "## Targets (issue 3)", "", "| target | measured | wanted | met |", "|---|---|---|---|"] + [
        f"| {t} | {v:.3g} | {w} | {'yes' if ok else 'no'} |" for t, v, w, ok in rows
    ]


def _interleaved_table(results):
    """Medians of the round-robin ADT builds and their ratio to the first (uniform) case."""
    il = results.get("interleaved")
    if not il:
        return []
    lines = [
        "",
        "## ADT flatness check: the models timed round-robin in one process",
        "",
        (
            f"`{il['command']}`; started {il['started']}; load at the start "
            f"`{il['uptime_start']}`, at the end `{il['uptime_end']}`. Each round builds every model once "
            "(jitted `search.build`, after allocation and a warm-up), so a change of load hits all alike."
        ),
        "",
        "| case | N | rounds | median (s) | min (s) | median / uniform | min / uniform |",
        "|---|---|---|---|---|---|---|",
    ]
    for g in il["groups"]:
        if "median_s" not in g:
            lines.append(f"| {' '.join(g.get('cases', []))} | error: {g.get('error', '')[:80]} | | | | | |")
            continue
        c0 = g["cases"][0]
        for c in g["cases"]:
            md, mn = g["median_s"][c], g["min_s"][c]
            n = results["cases"].get(c, {}).get("n", "-")
            lines.append(
                f"| {c} | {n} | {g['rounds']} | {_fmt(md)} | {_fmt(mn)} | "
                f"{md / g['median_s'][c0]:.3g} | {mn / g['min_s'][c0]:.3g} |"
            )
    return lines


def _interleaved_ratio(results, case, ref="uniform@300"):
    for g in (results.get("interleaved") or {}).get("groups", []):
        if "median_s" in g and case in g["median_s"] and ref in g["median_s"]:
            return g["median_s"][case] / g["median_s"][ref]
    return None


def _write(results, final=False):
    C = results["cases"]
    notes: list[str] = []
    lines = _header(results) + _main_table(C, notes) + _shape_table(C) + _targets(C, results)
    lines += _interleaved_table(results) + _sweep_table(C, notes)
    lines += _profile_table(C) + _split_table(C)
    if notes:
        lines += ["", "Skipped: " + "; ".join(f"[{i + 1}] {t}" for i, t in enumerate(notes)) + "."]
    os.makedirs(os.path.dirname(TABLE), exist_ok=True)
    with open(TABLE, "w") as f:
        f.write("\n".join(lines) + "\n")
    with open(RAW, "w") as f:
        json.dump(results, f, indent=1)
    if final:
        print("\n".join(lines))
        _plot(results)


def _plot(results):
    """Log-log time vs N of the sweep, with N and N log N reference slopes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    C = results["cases"]
    uni, gr = _sweep_cases(C, "uniform"), _sweep_cases(C, "model1")
    if len(uni) < 2:
        return
    fig, ax = plt.subplots(figsize=(7.2, 5.2))
    colour = {k: f"C{i}" for i, k in enumerate(COLS)}
    styles = {
        "adt": "o-",
        "improved_linked_list": "s-",
        "linked_list": "^-",
        "all_pairs": "x-",
        "pysph:OctreeNNPS": "o--",
        "pysph:LinkedListNNPS": "s--",
        "pysph:cKDTree": "d:",
        "jaxmd_cell_list": "v:",
    }
    for cases, suffix, keys, alpha in (
        (uni, "", COLS, 1.0),
        (gr, ", ratio 5", ["adt", "pysph:OctreeNNPS", "pysph:LinkedListNNPS"], 0.6),
    ):
        for key in keys:
            pts = [(C[c]["n"], _t(C[c], key)) for c in cases if _t(C[c], key)]
            if len(pts) >= 2:
                n, t = np.array(pts, float).T
                st = styles[key][0] + "-." if suffix else styles[key]
                ax.loglog(
                    n,
                    t,
                    st,
                    color=colour[key],
                    label=NAMES[key] + suffix,
                    alpha=alpha,
                    mfc="none" if suffix else None,
                )
    anchor = [(C[c]["n"], _t(C[c], "adt")) for c in uni if _t(C[c], "adt")]
    if anchor:
        n0, t0 = anchor[-1]
        nn = np.geomspace(1e3, n0, 30)
        ax.loglog(nn, t0 * nn / n0, "k-", lw=0.7, alpha=0.5, label="slope N")
        ax.loglog(nn, t0 * nn * np.log(nn) / (n0 * np.log(n0)), "k:", lw=1.0, label="slope N log N")
    ax.set_xlabel("particles N (2D lattice, h = 1.23 dx, kappa = 2)")
    ax.set_ylabel("seconds per full neighbour-list build")
    ax.set_title("NNPS cost vs N (one CPU core; jsph float32, peers float64)", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    os.makedirs(os.path.dirname(FIG), exist_ok=True)
    fig.savefig(FIG, dpi=120)


if __name__ == "__main__":
    sys.exit(main())
