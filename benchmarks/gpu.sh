#!/usr/bin/env bash
# The prepared GPU benchmark: fluid 128^3 and 256^3, DEM 25k and 250k, a 3D
# rebound at D/dx = 20, a batched axisymmetric Stokes sweep and the gradient
# benchmark, in about 6 minutes on one H100 or H200 (hard stop at 8 min).
#
#   bash benchmarks/gpu.sh [OUT_DIR]      (default: benchmarks/results)
#
# Needs python3 with jax[cuda], equinox, diffrax, optax, h5py and matplotlib
# (the package runs from this checkout; nothing is installed). Exits 3 if jax
# sees no GPU. Prints one JSON line per part and writes OUT_DIR/gpu_<device>.json.
set -uo pipefail
cd "$(dirname "$0")/.."
out="${1:-benchmarks/results}"
mkdir -p "$out"
nvidia-smi --query-gpu=name,memory.total,driver_version,clocks.max.sm --format=csv 2>/dev/null || true
export PYTHONPATH="$PWD${PYTHONPATH:+:$PYTHONPATH}" PYTHONUNBUFFERED=1
# XLA's default preallocation (75% of GPU memory) is kept; TF32 stays at the
# driver default and the run records it.
timeout 480 python3 benchmarks/gpu.py --out "$out" "${@:2}"
rc=$?
[ $rc -eq 124 ] && echo "gpu.sh: stopped at its 8-minute limit; the parts above finished" >&2
exit $rc
