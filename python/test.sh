#!/usr/bin/env bash
# The Python half of the README's test command (`... && cargo test --release &&
# python/test.sh`); also runs on its own on a clean clone. Steps:
#  1. target/release/haff at this commit: `cargo build --release` unless it is fresh (the
#     tests compare the package with this binary, provenance lines included);
#  2. a virtual environment in target/py-venv (created when missing or broken; override
#     with HAFF_VENV) with python/test-requirements.txt installed from PyPI (nothing else
#     is fetched but the crates cargo fetches from crates.io);
#  3. the package built by maturin (no build isolation: the venv's pinned maturin) and
#     installed, the extension compiled in the main target directory (crates compiled
#     with the same features are shared with the main build);
#  4. pytest on python/tests against target/release/haff. Exits non-zero on any failure.
set -euo pipefail
cd "$(dirname "$0")/.."
root="$PWD"
venv="${HAFF_VENV:-$root/target/py-venv}"
bin="$root/target/release/haff"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$root/target}"
if [ "$CARGO_TARGET_DIR" != "$root/target" ]; then
    bin="$CARGO_TARGET_DIR/release/haff"
fi

# Fresh: the binary names this commit (its provenance; HAFF_COMMIT when set) and no source
# file is newer than it. `cargo test --release` leaves such a binary, built with the
# dev-dependencies' features, which a plain `cargo build` would compile again (~2 min).
fresh() {
    local v want
    [ -x "$bin" ] || return 1
    v="$("$bin" --version 2>/dev/null)" || return 1
    want="${HAFF_COMMIT:-$(git rev-parse --short=12 HEAD 2>/dev/null)}" || return 1
    [ -n "$want" ] && [[ "$v" == *"(commit ${want:0:12})"* ]] || return 1
    [ -z "$(find src shaders Cargo.toml Cargo.lock -newer "$bin" -print -quit)" ]
}
if fresh; then
    echo "python/test.sh [${SECONDS} s]: $bin is fresh ($("$bin" --version))" >&2
else
    echo "python/test.sh [${SECONDS} s]: cargo build --release (target/release/haff missing or stale)" >&2
    cargo build --release --quiet
fi

if ! "$venv/bin/python" -c 'import sys; sys.exit(sys.version_info < (3, 11))' 2>/dev/null; then
    echo "python/test.sh [${SECONDS} s]: creating the venv $venv" >&2
    rm -rf "$venv"
    python3 -m venv "$venv"
fi
"$venv/bin/python" -m pip install -q --disable-pip-version-check -r python/test-requirements.txt
# the build backend runs the venv's `maturin` executable by name
export PATH="$venv/bin:$PATH"
echo "python/test.sh [${SECONDS} s]: building and installing the package (maturin)" >&2
"$venv/bin/python" -m pip install -q --disable-pip-version-check --no-build-isolation --no-deps --force-reinstall ./python

# from the root, so that `import haff` finds the installed package, not python/haff
echo "python/test.sh [${SECONDS} s]: pytest python/tests" >&2
HAFF_BIN="$bin" "$venv/bin/python" -m pytest -q -p no:cacheprovider python/tests

echo "python/test.sh [${SECONDS} s]: done" >&2
