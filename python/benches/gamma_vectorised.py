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

Each in wall time and in CPU time (summed over threads: the Python process's time for the
vectorised call, the child's user + system time for the CLI); CPU time is the figure the
other load of a shared machine changes least.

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
import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
TABLE = ROOT / "tables" / "python_gamma_cost.csv"
COLUMNS = ["evaluation", "wall [s]", "wall_err [s]", "cpu [s]", "cpu_err [s]", "measurements", "points_per_measurement"]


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
    lines = table.read_text().splitlines()
    machine = next(h for h in lines if h.startswith("# machine:"))[len("# machine: "):]
    body = [ln for ln in lines if not ln.startswith("#")]
    rows = {r["evaluation"]: r for r in csv.DictReader(io.StringIO("\n".join(body)))}

    def q(name, col, scale):
        x, e = float(rows[name][f"{col} [s]"]) * scale, float(rows[name][f"{col}_err [s]"]) * scale
        return f"{_sig(x, e)} ± {_sig(e, e)}"

    n = int(rows["vectorised"]["points_per_measurement"])
    k = len(str(n)) - 1
    n_text = f"10{str(k).translate(str.maketrans('0123456789', '⁰¹²³⁴⁵⁶⁷⁸⁹'))}" if n == 10**k else str(n)
    ratio = float(rows["cli_wall"]["wall [s]"]) / float(rows["vectorised"]["wall [s]"])
    ratio_cpu = float(rows["cli_wall"]["cpu [s]"]) / float(rows["vectorised"]["cpu [s]"])
    return (
        f"a vectorised `gamma_tilde` over {n_text} points costs {q('vectorised', 'wall', 1e6)} µs of wall time "
        f"per point ({q('vectorised', 'cpu', 1e6)} µs of CPU time; {rows['vectorised']['measurements']} calls); "
        f"a scalar Python call {q('python_scalar', 'wall', 1e6)} µs; `haff gamma --json` "
        f"{q('cli_wall', 'wall', 1e3)} ms of wall time per call ({q('cli_wall', 'cpu', 1e3)} ms of CPU time, "
        f"{q('cli_compute', 'wall', 1e3)} ms of it computing Γ̃, D_RR, D_RS and Γ̃_o; {rows['cli_wall']['measurements']} calls). "
        f"One CLI call costs about {ratio:.0f} vectorised points of wall time ({ratio_cpu:.0f} of CPU time); "
        f"measured with {machine}"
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
    vec, vec_cpu = [], []
    for _ in range(a.repeats):
        t0, c0 = time.perf_counter(), time.process_time()  # process time: every thread's CPU
        g = haff.gamma_tilde(xi, beta, 1.0, t_r, theta, **method)
        vec.append((time.perf_counter() - t0) / n)
        vec_cpu.append((time.process_time() - c0) / n)

    m = 200
    scalar, scalar_cpu = [], []
    for i in range(m):
        t0, c0 = time.perf_counter(), time.process_time()
        s = haff.gamma_tilde(float(xi[i]), float(beta[i]), 1.0, float(t_r[i]), float(theta[i]), **method)
        scalar.append(time.perf_counter() - t0)
        scalar_cpu.append(time.process_time() - c0)
        assert s.value == g.value[i]

    cmd = [a.haff] if Path(a.haff).is_file() else [sys.executable, "-m", "haff"]
    walls, cpus, inner = [], [], []
    for i in range(a.cli_calls):
        args = ["gamma", "--xi", repr(float(xi[i])), "--beta", repr(float(beta[i])), "--t-r", repr(float(t_r[i])),
                "--theta", repr(float(theta[i])), "--method", "quadrature", "--tol", "1e-10", "--json"]
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        out = subprocess.run([*cmd, *args], capture_output=True, text=True, check=True).stdout
        walls.append(time.perf_counter() - t0)
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)  # the finished child's CPU time
        cpus.append(r1.ru_utime + r1.ru_stime - r0.ru_utime - r0.ru_stime)
        j = json.loads(out)
        inner.append(j["seconds"])
        assert j["gamma_tilde"] == g.value[i]  # the same number, bit for bit
    load_after = os.getloadavg()

    commit = subprocess.run(["git", "rev-parse", "--short=12", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    threads = os.environ.get("RAYON_NUM_THREADS", str(os.cpu_count()))
    nan = (float("nan"), float("nan"))
    rows = [
        ("vectorised", *_mean_err(vec), *_mean_err(vec_cpu), a.repeats, n),
        ("python_scalar", *_mean_err(scalar), *_mean_err(scalar_cpu), m, 1),
        ("cli_wall", *_mean_err(walls), *_mean_err(cpus), a.cli_calls, 1),
        ("cli_compute", *_mean_err(inner), *nan, a.cli_calls, 1),
    ]
    text = io.StringIO()
    text.write(f"# haff {haff.__version__} (commit {commit}) — cost per point of Gamma~ (Eq. 12): vectorised Python call against the CLI (python/benches/gamma_vectorised.py)\n")
    text.write("# units: seconds per point (per call for the CLI and the scalar Python call): wall = elapsed time; cpu = CPU time summed over threads "
               "(the vectorised call's process time; the CLI child's user + system time), which the machine's load changes far less; "
               "cli_compute: the CLI's own `seconds`, no CPU column\n")
    text.write(f"# machine: {os.cpu_count()} CPUs, {threads} rayon threads, 1-min load average {load_before[0]:.1f} before and {load_after[0]:.1f} after\n")
    text.write(f"# method: quadrature at rel. tol 1e-10 on both sides; {n} points xi ~ U[1.1, 5], beta ~ U[0, 1], T_S = 1, T_R ~ U[0.7, 1.3], theta ~ U[0.3, 1] (seed 2026); "
               "vectorised: one call over all points per measurement; python_scalar: one scalar call per point (first 200 points); "
               "cli_wall: one `haff gamma --json` process per point (its Gamma~ equals the vectorised one bit for bit, checked); "
               "cli_compute: the CLI's own `seconds` (Gamma~, D_RR, D_RS, Gamma~_o)\n")
    text.write("# errors: standard error of the mean over the measurements\n")
    w = csv.writer(text, lineterminator="\n")
    w.writerow(COLUMNS)
    def cell(x, fmt):
        return "" if x != x else format(x, fmt)  # NaN: not measured (empty, never 0)

    for name, v, e, c, ce, k, p in rows:
        w.writerow([name, cell(v, ".4e"), cell(e, ".2e"), cell(c, ".4e"), cell(ce, ".2e"), k, p])
    out = Path(a.out)
    tmp = out.with_suffix(".csv.tmp")
    tmp.write_text(text.getvalue())
    os.replace(tmp, out)
    print(text.getvalue(), end="")
    print(f"\nREADME: {readme_sentence(out)}")


if __name__ == "__main__":
    main()
