"""Per-point cost of a vectorised ``haff.gamma_tilde`` over 10^4 points against the CLI's
per-call cost (``haff gamma --json``, one process per point), the same method and
tolerance on both sides (quadrature, relative tolerance 1e-10, the default of both).

    python python/benches/gamma_vectorised.py [--points 10000] [--cli-calls 50] [--repeats 5]
        [--haff PATH] [--out tables/python_gamma_cost.csv]

Points: xi uniform in [1.1, 5], beta in [0, 1], T_S = 1, T_R in [0.7, 1.3], theta in
[0.3, 1] (seeded, 2026). Measures, in wall seconds:

- ``vectorised``: one ``gamma_tilde`` call over all points, ``--repeats`` times; per point
  = call time / points; value = mean, error = standard error over the repeats;
- ``python_scalar``: a Python loop of scalar calls over the first 200 points;
- ``cli_wall``: ``haff gamma --json`` per call, started as a process (start, parsing, the
  computation of Gamma~ and of D_RR, D_RS, Gamma~_o, JSON out): mean and standard error
  over ``--cli-calls`` calls;
- ``cli_compute``: the computation time the CLI reports itself (its ``seconds``).

Writes the table ``--out`` (``#`` provenance: commit, threads, CPUs, load averages before
and after) and prints the README sentence that quotes it (:func:`readme_sentence`, which
python/tests/test_bench_table.py checks against the README). The thread count is rayon's
default (all cores) unless RAYON_NUM_THREADS is set. Run it on an idle machine: the load
averages in the header say how idle it was.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
TABLE = ROOT / "tables" / "python_gamma_cost.csv"
COLUMNS = ["evaluation", "per_point [s]", "per_point_err [s]", "measurements", "points_per_measurement"]


def _mean_err(xs):
    import numpy as np

    xs = np.asarray(xs, dtype=float)
    return float(xs.mean()), (float(xs.std(ddof=1) / np.sqrt(len(xs))) if len(xs) > 1 else float("nan"))


def _sig(x: float, err: float) -> str:
    """``x`` to the digits its error supports (two significant digits of the error)."""
    import math

    if not (math.isfinite(err) and err > 0):
        return f"{x:.3g}"
    digits = max(0, -int(math.floor(math.log10(err))) + 1)
    return f"{x:.{digits}f}"


def readme_sentence(table: Path = TABLE) -> str:
    """The README's sentence quoting the table (the numbers rounded to their errors)."""
    rows = {}
    header = []
    for ln in table.read_text().splitlines():
        if ln.startswith("#"):
            header.append(ln)
    body = [ln for ln in table.read_text().splitlines() if not ln.startswith("#")]
    points = {}
    for r in csv.DictReader(io.StringIO("\n".join(body))):
        rows[r["evaluation"]] = (float(r["per_point [s]"]), float(r["per_point_err [s]"]), int(r["measurements"]))
        points[r["evaluation"]] = int(r["points_per_measurement"])
    v, ve, vn = rows["vectorised"]
    n = points["vectorised"]
    k = len(str(n)) - 1
    n_text = f"10{str(k).translate(str.maketrans('0123456789', '⁰¹²³⁴⁵⁶⁷⁸⁹'))}" if n == 10**k else str(n)
    s, se, _ = rows["python_scalar"]
    w, we, wn = rows["cli_wall"]
    c, ce, _ = rows["cli_compute"]
    machine = next(h for h in header if h.startswith("# machine:"))[len("# machine: "):]
    return (
        f"vectorised `gamma_tilde` over {n_text} points: {_sig(v * 1e6, ve * 1e6)} ± {_sig(ve * 1e6, ve * 1e6)} µs per point "
        f"({vn} repeats); a scalar Python call: {_sig(s * 1e6, se * 1e6)} ± {_sig(se * 1e6, se * 1e6)} µs; "
        f"`haff gamma --json`: {_sig(w * 1e3, we * 1e3)} ± {_sig(we * 1e3, we * 1e3)} ms per call ({wn} calls; "
        f"{_sig(c * 1e3, ce * 1e3)} ± {_sig(ce * 1e3, ce * 1e3)} ms of it computing Γ̃, D_RR, D_RS and Γ̃_o), "
        f"so one CLI call costs about {w / v:.0f} vectorised points ({machine})"
    )


