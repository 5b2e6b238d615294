#!/usr/bin/env bash
# The README's test command (and what .ci/run calls): installs what the tests need on a fresh
# machine, then runs every test.
#
# Needs: a Rust toolchain (1.89+); network for crates.io (unless CARGO_HOME already holds the
# locked crates) and for PyPI (the Python packages of tests/requirements.txt, installed into a
# virtual environment under target/pyenv, so the system Python is never touched); root with
# apt-get for the Slurm end-to-end test (it installs slurm-wlm and munge; without root or apt it
# is skipped with a loud message). Each missing prerequisite is reported in one line.
#
# Builds are shared with the main job: `cargo run --release -- run studies/minor_road.toml` and
# `cargo test --release` compile the same dependency artifacts (Cargo.toml: resolver = "1"), so
# after the main job only the dev-dependencies and wlppm's test targets are compiled here.
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n=== %s (%s)\n' "$1" "$(date -u +%H:%M:%S)"; }
need() { printf '\ntests/run.sh: %s\n' "$1" >&2; exit 1; }
is_root() { [[ $(id -u) -eq 0 ]]; }
have() { command -v "$1" >/dev/null 2>&1; }
apt_install() { DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "$@" >/dev/null 2>&1 ||
    { DEBIAN_FRONTEND=noninteractive apt-get update -q >/dev/null 2>&1 &&
      DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "$@" >/dev/null 2>&1; }; }

step "set-up: Rust toolchain and crates"
have cargo || need "cargo not found: install Rust 1.89 or newer (https://rustup.rs), then rerun."
host=$(rustc -vV | sed -n 's/^host: //p')
cargo fetch --locked --quiet --target "$host" ||
    need "could not fetch the locked crates: the first build needs network access to crates.io (or a CARGO_HOME that already holds them)."

step "set-up: Python virtual environment target/pyenv with tests/requirements.txt"
VENV=target/pyenv
PY=$VENV/bin/python
if ! have python3; then
    if is_root && have apt-get; then
        apt_install python3 python3-venv || need "python3 is missing and apt-get could not install it (no network?): install python3 and python3-venv."
    else
        need "python3 not found: install Python 3 with its venv module (Debian/Ubuntu: apt-get install python3 python3-venv), then rerun."
    fi
fi
if ! "$PY" -m pip --version >/dev/null 2>&1; then
    rm -rf "$VENV"
    if ! python3 -m venv "$VENV" >/dev/null 2>&1; then
        rm -rf "$VENV"
        pyver=$(python3 -c 'import sys; print(f"{sys.version_info[0]}.{sys.version_info[1]}")')
        if is_root && have apt-get; then
            echo "python3 -m venv is not available; installing python3-venv with apt-get"
            apt_install python3-venv || apt_install "python${pyver}-venv" || true
        fi
        python3 -m venv "$VENV" >/dev/null 2>&1 || {
            rm -rf "$VENV"
            need "python3 -m venv does not work: install the venv module (Debian/Ubuntu: apt-get install python3-venv or python${pyver}-venv), then rerun."
        }
    fi
fi
if ! cmp -s tests/requirements.txt "$VENV/requirements.installed"; then
    "$PY" -m pip install --quiet --disable-pip-version-check -r tests/requirements.txt ||
        need "pip could not install tests/requirements.txt into $VENV: this needs network access to PyPI (or a pip index/proxy configured)."
    cp tests/requirements.txt "$VENV/requirements.installed"
fi
"$PY" -c "import pyarrow; print('pyarrow', pyarrow.__version__, 'in', '$VENV')"
# Every Python use in the tests (cargo tests included) goes through this interpreter.
WLPPM_PYTHON=$(cd "$VENV/bin" && pwd)/python
export WLPPM_PYTHON

step "unit and integration tests"
cargo test --release --locked

step "a real smoke study read back by pyarrow against the documented schema"
smoke=$(mktemp -d)
trap 'rm -rf "$smoke"' EXIT
target/release/wlppm run studies/smoke.toml --out "$smoke" --threads 2 --quiet
"$WLPPM_PYTHON" tests/pyarrow_schema.py "$smoke"

step "Slurm end-to-end: 4-task job array, merge, byte comparison"
if ! is_root; then
    echo "tests/run.sh: not root, so the Slurm end-to-end test will be skipped (it runs its daemons as SlurmUser=root and installs slurm-wlm and munge with apt-get)."
fi
tests/slurm/e2e.sh

step "all tests passed"
