#!/usr/bin/env bash
# A wlppm study as a Slurm job array: array task i runs shard i of N (`wlppm run --shard N`
# takes i from SLURM_ARRAY_TASK_ID), every task writes into one shared results directory, and
# `wlppm merge` joins them into the same tables and summary.json as a single-process run, byte
# for byte.
#
# Submit (from the directory the study paths are relative to):
#
#   export WLPPM_STUDY=studies/minor_road.toml WLPPM_OUT=$PWD/results/minor_road WLPPM_SHARDS=8
#   jobid=$(sbatch --parsable --array=0-$((WLPPM_SHARDS - 1)) deploy/slurm/wlppm-array.sbatch)
#   sbatch --dependency=afterok:$jobid --wrap "wlppm merge $WLPPM_OUT"      # after all tasks
#
# Rules:
# * --array must be numbered 0 … N−1 with N = WLPPM_SHARDS (the default, 0-7, matches
#   WLPPM_SHARDS=8). To rerun failed tasks only, submit those indices (e.g. --array=2,5) with
#   the same WLPPM_SHARDS: each task resumes its shard (--resume), keeping finished groups.
# * WLPPM_OUT must be on a file system every node sees (NFS, Lustre, GPFS). Shards own disjoint
#   part files and separate manifests, so they never write the same file.
# * Threads per task default to --cpus-per-task (SLURM_CPUS_PER_TASK).
# * A task is safe to kill, preempt or requeue at any moment: parts are written atomically and
#   the rerun resumes. Exit code 2 means bad input, a runtime error, or some realizations failed
#   (listed in the task's log and recorded with status "error"; a rerun retries them).
# * If the study refers to measured files by relative paths, pass the original study file to
#   merge: `wlppm merge $WLPPM_OUT --study $WLPPM_STUDY`.
#
# This script is run for real by tests/slurm/e2e.sh (a single-host cluster in CI).
#
#SBATCH --job-name=wlppm
#SBATCH --array=0-7
#SBATCH --cpus-per-task=2
#SBATCH --time=04:00:00
#SBATCH --output=wlppm-%A_%a.out
#SBATCH --requeue

set -euo pipefail

WLPPM=${WLPPM:-wlppm}
: "${WLPPM_STUDY:?set WLPPM_STUDY to the study file (TOML or JSON)}"
: "${WLPPM_OUT:?set WLPPM_OUT to the shared results directory}"
SHARDS=${WLPPM_SHARDS:-8}

if [[ -z ${SLURM_ARRAY_TASK_ID:-} ]]; then
    echo "error: not inside a Slurm job array; submit with sbatch --array=0-$((SHARDS - 1))" >&2
    exit 2
fi
if ((SLURM_ARRAY_TASK_MAX >= SHARDS)); then
    echo "error: array task ids run to $SLURM_ARRAY_TASK_MAX but WLPPM_SHARDS=$SHARDS;" \
        "submit --array=0-$((SHARDS - 1)) or set WLPPM_SHARDS" >&2
    exit 2
fi

echo "wlppm shard $SLURM_ARRAY_TASK_ID/$SHARDS of $WLPPM_STUDY on $(hostname) with ${SLURM_CPUS_PER_TASK:-all} CPUs -> $WLPPM_OUT"
exec "$WLPPM" run "$WLPPM_STUDY" --out "$WLPPM_OUT" --shard "$SHARDS" --resume --no-report
