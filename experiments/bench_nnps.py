"""Neighbour-search efficiency: the seed's comparison (Shi et al. 2017) reproduced, with peers.

    taskset -c 1 python experiments/bench_nnps.py            # full table (~25-40 min on 2 busy cores)
    taskset -c 1 python experiments/bench_nnps.py --quick    # the 300x300 models + the 200k targets
    python experiments/bench_nnps.py --no-peers              # jsph only

Models (2D unless noted; h = 1.23 dx, kappa = 2; ``jsph.geometry.seed_nnps_model``: a tensor-
product lattice whose spacing grows geometrically along every axis from dx_min to dx_max):
uniform (ratio 1), Model 1 (300 x 300, dx 0.002..0.01, ratio 5), Model 2 (300 x 300,
dx 0.001..0.1, ratio 100), the same three at 448 x 448 (200 704 particles: the issue's targets),
a 3D uniform and a 3D ratio-5 lattice (46^3), and an N sweep 10^3..10^6 (uniform lattices).

Methods: jsph ``all_pairs`` (N <= 10^4 only: O(N^2)), ``linked_list`` (constant h only; on graded
sets it refuses, and its opt-in run with h_const = median h is scored by the pairs it misses),
``improved_linked_list`` and ``adt``; peers in the same run on the same points: PySPH 1.0b2
LinkedListNNPS / OctreeNNPS and scipy cKDTree (``../shared/peers/pysph_nnps.py``, one thread)
and jax-md's cell list (``partition.neighbor_list``, Dense, constant-h cases only).

Timing: every measurement runs in its own process. jsph: ``allocate`` (sizing and compilation)
untimed, then the jitted full rebuild (``search.build``) called once to warm up and REPS times,
median; "build" and "query" are jitted halves timed the same way (ADT: tree = sorts + median
partitions + node boxes; query = traversal + pair tests + compaction; cell lists: binning vs pair
tests + compaction). jsph runs in float32 (its default), PySPH and scipy in float64. Single
thread: run the whole script under ``taskset -c 1`` (the jsph workers and the peers inherit the
affinity; XLA then runs on that one core) - the script reports the affinity it saw.

Writes docs/tables/bench_nnps.md, docs/tables/bench_nnps.json and docs/figures/bench_nnps.png and
prints the measured ratios against the issue's targets.
"""

from __future__ import annotations

import argparse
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
FIG = os.path.join(ROOT, "docs", "figures", "bench_nnps.png")
KAPPA, HDX = 2.0, 1.23


# ---- point sets ------------------------------------------------------------------------------
def make_points(case: str):
    """(x [N, d] float64, h [N] float64) for a case name."""
    import numpy as np

    from jsph.geometry import seed_nnps_model

    kind, _, size = case.partition("@")
    if kind.startswith("sweep"):
        n_side = int(size)
        g = (np.arange(n_side) + 0.5) / n_side
        x = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
        return x, np.full(len(x), HDX / n_side)
    n_side = int(size) if size else 300
    dim = 3 if kind.endswith("3d") else 2
    ratio = {"uniform": 1.0, "model1": 5.0, "model2": 100.0, "uniform3d": 1.0, "model1_3d": 5.0}[kind]
    dx_min = {1.0: 0.002, 5.0: 0.002, 100.0: 0.001}[ratio]
    gs = seed_nnps_model(ratio, n_side=n_side, dx_min=dx_min, dim=dim)
    return gs.position, HDX * gs.spacing


