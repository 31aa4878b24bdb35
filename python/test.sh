#!/usr/bin/env bash
# The Python half of the README's test command: build the package (maturin wheel) into a
# virtual environment and run its pytest suite against the `haff` binary that
# `cargo test --release` built (target/release/haff). Exits non-zero when pytest fails.
#
# The venv lives in target/py-venv (ignored; reused, the package itself is rebuilt every
# time). Cargo builds the extension in the main target directory: crates compiled with
# the same features are shared with the main build (most are not: the extension unifies
# other features of syn, once_cell, ..., so it compiles the crate a second time).
set -euo pipefail
cd "$(dirname "$0")/.."
root="$PWD"
venv="${HAFF_VENV:-$root/target/py-venv}"
bin="$root/target/release/haff"
if [ ! -x "$bin" ]; then
    echo "python/test.sh: $bin is missing: run cargo test --release (or cargo build --release) first" >&2
    exit 1
fi
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
fi
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$root/target}"
"$venv/bin/pip" install -q pytest tqdm matplotlib numpy pandas
"$venv/bin/pip" install -q --force-reinstall --no-deps ./python
# from the root, so that `import haff` finds the installed package, not python/haff
HAFF_BIN="$bin" "$venv/bin/python" -m pytest -q -p no:cacheprovider python/tests
