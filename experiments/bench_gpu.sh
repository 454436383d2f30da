#!/usr/bin/env bash
# The prepared accelerator benchmark (issue 13 item 6): checks the environment, then runs
# experiments/bench_gpu.py (which see for the measures, flags and budgets; under 10 minutes in all).
#
#   bash experiments/bench_gpu.sh                                  # on the GPU machine: tables to $OUT
#   taskset -c 0 bash experiments/bench_gpu.sh --quick --out /tmp/gpu_smoke   # CPU smoke test
#
# Nothing is downloaded or installed: jsph is imported as installed, else from this tree (pure Python,
# through PYTHONPATH); jax and jaxlib (with CUDA), equinox, numpy and scipy must already be there.
# Without a CUDA backend it stops with one line and exit status 2, unless --quick or --allow-cpu is
# given. PYTHON=... picks the interpreter (default python3).
set -uo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.." || exit 1
PY=${PYTHON:-python3}
allow_cpu=0
args=()
for a in "$@"; do
    case $a in
        --allow-cpu) allow_cpu=1 ;;
        --quick) allow_cpu=1; args+=("$a") ;;
        *) args+=("$a") ;;
    esac
done

imports="import jax, jsph, jsph.scenes, jsph.driver.chunk, jsph.run.rollout"
if ! "$PY" -c "$imports" >/dev/null 2>&1; then
    export PYTHONPATH="$PWD${PYTHONPATH:+:$PYTHONPATH}"  # the tree itself, no pip install (offline)
    if ! err=$("$PY" -c "$imports" 2>&1); then
        echo "bench_gpu: cannot import jax and jsph with $PY (installed or from this tree):" \
             "$(tail -n 1 <<<"$err")"
        exit 3
    fi
fi
backend=$("$PY" -c "import jax; print(jax.default_backend(), jax.devices()[0].device_kind)" 2>/dev/null)
backend=$(tail -n 1 <<<"$backend")
if [[ $backend != gpu* && $allow_cpu == 0 ]]; then
    echo "bench_gpu: jax has no CUDA backend here (backend: ${backend:-none});" \
         "install jax[cuda12] or rerun with --allow-cpu"
    exit 2
fi
where=$("$PY" -c "import jsph, os; print(os.path.dirname(jsph.__file__))")
echo "bench_gpu: $PY, jax backend $backend, jsph from $where"
exec "$PY" experiments/bench_gpu.py "${args[@]}"
