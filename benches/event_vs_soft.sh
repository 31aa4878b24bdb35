#!/bin/bash
# End to end (issue 8): N = 4096, beta = 0.5, xi = 3, alpha = 0.9, eta = 0.007 cooled to
# T/T(0) = 1e-2 with the event engine and the soft engine, same scene, same run; wall time,
# user CPU time and peak memory from /usr/bin/time -v; one line per engine appended to
# tables/event_bench.csv (case e2e_event / e2e_soft; header written by
# benches/event_bench.sh). Usage: benches/event_vs_soft.sh [N] [beta]
set -euo pipefail
N=${1:-4096}
BETA=${2:-0.5}
BIN=${HAFF:-target/release/haff}
CSV=${CSV:-tables/event_bench.csv}
# the commit of the binary measured (its --version), the last column
COMMIT=$("$BIN" --version | sed -n 's/.*commit \([0-9a-f]\{7\}\).*/\1/p')
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
for ENGINE in event soft; do
  /usr/bin/time -v "$BIN" dem --engine "$ENGINE" --n "$N" --beta "$BETA" --xi 3 --alpha 0.9 \
    --eta 0.007 --until-temperature 0.01 --out "$OUT/$ENGINE" --quiet 2> "$OUT/$ENGINE.time"
  python3 - "$OUT/$ENGINE" "$OUT/$ENGINE.time" "$ENGINE" "$N" "$BETA" "$(cut -d' ' -f1 /proc/loadavg)" "${COMMIT:-unknown}" <<'PY' | tee -a "$CSV"
import json, sys
run = json.load(open(sys.argv[1] + "/run.json"))
t = open(sys.argv[2]).read().splitlines()
f = lambda k: [l for l in t if k in l][0].split()[-1]
engine, n, beta, load, commit = sys.argv[3:8]
wall, user, rss = run["wall_time_s_this_invocation"], float(f("User time")), int(f("Maximum resident")) / 1024
assert run["status"].startswith("finished"), run["status"]
if engine == "event":
    w = run["engine_work"]
    ev, co, qu = w["events"], w["collisions"], w["quick_recollisions"]
    print(f"e2e_event,{n},{beta},T/T0=1..0.01,{ev},{co},{qu},{qu/co:.3f},{wall:.2f},{user:.2f},"
          f"{ev/wall:.4g},{co/wall:.4g},{ev/user:.4g},{co/user:.4g},{1e6*user/co:.3g},{rss:.0f},{load},{commit}")
else:
    # soft: no events; the steps go in the events column, collisions = contacts begun
    co = run["timeseries_last"]["collisions"] if "timeseries_last" in run else ""
    rows = open(sys.argv[1] + "/timeseries.csv").read().splitlines()
    hdr = [h for h in rows if h.startswith("time")][0].split(",")
    last = rows[-1].split(",")
    co = int(float(last[hdr.index("collisions [1]")]))
    st = run["steps"]
    print(f"e2e_soft_steps_in_events_column,{n},{beta},T/T0=1..0.01,{st},{co},,,{wall:.2f},{user:.2f},"
          f"{st/wall:.4g},{co/wall:.4g},{st/user:.4g},{co/user:.4g},{1e6*user/co:.3g},{rss:.0f},{load},{commit}")
PY
done
