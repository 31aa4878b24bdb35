#!/bin/bash
# End to end (issue 8): N = 4096, beta = 0.5, xi = 3, alpha = 0.9, eta = 0.007 cooled to
# T/T(0) = 1e-2 with the event engine and the soft engine, same scene, same run; wall time
# and peak memory from /usr/bin/time -v. Usage: benches/event_vs_soft.sh [N] [beta]
set -euo pipefail
N=${1:-4096}
BETA=${2:-0.5}
BIN=${HAFF:-target/release/haff}
OUT=$(mktemp -d)
for ENGINE in event soft; do
  /usr/bin/time -v "$BIN" dem --engine "$ENGINE" --n "$N" --beta "$BETA" --xi 3 --alpha 0.9 \
    --eta 0.007 --until-temperature 0.01 --out "$OUT/$ENGINE" --quiet 2> "$OUT/$ENGINE.time"
  python3 - "$OUT/$ENGINE" "$OUT/$ENGINE.time" "$ENGINE" <<'PY'
import json, sys
run = json.load(open(sys.argv[1] + "/run.json"))
t = open(sys.argv[2]).read()
wall = [l for l in t.splitlines() if "Elapsed (wall" in l][0].split()[-1]
mem = [l for l in t.splitlines() if "Maximum resident" in l][0].split()[-1]
w = run.get("engine_work") or run.get("backend_work") or {}
print(f"{sys.argv[3]}: wall {wall}, peak RSS {int(mem)/1024:.0f} MiB, status {run['status']}, "
      f"collisions {w.get('collisions')}, events {w.get('events')}, steps {run.get('steps')}, "
      f"left homogeneous state: {run['homogeneity']['left']}")
PY
done
rm -rf "$OUT"
