"""Shared fixtures: the reference command line and the repository paths."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def _cli_prefix():
    """The `haff` command the tests compare with: $HAFF_BIN (must exist when set), else
    the cargo-built binary target/release/haff, else this package's `python -m haff`."""
    env = os.environ.get("HAFF_BIN")
    if env:
        if not Path(env).is_file():
            raise RuntimeError(f"HAFF_BIN={env} does not exist")
        return [env]
    built = REPO / "target" / "release" / "haff"
    if built.is_file():
        return [str(built)]
    return [sys.executable, "-m", "haff"]


@pytest.fixture(scope="session")
def cli():
    """Run the CLI; returns the CompletedProcess (text)."""
    prefix = _cli_prefix()

    def run(*args, check=True):
        p = subprocess.run([*prefix, *map(str, args)], capture_output=True, text=True)
        if check and p.returncode != 0:
            raise AssertionError(f"haff {' '.join(map(str, args))} failed ({p.returncode}): {p.stderr}")
        return p

    run.prefix = prefix
    return run


@pytest.fixture(scope="session")
def cli_json(cli):
    """Run the CLI with --json and parse its output."""

    def run(*args):
        return json.loads(cli(*args, "--json").stdout)

    return run


@pytest.fixture(scope="session")
def repo():
    return REPO