# ---- jsph worker -------------------------------------------------------------------------------
def _timeit(f, args, reps):
    import jax

    jax.block_until_ready(f(*args))
    ts = []
    for _ in range(reps):
        t0 = time.perf_counter()
        jax.block_until_ready(f(*args))
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def worker(case: str, method: str, reps: int):
    import jax
    import jax.numpy as jnp
    import numpy as np

    from jsph.neighbors import make_search
    from jsph.neighbors._adt import tree_layout
    from jsph.neighbors._base import _pairs_jit
    from jsph.neighbors._blocks import block_compact, block_tables, block_words
    from jsph.space import Box

    x64, h64 = make_points(case)
    n, d = x64.shape
    lo, hi = x64.min(0), x64.max(0)
    margin = KAPPA * h64.max()
    box = Box(lo - margin, hi + margin)
    out = {"case": case, "method": method, "n": n, "dim": d, "dtype": "float32",
           "affinity": sorted(os.sched_getaffinity(0)), "jax": jax.__version__}
    kw = {}
    if method == "linked_list" and np.ptp(h64) > 1e-6 * h64.max():
        kw = {"allow_variable_h": True, "h_const": float(np.median(h64))}
        out["opt_in_h_const"] = kw["h_const"]
    search = make_search(method, box, kappa=KAPPA, **kw)
    x, h = jnp.asarray(x64, jnp.float32), jnp.asarray(h64, jnp.float32)
    t0 = time.perf_counter()
    nbrs = search.allocate(x, h)
    out["allocate_s"] = time.perf_counter() - t0
    out["capacity"] = list(nbrs.capacity)
    out["K"] = nbrs.max_neighbors
    build = jax.jit(search.build)
    slow = method in ("linked_list", "improved_linked_list") and nbrs.capacity[0] > 32
    if slow:  # generic cell path on a crowded grid: one timed call (each one takes minutes)
        reps = 1
    out["total_s"] = _timeit(build, (x, h, nbrs), reps)
    idx = np.asarray(build(x, h, nbrs).idx)
    out["neighbours_per_particle"] = float((idx < n).sum() / n)

    if method == "adt":
        levels, s, p = tree_layout(n, search.leaf_size)
        f_cap = nbrs.capacity[0]

        def tree(x, h):
            xw = search.box.wrap(x)
            perm = search._build_tree(xw, levels, s, p)
            tables = block_tables(xw, h, perm.reshape(2**levels, s), n)
            return perm, tables, search._node_boxes(*tables, levels, n)

        def query(perm, tables, boxes):
            nbr_leaf, _, _ = search._traverse(*boxes, levels, f_cap)
            words = block_words(search, *tables, nbr_leaf, s, n)
            slot_of = jnp.zeros((p,), jnp.int32).at[perm].set(jnp.arange(p, dtype=jnp.int32))[:n]
            return block_compact(words, nbr_leaf, tables[2], slot_of, s, nbrs.max_neighbors)

        tj = jax.jit(tree)
        perm, tables, boxes = tj(x, h)
        out["build_s"] = _timeit(tj, (x, h), reps)
        out["query_s"] = _timeit(jax.jit(query), (perm, tables, boxes), reps)
        # profile: where the ADT time goes
        prof = {}
        xw = search.box.wrap(x)
        prof["presort"] = _timeit(jax.jit(lambda x: search._build_tree(x, 0, p, p)), (xw,), reps)
        prof["tree (sorts + partitions)"] = _timeit(jax.jit(lambda x: search._build_tree(x, levels, s, p)), (xw,), reps)
        prof["partitions"] = prof["tree (sorts + partitions)"] - prof["presort"]
        tb = jax.jit(lambda x, h, perm: block_tables(x, h, perm.reshape(2**levels, s), n))
        prof["leaf tables + node boxes"] = _timeit(
            jax.jit(lambda x, h, perm: search._node_boxes(*block_tables(x, h, perm.reshape(2**levels, s), n), levels, n)),
            (xw, h, perm), reps)
        trav = jax.jit(lambda b: search._traverse(*b, levels, f_cap)[0])
        prof["traversal"] = _timeit(trav, (boxes,), reps)
        nbr_leaf = trav(boxes)
        wj = jax.jit(lambda t, nl: block_words(search, *t, nl, s, n))
        prof["pair tests (filter)"] = _timeit(wj, (tables, nbr_leaf), reps)
        words = wj(tables, nbr_leaf)
        slot_of = jnp.zeros((p,), jnp.int32).at[perm].set(jnp.arange(p, dtype=jnp.int32))[:n]
        prof["compaction"] = _timeit(jax.jit(lambda w, nl, t, so: block_compact(w, nl, t[2], so, s, nbrs.max_neighbors)),
                                     (words, nbr_leaf, tables, slot_of), reps)
        del tb
        out["profile"] = prof
        out["tree"] = {"levels": levels, "leaf_slots": s, "frontier": f_cap}
    elif method in ("linked_list", "improved_linked_list", "all_pairs"):
        cap = nbrs.capacity
        if method != "all_pairs" and cap[0] <= 32:
            def binning(x, h):
                data, _, _, _ = search._block_pairs(x, h, cap)
                return data
            # stage 1 (binning + pair words) vs stage 2 (compaction) as the split
            s1 = jax.jit(lambda x, h: search._pairs(x, h, cap)[0])
            data = s1(x, h)
            out["build_s"] = _timeit(s1, (x, h), reps)
            out["query_s"] = _timeit(jax.jit(lambda dt: search._compact(dt, x, h, cap, nbrs.max_neighbors)), (data,), reps)
            out["split"] = "build = binning + pair tests, query = compaction"
        else:
            prep = jax.jit(lambda x, h: search._prepare(x, h, cap)[0]) if method != "all_pairs" else None
            if prep is not None:
                aux = prep(x, h)
                out["build_s"] = _timeit(prep, (x, h), reps)
                out["query_s"] = max(0.0, out["total_s"] - out["build_s"])
                out["split"] = "build = cell sort, query = total - build"
    if "opt_in_h_const" in out:
        # score the opt-in run against the exact pair set (ADT)
        ref = make_search("adt", box, kappa=KAPPA).allocate(x, h)
        a = _pair_set(np.asarray(ref.idx))
        b = _pair_set(idx)
        out["exact_pairs"], out["missed_pairs"], out["spurious_pairs"] = len(a), len(a - b), len(b - a)
    print(json.dumps(out), flush=True)


