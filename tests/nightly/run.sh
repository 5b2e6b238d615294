#!/usr/bin/env bash
# Nightly statistical regression of the model (issue 8; method: module doc of src/regress.rs).
#
# Builds the release binary and runs
#   wlppm regress studies/nightly.toml --baseline results/baseline
# i.e. reruns the nightly study with the baseline's seed, reports whether every number is
# reproduced bit for bit (the exact check), and tests every summary statistic (critical and
# failure lives, PLRF, SE, 95th-percentile rut and fatigue at 0.2/0.4/0.8 M passes, per case and
# L2) against the baseline: Welch + exact Kolmogorov-Smirnov (+ Fisher on defined counts), Holm
# correction at alpha = 0.01 family-wise, case 0 (deterministic) compared exactly (rtol 1e-6).
# Exits with regress's code: 0 consistent, 1 drift (the table of what moved is on stdout),
# 2 error. The full comparison is written to results/regress-nightly/regress.json.
# Extra arguments go to regress (e.g. `--seed 7` for independent replicates, `--all`).
# Takes ~1 min on 2 cores (build excluded).
#
# cron (02:30 every night, in a clone of the repository):
#   30 2 * * *  cd /srv/wlppm && git pull -q --ff-only && tests/nightly/run.sh > results/nightly.log 2>&1 || mail -s "wlppm nightly: drift or error" wlppm-dev@example.org < results/nightly.log
#
# GitHub Actions (.github/workflows/nightly.yml):
#   name: nightly
#   on:
#     schedule: [{ cron: "30 2 * * *" }]
#     workflow_dispatch: {}
#   jobs:
#     regress:
#       runs-on: ubuntu-latest
#       timeout-minutes: 60
#       steps:
#         - uses: actions/checkout@v4
#         - uses: dtolnay/rust-toolchain@stable
#         - run: tests/nightly/run.sh
#         - if: always()
#           uses: actions/upload-artifact@v4
#           with: { name: regress, path: results/regress-nightly/regress.json }
#
# When the drift is intended (a deliberate change of the physics or of studies/nightly.toml):
# re-bless with tests/nightly/bless.sh and commit results/baseline with the change.
set -euo pipefail
cd "$(dirname "$0")/../.."
cargo build --release --locked --quiet
mkdir -p results/regress-nightly
set +e
./target/release/wlppm regress studies/nightly.toml --baseline results/baseline \
    --out results/regress-nightly --json results/regress-nightly/regress.json "$@"
code=$?
set -e
case $code in
    0) echo "nightly regression: consistent with results/baseline" >&2 ;;
    1) echo "nightly regression: DRIFT (see the table above); if intended, re-bless: tests/nightly/bless.sh" >&2 ;;
    *) echo "nightly regression: ERROR (exit $code)" >&2 ;;
esac
exit $code
