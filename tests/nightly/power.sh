#!/usr/bin/env bash
# Measures the false-alarm rate and the detection power of `wlppm regress` on the nightly study
# (studies/nightly.toml): 2·PAIRS runs of the unchanged model at seeds 1000, 1001, … (false alarms
# over PAIRS disjoint seed pairs and over all pairs; calibration of the raw p-values), and SEEDS
# runs each of L1 × 1.1 and of the fatigue constant −40.7 → −40.6 (detection in the same-seed mode
# of the nightly and in the fresh-seed mode; must be 100 %), and of the smaller L1 × 1.03 and
# −40.7 → −40.68 (measured only). Prints the table and writes it to
# $WLPPM_POWER_DIR/power.txt. Runs are cached in $WLPPM_POWER_DIR (default target/regress-power):
# delete it after a change of the model. 72 runs of the nightly study: ≈ 25 min on 2 idle cores
# (72 × ≈ 19 s; up to 2-3 × that on a loaded machine).
#
#   tests/nightly/power.sh                                   # 20 pairs, 8 seeds
#   WLPPM_POWER_PAIRS=5 WLPPM_POWER_SEEDS=2 tests/nightly/power.sh   # quick look
set -euo pipefail
cd "$(dirname "$0")/../.."
export WLPPM_POWER_PAIRS="${WLPPM_POWER_PAIRS:-20}"
export WLPPM_POWER_SEEDS="${WLPPM_POWER_SEEDS:-8}"
exec cargo test --release --locked --test regress -- --ignored --nocapture power_and_false_alarm_rate_of_the_nightly_study