def _pair_set(idx):
    import numpy as np

    n = idx.shape[0]
    rows = np.repeat(np.arange(n), idx.shape[1])
    cols = idx.ravel()
    m = (cols < n) & (rows < cols)
    return set((rows[m].astype(np.int64) * n + cols[m]).tolist())


def jaxmd_worker(case: str, reps: int):
    import jax
    import jax.numpy as jnp
    import numpy as np
    from jax_md import partition, space

    x64, h64 = make_points(case)
    lo = x64.min(0)
    x = jnp.asarray(x64 - lo + KAPPA * h64.max(), jnp.float32)
    box_size = float((x64.max(0) - lo).max() + 2 * KAPPA * h64.max()) + 1e-6
    disp, _ = space.free()
    nfn = partition.neighbor_list(disp, jnp.float32(box_size), float(KAPPA * h64[0]), capacity_multiplier=1.25,
                                  format=partition.NeighborListFormat.Dense)
    t0 = time.perf_counter()
    nb = nfn.allocate(x)
    alloc = time.perf_counter() - t0
    upd = jax.jit(nfn.update)
    total = _timeit(upd, (x, nb), reps)
    new = upd(x, nb)
    idx = np.asarray(new.idx)
    print(json.dumps({"case": case, "method": "jaxmd_cell_list", "n": len(x64), "total_s": total, "allocate_s": alloc,
                      "neighbours_per_particle": float((idx < len(x64)).sum() / len(x64)),
                      "overflow": bool(new.did_buffer_overflow)}), flush=True)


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
    cmd = [os.path.join(venv, "bin", "python"), os.path.join(PEERS, "pysph_nnps.py"), npz, "--reps", str(reps)]
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"error": f"timeout after {timeout} s"}
    res = {}
    for ln in p.stdout.splitlines():
        f = ln.split()
        if len(f) == 7 and f[0] == "pysph_nnps":
            res[f[1]] = {"n": int(f[2]), "build_s": float(f[3]), "query_s": float(f[4]), "total_s": float(f[5]),
                         "neighbours_per_particle": float(f[6])}
    if not res:
        res["error"] = p.stderr[-800:]
    return res


def pysph_venv():
    try:
        out = subprocess.run(["bash", os.path.join(PEERS, "pysph.sh")], capture_output=True, text=True, timeout=900)
        v = out.stdout.strip().splitlines()[-1] if out.stdout.strip() else ""
        return v if v and os.path.isdir(v) else None
    except Exception:
        return None


CASES_MAIN = ["uniform@300", "model1@300", "model2@300", "uniform@448", "model1@448", "model2@448",
              "uniform3d@46", "model1_3d@46"]
CASES_SWEEP = ["sweep@32", "sweep@100", "sweep@316", "sweep@1000"]
CASES_QUICK = ["uniform@300", "model1@300", "model2@300", "uniform@448", "model2@448"]


