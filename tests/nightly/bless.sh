#!/usr/bin/env bash
# Re-bless the nightly baseline ON PURPOSE, after an intended change of the model or of
# studies/nightly.toml (never to silence a drift you do not understand):
#
#   1. tests/nightly/run.sh                 # see what moved, and convince yourself it should
#   2. tests/nightly/bless.sh               # rerun the nightly study, rewrite results/baseline/
#   3. tests/nightly/run.sh                 # must now exit 0 with "exact check: identical"
#   4. git add results/baseline studies/nightly.toml
#      git commit -m "rebless nightly baseline: <why the numbers moved; paste the drift table>"
#
# The baseline is made with the study file's seed (pass `--seed S` to choose another) and
# records the wlppm version, study name, seed and study-file hash in results/baseline/baseline.json.
# Extra arguments go to `wlppm regress --bless` (e.g. `--at-passes 2e5,4e5,8e5`, `--threads 2`).
set -euo pipefail
cd "$(dirname "$0")/../.."
cargo build --release --locked --quiet
./target/release/wlppm regress studies/nightly.toml --baseline results/baseline --bless \
    --out results/regress-nightly "$@"
git status --short results/baseline || true
echo "now commit it: git add results/baseline studies/nightly.toml && git commit (say why the numbers moved)" >&2
