#!/usr/bin/env bash
# The prepared GPU check (under 5 minutes on one H100): install sphjax without network, run the
# test subset that matters on the GPU, then `sphjax bench` at 1 M particles in 3D and 4 M in 2D,
# and write the rates and peak memory to $OUT/gpu_check.json (default experiments/gpu/out/).
#
#     bash experiments/gpu/fetch_wheels.sh          # beforehand, on a machine with network
#     bash experiments/gpu/check.sh                 # on the GPU machine, from the repository root
#
# Environment: OUT (output folder), PLATFORM (default cuda; cpu for a dry run of the script),
# CASES (default 3d:1000000,2d:4000000), REPEATS (default 3), TESTS (the pytest subset).
set -euo pipefail
cd "$(dirname "$0")/../.."
out=${OUT:-experiments/gpu/out}
mkdir -p "$out"
platform=${PLATFORM:-cuda}
cases=${CASES:-3d:1000000,2d:4000000}
repeats=${REPEATS:-3}
tests=${TESTS:-tests/test_kernels.py tests/test_eos.py tests/test_neighbors.py tests/test_invariants.py}
py=${PYTHON:-python3}
log() { echo "[gpu-check $(date -u +%H:%M:%S)] $*"; }

log "install: wheels from experiments/gpu/wheels, then sphjax --no-deps"
if [ -d experiments/gpu/wheels ]; then
    "$py" -m pip install --quiet --no-index --no-deps experiments/gpu/wheels/*.whl 2>&1 | tail -3 || true
fi
"$py" -m pip install --quiet --no-index --find-links experiments/gpu/wheels --no-deps -e . 2>&1 | tail -3
export JAX_PLATFORMS=$platform
"$py" - <<PY
import jax, sphjax
print("jax", jax.__version__, "backend", jax.default_backend(), [d.device_kind for d in jax.devices()])
assert jax.default_backend() == ("gpu" if "$platform" == "cuda" else "$platform"), "not on the asked platform"
PY

log "tests: $tests"
t0=$(date +%s)
set +e
timeout 150 "$py" -m pytest -q -p no:cacheprovider -o addopts="" $tests > "$out/tests.log" 2>&1
test_rc=$?
set -e
tail -3 "$out/tests.log"
t_tests=$(( $(date +%s) - t0 ))

log "bench: $cases"
set +e
timeout 180 "$py" -m sphjax.cli bench --cases "$cases" --repeats "$repeats" --allow-large \
    --json "$out/bench.json" > "$out/bench.log" 2>&1
bench_rc=$?
set -e
cat "$out/bench.log"

"$py" - "$out" "$test_rc" "$t_tests" "$bench_rc" <<'PY'
import json, pathlib, sys
out, test_rc, t_tests, bench_rc = pathlib.Path(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
bench = json.loads((out / "bench.json").read_text()) if (out / "bench.json").exists() else {}
rows = [{k: r[k] for k in ("case", "particles", "mpsteps_per_s", "cores", "pairs_per_particle", "compile_s",
                           "memory_bytes", "bytes_per_particle", "device_peak_bytes")}
        for r in bench.get("results", [])]
summary = {"environment": bench.get("environment"), "tests_rc": test_rc, "tests_s": t_tests,
           "bench_rc": bench_rc, "results": rows, "failed": bench.get("failed", [])}
(out / "gpu_check.json").write_text(json.dumps(summary, indent=2))
print(json.dumps(summary, indent=2))
PY
log "done: $out/gpu_check.json"
[ "$test_rc" -eq 0 ] && [ "$bench_rc" -eq 0 ]