def methods_for(case):
    kind = case.split("@")[0]
    n_side = int(case.split("@")[1])
    ms = ["adt", "improved_linked_list", "linked_list"]
    if kind.startswith("sweep") and n_side <= 100:
        ms.append("all_pairs")
    if kind == "model2" and n_side > 300:
        # ~10^10 candidate tests per stage: minutes per call (measured at 300 x 300 instead)
        ms.remove("improved_linked_list")
        ms.remove("linked_list")
    if kind == "model1_3d":
        ms.remove("improved_linked_list")
    return ms


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--worker", nargs=2, metavar=("CASE", "METHOD"))
    ap.add_argument("--jaxmd", metavar="CASE")
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--no-peers", action="store_true")
    ap.add_argument("--timeout", type=int, default=1500)
    a = ap.parse_args()
    if a.worker:
        return worker(a.worker[0], a.worker[1], a.reps)
    if a.jaxmd:
        return jaxmd_worker(a.jaxmd, a.reps)

    import numpy as np

    cases = CASES_QUICK if a.quick else CASES_MAIN + CASES_SWEEP
    venv = None if a.no_peers else pysph_venv()
    tmp = tempfile.mkdtemp(prefix="jsph_nnps_")
    results = {"affinity": sorted(os.sched_getaffinity(0)), "started": time.strftime("%Y-%m-%d %H:%M:%S"),
               "cases": {}}
    for case in cases:
        x, h = make_points(case)
        npz = os.path.join(tmp, case.replace("@", "_") + ".npz")
        np.savez(npz, x=x, h=h, kappa=KAPPA)
        res = {"n": len(x), "dim": x.shape[1], "ratio": float(h.max() / h.min())}
        for m in methods_for(case):
            r = run_json([sys.executable, __file__, "--worker", case, m, "--reps", str(a.reps)], a.timeout)
            res[m] = r
            print(f"{case:14s} {m:22s} " + (f"total {r['total_s']:.4f} s" if "total_s" in r else r.get("error", "")[:200]),
                  flush=True)
        if venv:
            reps = a.reps if len(x) <= 300_000 else 1
            for k, v in run_pysph(venv, npz, reps, a.timeout).items():
                res["pysph:" + k] = v
                if isinstance(v, dict):
                    print(f"{case:14s} {k:22s} total {v['total_s']:.4f} s", flush=True)
        if not a.no_peers and float(h.max() / h.min()) < 1 + 1e-6:
            r = run_json([sys.executable, __file__, "--jaxmd", case, "--reps", str(a.reps)], a.timeout)
            res["jaxmd_cell_list"] = r
            print(f"{case:14s} jaxmd_cell_list        " + (f"total {r['total_s']:.4f} s" if "total_s" in r else
                                                           r.get("error", "")[:200]), flush=True)
        results["cases"][case] = res
        _write(results)
    _write(results, final=True)


# ---- report ------------------------------------------------------------------------------------
def _t(res, key):
    v = res.get(key)
    if isinstance(v, dict) and "total_s" in v:
        return v["total_s"]
    return None


def _fmt(v):
    if v is None:
        return "-"
    return f"{v:.3g}" if v < 100 else f"{v:.0f}"


def _targets(results):
    C = results["cases"]
    rows = []

    def get(case, key):
        return _t(C.get(case, {}), key)

    a1, a100 = get("uniform@300", "adt"), get("model2@300", "adt")
    if a1 and a100:
        rows.append(("ADT time ratio 100 / ratio 1 (300x300)", a100 / a1, "<= 1.2", a100 / a1 <= 1.2))
    ill100 = get("model2@300", "improved_linked_list")
    if ill100 and a100:
        rows.append(("improved linked list / ADT at ratio 100 (300x300)", ill100 / a100, ">= 30", ill100 / a100 >= 30))
    for case in ("uniform@448", "model1@448", "model2@448"):
        a, o = get(case, "adt"), get(case, "pysph:OctreeNNPS")
        if a and o:
            rows.append((f"ADT / PySPH octree, {case} ({C[case]['n']} particles)", a / o, "<= 1.5", a / o <= 1.5))
    for m in ("linked_list", "improved_linked_list"):
        c, l = get("uniform@448", m), get("uniform@448", "pysph:LinkedListNNPS")
        if c and l:
            rows.append((f"{m} / PySPH linked list, ratio 1 (200704)", c / l, "<= 2", c / l <= 2))
    return rows