def main():
    import numpy as np

    import haff

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=10_000)
    ap.add_argument("--cli-calls", type=int, default=50)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--haff", default=os.environ.get("HAFF_BIN", str(ROOT / "target" / "release" / "haff")))
    ap.add_argument("--out", default=str(TABLE))
    a = ap.parse_args()

    load_before = os.getloadavg()
    rng = np.random.default_rng(2026)
    n = a.points
    xi = rng.uniform(1.1, 5.0, n)
    beta = rng.uniform(0.0, 1.0, n)
    t_r = rng.uniform(0.7, 1.3, n)
    theta = rng.uniform(0.3, 1.0, n)
    method = dict(method="quadrature", tol=1e-10)

    haff.gamma_tilde(xi[:10], beta[:10], 1.0, t_r[:10], theta[:10], **method)  # warm the pool
    vec = []
    for _ in range(a.repeats):
        t0 = time.perf_counter()
        g = haff.gamma_tilde(xi, beta, 1.0, t_r, theta, **method)
        vec.append((time.perf_counter() - t0) / n)

    m = 200
    t0 = time.perf_counter()
    scalar = []
    for i in range(m):
        t1 = time.perf_counter()
        s = haff.gamma_tilde(float(xi[i]), float(beta[i]), 1.0, float(t_r[i]), float(theta[i]), **method)
        scalar.append(time.perf_counter() - t1)
        assert s.value == g.value[i]

    cmd = [a.haff] if Path(a.haff).is_file() else [sys.executable, "-m", "haff"]
    walls, inner = [], []
    for i in range(a.cli_calls):
        args = ["gamma", "--xi", repr(float(xi[i])), "--beta", repr(float(beta[i])), "--t-r", repr(float(t_r[i])),
                "--theta", repr(float(theta[i])), "--method", "quadrature", "--tol", "1e-10", "--json"]
        t0 = time.perf_counter()
        out = subprocess.run([*cmd, *args], capture_output=True, text=True, check=True).stdout
        walls.append(time.perf_counter() - t0)
        j = json.loads(out)
        inner.append(j["seconds"])
        assert j["gamma_tilde"] == g.value[i]  # the same number, bit for bit
    load_after = os.getloadavg()

    commit = subprocess.run(["git", "rev-parse", "--short=12", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    threads = os.environ.get("RAYON_NUM_THREADS", str(os.cpu_count()))
    rows = [
        ("vectorised", *_mean_err(vec), a.repeats, n),
        ("python_scalar", *_mean_err(scalar), m, 1),
        ("cli_wall", *_mean_err(walls), a.cli_calls, 1),
        ("cli_compute", *_mean_err(inner), a.cli_calls, 1),
    ]
    text = io.StringIO()
    text.write(f"# haff {haff.__version__} (commit {commit}) — cost per point of Gamma~ (Eq. 12): vectorised Python call against the CLI (python/benches/gamma_vectorised.py)\n")
    text.write("# units: seconds of wall time per point (per call for the CLI and the scalar Python call)\n")
    text.write(f"# machine: {os.cpu_count()} CPUs, {threads} rayon threads, 1-min load average {load_before[0]:.1f} before and {load_after[0]:.1f} after\n")
    text.write(f"# method: quadrature at rel. tol 1e-10 on both sides; {n} points xi ~ U[1.1, 5], beta ~ U[0, 1], T_S = 1, T_R ~ U[0.7, 1.3], theta ~ U[0.3, 1] (seed 2026); "
               "vectorised: one call over all points per measurement; python_scalar: one scalar call per point (first 200 points); "
               "cli_wall: one `haff gamma --json` process per point (its Gamma~ equals the vectorised one bit for bit, checked); "
               "cli_compute: the CLI's own `seconds` (Gamma~, D_RR, D_RS, Gamma~_o)\n")
    text.write("# errors: standard error of the mean over the measurements\n")
    w = csv.writer(text, lineterminator="\n")
    w.writerow(COLUMNS)
    for name, v, e, k, p in rows:
        w.writerow([name, f"{v:.4e}", f"{e:.2e}", k, p])
    out = Path(a.out)
    tmp = out.with_suffix(".csv.tmp")
    tmp.write_text(text.getvalue())
    os.replace(tmp, out)
    print(text.getvalue(), end="")
    print(f"\nREADME: {readme_sentence(out)}")


if __name__ == "__main__":
    main()
