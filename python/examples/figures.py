"""Fig. 7 (D_RR and D_RS against xi) and the plateaus of the temperature ratios against xi,
from the committed tables alone, with matplotlib. Paste into a notebook cell (then call
``fig7()`` / ``plateaus()``) or run ``python python/examples/figures.py [--out DIR]`` from
the repository root to write ``fig7.png`` and ``plateaus_vs_xi.png``.

Tables (see the README): ``tables/d_rr_d_rs.csv`` (D_RR by quadrature, D_RS in closed
form), ``tables/d_rs_fit.csv`` (D_RS fitted to the DEM Haff collapse; seeds per scene in its header),
``tables/plateaus.csv`` (DEM plateaus, mean and error over the seeds) and
``tables/hcs_ratios.csv`` (the cooling state predicted by ``haff hcs``). Areas in units of
``<1>_SS = 4 pi d^2``, as in the paper's Fig. 7; ratios dimensionless.
"""

import argparse
import re
from pathlib import Path

import matplotlib

if __name__ == "__main__":
    matplotlib.use("Agg")
import matplotlib.pyplot as plt

import haff

TABLES = Path(__file__).resolve().parents[2] / "tables"


def fig7(tables=TABLES):
    """D_RR/<1>_SS and D_RS/<1>_SS against xi: mean field (lines) and the D_RS fitted to the
    DEM (points, all compositions together, one marker per alpha; error bars: max of the
    seed spread and the curvature error). D_RS data and its prediction share a colour."""
    d = haff.read_table(Path(tables) / "d_rr_d_rs.csv")
    fit = haff.read_table(Path(tables) / "d_rs_fit.csv")
    # the pooled fits (one per xi and alpha over every beta of the grid; beta empty)
    fit = fit[fit["pooled"] == 1]
    if fit.empty:
        raise ValueError(f"{Path(tables) / 'd_rs_fit.csv'} has no pooled D_RS fit (pooled = 1)")
    a_ss = fit["d_rs_fit"] / fit["d_rs_fit_over_a_ss"]  # <1>_SS = 4 pi d^2, from the table
    xmax = max(4.2, fit["xi"].max() + 0.2)
    d = d[d["xi"] <= xmax]  # the table runs to xi = 10; show the range of the DEM fits
    fig, ax = plt.subplots(figsize=(5.5, 4), constrained_layout=True)
    ax.plot(d["xi"], d["d_rr_over_a_ss"], color="C1", label="$D_{RR}$, mean field")
    ax.plot(d["xi"], d["d_rs_over_a_ss"], color="C0", label="$D_{RS}$, mean field")
    for (alpha, g), marker in zip(fit.groupby("alpha"), "os^"):
        ax.errorbar(
            g["xi"], g["d_rs_fit_over_a_ss"], yerr=g["d_rs_fit_err"] / a_ss[g.index],
            color="C0", marker=marker, linestyle="none", capsize=2, mfc="white",
            label=f"$D_{{RS}}$ fitted to DEM, α = {alpha}",
        )

    ax.set_xlabel("aspect ratio ξ")
    ax.set_ylabel("$D / \\langle 1\\rangle_{SS}$   ($\\langle 1\\rangle_{SS} = 4\\pi d^2$)")
    ax.set_title("Fig. 7: D coefficients of Eq. (15)")
    ax.legend(fontsize=8)
    return fig


def _scene_note(table):
    """``N = 1024, η = 0.007, 8 seeds`` from a DEM table's ``#`` header (``N:``, ``grid:``)
    and its ``seeds`` column (a range where the scenes differ)."""
    head = dict(ln.split(":", 1) for ln in table.attrs["header"] if ":" in ln)
    parts = []
    if "N" in head:
        parts.append(f"N = {head['N'].strip()}")
    m = re.search(r"eta = ([0-9.eE+-]+)", head.get("grid", ""))
    if m:
        parts.append(f"η = {m[1]}")
    lo, hi = int(table["seeds"].min()), int(table["seeds"].max())
    parts.append(f"{lo} seeds" if lo == hi else f"{lo}-{hi} seeds")
    return ", ".join(parts)


RATIOS = [
    ("t_r_over_t_s", "$T_R/T_S$"),
    ("theta_over_t_r", "$\\theta/T_R$"),
    ("t_r_over_t", "$T_R/T$"),
]


def plateaus(tables=TABLES):
    """Plateaus of T_R/T_S, theta/T_R, T_R/T against xi, one panel per ratio (columns) and
    restitution coefficient (rows): DEM plateaus (points with errors, one colour per
    beta; hollow where a seed had no plateau) and the predicted cooling state of
    ``haff hcs`` (line, same colour); equipartition dashed."""
    p = haff.read_table(Path(tables) / "plateaus.csv")
    h = haff.read_table(Path(tables) / "hcs_ratios.csv")
    xmax = p["xi"].max() + 0.25
    # the prediction over the range of the data (at xi = 1.1 theta/T_R ~ 6 would squash the panel)
    h = h[(h["xi"] >= p["xi"].min()) & (h["xi"] <= xmax)]
    alphas = sorted(p["alpha"].unique())
    betas = sorted(p["beta"].unique())
    fig, axes = plt.subplots(
        len(alphas), len(RATIOS), figsize=(11, 3.2 * len(alphas)), sharex=True,
        squeeze=False, constrained_layout=True,
    )
    for i, alpha in enumerate(alphas):
        for k, (key, label) in enumerate(RATIOS):
            ax = axes[i, k]
            for c, beta in enumerate(betas):
                d = p[(p["alpha"] == alpha) & (p["beta"] == beta)]
                ok = (d[f"{key}_status"] == "plateau") & d[key].notna()
                if d[key].isna().all():
                    continue  # the ratio does not exist at this beta (T_R/T_S at beta = 1)
                col = f"C{c}"
                ax.errorbar(d["xi"][ok], d[key][ok], yerr=d[f"{key}_err"][ok], color=col,
                            marker="o", ms=4, linestyle="none", capsize=2)
                if (~ok & d[key].notna()).any():
                    ax.plot(d["xi"][~ok], d[key][~ok], color=col, marker="o", mfc="white", linestyle="none")
                th = h[(h["alpha"] == alpha) & (h["beta"] == beta)]
                ax.plot(th["xi"], th[key], color=col, lw=1, label=f"β = {beta:g}")
            eq = p[p["alpha"] == alpha][[f"{key}_equipartition", "beta"]]
            if key != "t_r_over_t":  # T_R/T's equipartition value depends on beta: in the table
                ax.axhline(eq[f"{key}_equipartition"].iloc[0], color="0.5", ls="--", lw=0.8)
            ax.set_title(f"{label}, α = {alpha}", fontsize=10)
            if i == len(alphas) - 1:
                ax.set_xlabel("aspect ratio ξ")
    axes[0, -1].legend(title="DEM (points), haff hcs (lines)", fontsize=8, title_fontsize=8)
    fig.suptitle(f"Cooling-state plateaus against ξ ({_scene_note(p)}); dashed: equipartition", fontsize=10)
    return fig


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tables", default=str(TABLES))
    ap.add_argument("--out", default=".")
    a = ap.parse_args()
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    fig7(a.tables).savefig(out / "fig7.png", dpi=120)
    plateaus(a.tables).savefig(out / "plateaus_vs_xi.png", dpi=120)
    print(f"wrote {out / 'fig7.png'} and {out / 'plateaus_vs_xi.png'}")
