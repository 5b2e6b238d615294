#!/usr/bin/env bash
# The README's test command (and what .ci/run calls): installs what the tests need on a fresh
# machine, then runs every test. Everything is built once, in the release profile, which the
# main job (`cargo run --release -- run studies/minor_road.toml`) shares.
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n=== %s (%s)\n' "$1" "$(date -u +%H:%M:%S)"; }

step "set-up: pyarrow for the Parquet schema check"
if ! python3 -c "import pyarrow" 2>/dev/null; then
    python3 -m pip install --quiet --disable-pip-version-check pyarrow
fi
python3 -c "import pyarrow; print('pyarrow', pyarrow.__version__)"

step "unit and integration tests"
cargo test --release --locked

step "a real smoke study read back by pyarrow against the documented schema"
smoke=$(mktemp -d)
trap 'rm -rf "$smoke"' EXIT
target/release/wlppm run studies/smoke.toml --out "$smoke" --threads 2 --quiet
python3 tests/pyarrow_schema.py "$smoke"

step "Slurm end-to-end: 4-task job array, merge, byte comparison"
tests/slurm/e2e.sh

step "all tests passed"