def _write(results, final=False):
    import numpy as np

    C = results["cases"]
    cols = ["all_pairs", "linked_list", "improved_linked_list", "adt", "pysph:LinkedListNNPS", "pysph:OctreeNNPS",
            "pysph:cKDTree", "jaxmd_cell_list"]
    names = ["jsph all-pair", "jsph linked list", "jsph improved LL", "jsph B-ADT", "PySPH linked list",
             "PySPH octree", "scipy cKDTree", "jax-md cell list"]
    lines = ["# Neighbour search benchmark (`experiments/bench_nnps.py`)", "",
             f"Run started {results['started']}, CPU affinity {results['affinity']} "
             "(jsph float32, XLA on the allowed cores; PySPH/scipy float64, one thread). "
             "Seconds per full neighbour-list build (build + query), median of repeats, after compilation.", "",
             "| case | N | h ratio | " + " | ".join(names) + " |", "|" + "---|" * (3 + len(cols))]
    for case, res in C.items():
        cells = []
        for c in cols:
            v = res.get(c)
            if isinstance(v, dict) and "opt_in_h_const" in v:
                cells.append(f"({_fmt(v.get('total_s'))}, misses {100 * v['missed_pairs'] / max(1, v['exact_pairs']):.0f} %)")
            elif isinstance(v, dict) and "error" in v:
                cells.append("error")
            else:
                cells.append(_fmt(_t(res, c)))
        lines.append(f"| {case} | {res['n']} | {res['ratio']:.3g} | " + " | ".join(cells) + " |")
    lines += ["", "Linked list on graded sets: it refuses variable h; the bracket is its opt-in run with h_const = "
              "median h and the share of the exact pairs it misses.", "",
              "## Build / query split (seconds)", "",
              "| case | method | build | query | total | neighbours/particle |", "|---|---|---|---|---|---|"]
    for case, res in C.items():
        for key in ["linked_list", "improved_linked_list", "adt", "pysph:LinkedListNNPS", "pysph:OctreeNNPS",
                    "pysph:cKDTree"]:
            v = res.get(key)
            if isinstance(v, dict) and "total_s" in v:
                lines.append(f"| {case} | {key} | {_fmt(v.get('build_s'))} | {_fmt(v.get('query_s'))} | "
                             f"{_fmt(v['total_s'])} | {v.get('neighbours_per_particle', float('nan')):.2f} |")
    prof_rows = [(case, res["adt"]) for case, res in C.items() if isinstance(res.get("adt"), dict) and "profile" in res["adt"]]
    if prof_rows:
        keys = list(prof_rows[0][1]["profile"])
        lines += ["", "## Where the ADT spends its time (seconds, each part jitted and timed alone)", "",
                  "| case | levels | leaf slots | frontier F | " + " | ".join(keys) + " |", "|" + "---|" * (4 + len(keys))]
        for case, r in prof_rows:
            t = r["tree"]
            lines.append(f"| {case} | {t['levels']} | {t['leaf_slots']} | {t['frontier']} | " +
                         " | ".join(_fmt(r["profile"][k]) for k in keys) + " |")
    tg = _targets(results)
    if tg:
        lines += ["", "## Targets (issue 3)", "", "| target | measured | wanted | met |", "|---|---|---|---|"]
        lines += [f"| {a} | {b:.3g} | {c} | {'yes' if ok else 'no'} |" for a, b, c, ok in tg]
    os.makedirs(os.path.dirname(TABLE), exist_ok=True)
    with open(TABLE, "w") as f:
        f.write("\n".join(lines) + "\n")
    with open(RAW, "w") as f:
        json.dump(results, f, indent=1)
    if final:
        print("\n".join(lines))
        _plot(results)


def _plot(results):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    C = results["cases"]
    sweep = [c for c in C if c.startswith("sweep")]
    if not sweep:
        return
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    ns = np.array([C[c]["n"] for c in sweep], float)
    for key, label, style in [("adt", "jsph B-ADT", "o-"), ("improved_linked_list", "jsph improved LL", "s-"),
                              ("linked_list", "jsph linked list", "^-"), ("all_pairs", "jsph all-pair", "x-"),
                              ("pysph:OctreeNNPS", "PySPH octree", "o--"), ("pysph:LinkedListNNPS", "PySPH linked list", "s--"),
                              ("pysph:cKDTree", "scipy cKDTree", "d:"), ("jaxmd_cell_list", "jax-md cell list", "v:")]:
        t = np.array([_t(C[c], key) or np.nan for c in sweep], float)
        if np.isfinite(t).any():
            ax.loglog(ns, t, style, label=label)
    ref = _t(C[sweep[-1]], "adt")
    if ref:
        nn = np.geomspace(ns.min(), ns.max(), 20)
        ax.loglog(nn, ref * (nn * np.log(nn)) / (ns[-1] * np.log(ns[-1])), "k:", lw=0.8, label="N log N")
    ax.set_xlabel("particles N (2D uniform lattice, h = 1.23 dx)")
    ax.set_ylabel("seconds per neighbour-list build")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    os.makedirs(os.path.dirname(FIG), exist_ok=True)
    fig.savefig(FIG, dpi=120)


if __name__ == "__main__":
    sys.exit(main())
