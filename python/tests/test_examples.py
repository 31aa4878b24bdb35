"""The notebook example (python/examples/figures.py) draws both figures from the committed
tables within the figure standards, and run_dem's progress bar reaches the end."""

import importlib.util
import math

import matplotlib

matplotlib.use("Agg")

import haff  # noqa: E402


def _figures(repo):
    spec = importlib.util.spec_from_file_location("figures", repo / "python" / "examples" / "figures.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _check_axes(fig):
    for ax in fig.axes:
        leg = ax.get_legend()
        if leg is not None:
            assert len(leg.get_texts()) <= 8  # at most 8 legend entries
        for line in ax.get_lines():
            y = line.get_ydata()
            assert len(y) == 0 or any(math.isfinite(v) for v in y)
        (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()  # every plotted point inside (nothing clipped)
        for line in ax.get_lines():
            if line.get_transform() != ax.transData:
                continue  # axhline: x in axes coordinates
            pts = [(x, y) for x, y in zip(line.get_xdata(), line.get_ydata()) if math.isfinite(y)]
            assert all(x0 <= x <= x1 and y0 <= y <= y1 for x, y in pts)


def test_fig7_and_plateaus_from_the_committed_tables(repo, tmp_path):
    mod = _figures(repo)
    import haff
    fit = haff.read_table(repo / "tables" / "d_rs_fit.csv")
    plat = haff.read_table(repo / "tables" / "plateaus.csv")
    pooled = fit[fit["pooled"] == 1]
    assert len(pooled) > 0 and pooled["beta"].isna().all()  # pooled rows leave beta empty
    n_alpha, n_beta = pooled["alpha"].nunique(), plat["beta"].nunique()
    f7 = mod.fig7(repo / "tables")
    # two mean-field curves and one fitted series per alpha of the committed table
    assert len(f7.axes) == 1 and len(f7.axes[0].get_legend().get_texts()) == 2 + n_alpha
    # every pooled fit is drawn, once, at its xi and value
    drawn = sorted(
        (float(x), float(y))
        for bars in f7.axes[0].containers  # one ErrorbarContainer per alpha; [0]: its data line
        for x, y in zip(bars[0].get_xdata(), bars[0].get_ydata())
    )
    assert drawn == sorted(zip(pooled["xi"].astype(float), pooled["d_rs_fit_over_a_ss"].astype(float)))
    _check_axes(f7)
    pl = mod.plateaus(repo / "tables")
    assert len(pl.axes) == 3 * plat["alpha"].nunique()  # alpha x 3 ratios
    _check_axes(pl)
    assert len(pl.axes[2].get_legend().get_texts()) == n_beta  # one entry per beta
    # the title states the table's seed count, not a stale constant
    assert f"{int(plat['seeds'].min())} seeds" in pl._suptitle.get_text()
    f7.savefig(tmp_path / "fig7.png")
    pl.savefig(tmp_path / "plateaus.png")
    assert (tmp_path / "fig7.png").stat().st_size > 10_000


def test_run_dem_progress_bar_reaches_the_end(tmp_path, capfd):
    haff.run_dem(out=tmp_path / "bar", n=128, beta=0.0, seed=2, until_temperature=0.7, backend="cpu")
    err = capfd.readouterr().err
    assert "haff dem" in err and "100.0%" in err
