#!/usr/bin/env bash
# Particle-steps per second of the GPU backend for N in {4096, 32768}, beta in {0, 0.5, 1},
# xi = 3, eta = 0.007 (the issue's table), printed as CSV with units. Runs on the first
# Vulkan adapter (a real GPU when there is one, else Mesa's software driver, whose figures
# are a CPU's). Usage: benches/gpu_bench.sh [timed steps, default 200]
set -euo pipefail
cd "$(dirname "$0")/.."
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-$(mktemp -d)}"
HAFF_GPU_TABLE=1 HAFF_GPU_STEPS="${1:-200}" cargo bench --bench gpu
