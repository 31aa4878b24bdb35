"""Per-point cost of a vectorised ``haff.gamma_tilde`` over 10^4 points against the CLI's
per-call cost (``haff gamma --json``, one process per point).

    python python/benches/gamma_vectorised.py [--points 10000] [--cli-calls 50] [--haff PATH]

Points: xi uniform in [1.1, 5], beta in [0, 1], T_S = 1, T_R in [0.7, 1.3], theta in
[0.3, 1] (seeded), quadrature at the default rel. tol 1e-10. Reports the best of
``--repeats`` wall times for the vectorised call; for the CLI the mean wall time per call
(process start, argument parsing, the computation, JSON output) and the mean of the
computation time the CLI reports itself (its ``seconds`` field). The thread count is
rayon's default (all cores) unless RAYON_NUM_THREADS is set.
"""

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import haff


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--points", type=int, default=10_000)
    ap.add_argument("--cli-calls", type=int, default=50)
    ap.add_argument("--repeats", type=int, default=3)
    default_bin = Path(__file__).resolve().parents[2] / "target" / "release" / "haff"
    ap.add_argument("--haff", default=os.environ.get("HAFF_BIN", str(default_bin)))
    a = ap.parse_args()

    rng = np.random.default_rng(2026)
    n = a.points
    xi = rng.uniform(1.1, 5.0, n)
    beta = rng.uniform(0.0, 1.0, n)
    t_r = rng.uniform(0.7, 1.3, n)
    theta = rng.uniform(0.3, 1.0, n)

    haff.gamma_tilde(xi[:10], beta[:10], 1.0, t_r[:10], theta[:10])  # warm the pool
    best = float("inf")
    for _ in range(a.repeats):
        t0 = time.perf_counter()
        g = haff.gamma_tilde(xi, beta, 1.0, t_r, theta)
        best = min(best, time.perf_counter() - t0)
    print(f"vectorised: {n} points in {best:.3f} s -> {best / n * 1e6:.1f} us per point "
          f"(max rel. error {np.max(g.error / g.value):.1e}; threads: {os.environ.get('RAYON_NUM_THREADS', os.cpu_count())})")

    cmd = [a.haff] if Path(a.haff).is_file() else [sys.executable, "-m", "haff"]
    walls, inner = [], []
    for i in range(a.cli_calls):
        args = ["gamma", "--xi", repr(float(xi[i])), "--beta", repr(float(beta[i])), "--t-r", repr(float(t_r[i])), "--theta", repr(float(theta[i])), "--json"]
        t0 = time.perf_counter()
        out = subprocess.run([*cmd, *args], capture_output=True, text=True, check=True).stdout
        walls.append(time.perf_counter() - t0)
        j = json.loads(out)
        inner.append(j["seconds"])
        assert j["gamma_tilde"] == g.value[i]  # the same number, bit for bit
    w, s = np.mean(walls), np.mean(inner)
    print(f"CLI ({' '.join(cmd)}): {w * 1e3:.2f} ms per call (wall, {a.cli_calls} calls), of which "
          f"{s * 1e6:.1f} us computing (its 'seconds': Gamma~ and also D_RR, D_RS, Gamma~_o)")
    print(f"ratio: a CLI call costs {w / (best / n):.0f} vectorised points")


if __name__ == "__main__":
    main()
