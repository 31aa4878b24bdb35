"""hcs against `haff hcs --json`, evolve against `haff evolve` (every printed digit), the
exact Haff law of a sphere gas, and bad arguments."""

import csv

import numpy as np
import pytest

import haff


@pytest.mark.parametrize("xi, beta, alpha", [(2.0, 0.5, 0.9), (1.25, 1.0, 0.95), (3.0, 0.0, 0.8)])
def test_hcs_matches_cli(cli_json, xi, beta, alpha):
    j = cli_json("hcs", "--xi", xi, "--beta", beta, "--alpha", alpha)
    st = haff.hcs(xi, beta, alpha).as_dict()
    j.pop("seconds"), st.pop("seconds")
    assert st == j
    if beta == 1.0:
        assert st["t_r_over_t_s"] is None


def test_hcs_nodes_option_matches_cli(cli_json):
    j = cli_json("hcs", "--xi", 2.5, "--beta", 0.25, "--alpha", 0.9, "--nodes", 16)
    st = haff.hcs(2.5, 0.25, 0.9, nodes=16)
    assert (st.theta_over_t_r, st.theta_over_t_r_err, st.zeta) == (j["theta_over_t_r"], j["theta_over_t_r_err"], j["zeta"])


def _rust_e15(v):
    """Rust's `{:.15e}`: 16 significant digits, exponent without sign padding (1.5e-1)."""
    m, e = f"{v:.15e}".split("e")
    return f"{m}e{int(e)}"


def _cli_rows(path):
    lines = [ln for ln in path.read_text().splitlines() if not ln.startswith("#")]
    return list(csv.reader(lines))


@pytest.mark.parametrize("beta", [0.5, 1.0])
def test_evolve_matches_cli(cli, tmp_path, beta):
    out = tmp_path / "theory.csv"
    cli("evolve", "--xi", 1.5, "--beta", beta, "--alpha", 0.9, "--until-temperature", 0.1, "--out", out)
    rows = _cli_rows(out)
    df = haff.evolve(1.5, beta, 0.9, until_temperature=0.1)
    assert [f"{c} [{u}]" for c, u in df.attrs["units"].items()] == rows[0]
    assert len(df) == len(rows) - 1
    for r, (_, x) in zip(rows[1:], df.iterrows()):
        mine = ["" if np.isnan(v) else _rust_e15(v) for v in x.to_numpy()]
        assert mine == r


def test_evolve_sphere_gas_follows_haff_law():
    # beta = 0 (tracer rods): T = T_S obeys T(t)/T(0) = (1 + tau)^-2 exactly; the
    # integrator's local tolerance 1e-10 per step over ~1e2 steps bounds the error by 1e-8
    df = haff.evolve(3.0, 0.0, 0.9, until_temperature=0.01)
    assert df.attrs["steps"][0] < 1000
    assert np.max(np.abs(df["T"] * (1 + df["tau"]) ** 2 - 1)) < 1e-8
    assert df["T"].iloc[-1] <= 0.01


@pytest.mark.parametrize(
    "call, flag, argument",
    [
        (lambda: haff.hcs(1.0, 0.5, 0.9), "--xi", "xi"),
        (lambda: haff.hcs(2.0, 0.5, 1.5), "--alpha", "alpha"),
        (lambda: haff.hcs(2.0, -0.5, 0.9), "--beta", "beta"),
        (lambda: haff.hcs(2.0, 0.5, 0.9, nodes=2), "--nodes", "nodes"),
        (lambda: haff.hcs("2", 0.5, None), "--alpha", "alpha"),
        (lambda: haff.evolve(2.0, 0.5, 1.0), "--until-time", "until_time"),
        (lambda: haff.evolve(2.0, 0.5, 0.9, until_temperature=2.0), "--until-temperature", "until_temperature"),
        (lambda: haff.evolve(2.0, 0.5, 0.9, t_s0=-1.0), "--t-s0", "t_s0"),
        (lambda: haff.evolve(2.0, 0.5, 0.9, theta0=0.0), "--theta0", "theta0"),
        (lambda: haff.evolve(2.0, 0.5, 0.9, density=0.0), "--density", "density"),
        (lambda: haff.evolve(2.0, 0.5, 0.9, points_per_decade=0), "--points-per-decade", "points_per_decade"),
        (lambda: haff.evolve(2.0, 0.5, 0.9, max_steps=1.5), "--max-steps", "max_steps"),
    ],
)
def test_bad_arguments(call, flag, argument):
    with pytest.raises(ValueError, match=flag) as e:
        call()
    assert isinstance(e.value, haff.ArgumentError)
    assert (e.value.argument, e.value.flag) == (argument, flag)


def test_hcs_error_message_is_the_clis(cli):
    p = cli("hcs", "--xi", "1", "--beta", "0.5", "--alpha", "0.9", check=False)
    assert p.returncode == 2
    with pytest.raises(ValueError) as e:
        haff.hcs(1.0, 0.5, 0.9)
    assert p.stderr.strip() == f"Error: {e.value}"
