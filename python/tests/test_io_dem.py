"""read_table on the committed tables (with and without '#' header lines), run_dem on a
fresh small run against the CLI's own run, KeyboardInterrupt with resume, engines and bad
scene values."""

import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

import haff

TABLES = ["d_rr_d_rs.csv", "d_rs_fit.csv", "plateaus.csv", "hcs_ratios.csv", "speed_vs_error.csv"]

# A small, quick scene (spheres and rods, CPU backend; about a second on two cores)
SMALL = dict(n=256, beta=0.5, xi=2.0, alpha=0.9, seed=3, until_temperature=0.5, backend="cpu")


@pytest.mark.parametrize("name", TABLES)
def test_read_table_clean_names_units_and_header(repo, tmp_path, name):
    path = repo / "tables" / name
    df = haff.read_table(path)
    assert len(df) > 0
    assert all("[" not in c and " " not in c for c in df.columns)
    raw_header = [ln for ln in path.read_text().splitlines() if not ln.startswith("#")][0].split(",")
    assert len(df.columns) == len(raw_header)
    for c, raw in zip(df.columns, raw_header):
        unit = df.attrs["units"][c]
        assert raw == (f"{c} [{unit}]" if unit else c)
    # the same table without its '#' provenance lines reads to the same frame
    bare = tmp_path / name
    bare.write_text("\n".join(ln for ln in path.read_text().splitlines() if not ln.startswith("#")) + "\n")
    df2 = haff.read_table(bare)
    assert df2.equals(df) and df2.attrs["units"] == df.attrs["units"]
    assert df2.attrs["header"] == [] and (df.attrs["header"] != [] or path.read_text()[0] != "#")


def test_d_rr_table_agrees_with_the_calculator(repo):
    # the committed table (rel. tol 1e-12) and the default call (1e-10) differ by no more
    # than the two error estimates together
    df = haff.read_table(repo / "tables" / "d_rr_d_rs.csv")
    assert df.attrs["units"]["d_rr"] == "d^2"
    g = haff.d_rr(df["xi"].to_numpy())
    assert np.all(np.abs(g.value - df["d_rr"]) <= g.error + df["d_rr_err"])
    s = haff.d_rs(df["xi"].to_numpy())
    assert np.all(np.abs(s.value - df["d_rs"]) <= s.error + df["d_rs_err"])


def test_run_dem_fresh_run_equals_the_clis(cli, tmp_path):
    df = haff.run_dem(out=tmp_path / "py", progress=False, echo=False, **SMALL)
    assert list(df.columns[:6]) == ["time", "tau", "T", "T_S", "T_R", "theta"]
    assert df.attrs["units"]["time"] == "d sqrt(m/T0)" and df.attrs["units"]["T"] == "T0"
    assert df.attrs["scene"]["n"] == 256 and df.attrs["scene"]["backend"] == "cpu"
    assert df.attrs["status"].startswith("finished") and df.attrs["checkpoint"]
    assert df["time"].iloc[0] == 0.0 and df["T"].iloc[-1] <= 0.5 < df["T"].iloc[0]
    # T is the mixture of the partial temperatures (Eq. 1), to round-off
    mix = 0.5 * df["T_S"] + 0.5 * (df["T_R"] + df["theta"])
    assert np.allclose(mix, df["T"], rtol=1e-12, atol=0)
    # the CLI's own run of the same scene: the same file, byte for byte
    toml = tmp_path / "scene.toml"
    toml.write_text(haff.dem.scene_toml(SMALL))
    cli("dem", "--scene", toml, "--out", tmp_path / "cli", "--quiet")
    assert (tmp_path / "cli" / "timeseries.csv").read_bytes() == (tmp_path / "py" / "timeseries.csv").read_bytes()
    # a scene file and keyword overrides give the same run
    df3 = haff.run_dem(toml, out=tmp_path / "py3", progress=False, echo=False, seed=3)
    assert df3.equals(df)


def _children_of(out):
    """Processes whose command line names the run directory (the simulator child)."""
    hits = []
    for p in Path("/proc").iterdir():
        if p.name.isdigit():
            try:
                cmd = (p / "cmdline").read_bytes().replace(b"\0", b" ").decode()
            except OSError:
                continue
            if f"--out {out}" in cmd and "-m haff dem" in cmd:
                hits.append(int(p.name))
    return hits


def test_keyboard_interrupt_keeps_the_checkpoint_and_resume_finishes(tmp_path):
    out = tmp_path / "run"
    scene = dict(n=512, beta=0.5, xi=2.0, alpha=0.9, seed=5, until_temperature=0.02, backend="cpu")
    script = textwrap.dedent(
        f"""
        import haff
        haff.run_dem(out={str(out)!r}, progress=False, echo=False, **{scene!r})
        """
    )
    p = subprocess.Popen([sys.executable, "-c", script], stderr=subprocess.PIPE, text=True)
    ck = out / "checkpoint.json"
    deadline = time.monotonic() + 120
    while not ck.is_file() and time.monotonic() < deadline and p.poll() is None:
        time.sleep(0.05)
    assert p.poll() is None, "the run ended before it could be interrupted: make the scene longer"
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert p.returncode != 0 and "KeyboardInterrupt" in err and "resume=True" in err, err
    assert _children_of(out) == []
    status = json.loads((out / "run.json").read_text())["status"]
    assert status == "running", "the interrupt came after the end of the run"
    rows_before = len(haff.read_run(out))
    df = haff.run_dem(out=out, resume=True, progress=False, echo=False)
    assert df.attrs["status"].startswith("finished") and len(df) >= rows_before
    assert df["T"].iloc[-1] <= 0.02


def test_engines_and_event_engine():
    assert "soft" in haff.engines()
    if "event" not in haff.engines():
        with pytest.raises(ValueError, match="--engine"):
            haff.run_dem(out="/nonexistent/never-written", engine="event", n=64)
    with pytest.raises(ValueError, match="--engine"):
        haff.run_dem(out="/nonexistent/never-written", engine="warp", n=64)


@pytest.mark.skipif("event" not in haff.engines(), reason="no event-driven engine in this build (main without --engine)")
def test_event_engine_run(tmp_path):
    df = haff.run_dem(out=tmp_path / "ev", engine="event", progress=False, echo=False, **SMALL)
    assert df["T"].iloc[-1] <= 0.5


@pytest.mark.parametrize("bad, flag", [(dict(beta=1.5), "beta"), (dict(bogus_key=1), "bogus_key"), (dict(alpha="x"), "--scene")])
def test_bad_scene_values_raise_value_error(tmp_path, bad, flag):
    with pytest.raises(ValueError, match=flag):
        haff.run_dem(out=tmp_path / "bad", progress=False, echo=False, **dict(SMALL, **bad))


def test_progress_fraction_mirrors_the_driver():
    f = haff.dem._progress_fraction
    assert f({"until_temperature": 0.01}, 5.0, 0.1, math.nan) == pytest.approx(0.5)
    assert f({"until_time": 10.0}, 5.0, 0.1, math.nan) == 0.5
    assert f({}, 5.0, 0.1, 1.0) == 0.0
