#!/usr/bin/env bash
# End-to-end test of sharding on a real distributed engine (issue 7): a single-host Slurm
# cluster from Debian's slurm-wlm and munge, started without systemd in a temporary directory;
# deploy/slurm/wlppm-array.sbatch submitted as a 4-task job array over studies/smoke.toml
# (`wlppm run --shard 4`, index from SLURM_ARRAY_TASK_ID); `wlppm merge`; every Parquet table
# and summary.json compared byte for byte with a single-process run.
#
# Cluster: munged with a private key and socket; slurmctld and slurmd in the foreground (-D)
# with stdin from /dev/null, bound to localhost on free ports, SlurmUser=root, state, spool,
# logs and PID files in the temporary directory; RealMemory below what `slurmd -C` reports.
# The EXIT trap cancels the job, stops exactly the daemons this script started (by their
# recorded PIDs) and any process of this cluster still alive (tagged through its environment
# with this run's temporary directory), checks that none is left, and removes the directory —
# also when the test fails or is interrupted.
#
# Needs root (SlurmUser=root; apt-get). Installs slurm-wlm and munge with apt-get if missing;
# exits 0 with a loud SKIPPED message only if they cannot be installed (no network, no apt).
#
# Usage: tests/slurm/e2e.sh            (WLPPM=path/to/wlppm to use a given binary)
# Budget: well under 5 minutes (typically ~30 s after the packages are installed).

set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
T0=$(date +%s.%N)
elapsed() { awk -v a="$T0" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }'; }
log() { echo "[slurm-e2e +$(elapsed)s] $*" >&2; }
die() {
    log "FAILED: $*"
    exit 1
}
skip() {
    {
        echo "######################################################################"
        echo "# SKIPPED: tests/slurm/e2e.sh did not run: $*"
        echo "# The Slurm end-to-end test of sharding was NOT executed."
        echo "######################################################################"
    } >&2
    exit 0
}

# ---------------------------------------------------------------------------------------------
# Packages
# ---------------------------------------------------------------------------------------------

NEED=(munged mungekey munge unmunge slurmctld slurmd sbatch sinfo squeue scancel scontrol)
missing() {
    local m=()
    for c in "${NEED[@]}"; do
        command -v "$c" >/dev/null 2>&1 || PATH=$PATH:/usr/sbin:/sbin command -v "$c" >/dev/null 2>&1 || m+=("$c")
    done
    echo "${m[*]}"
}
export PATH=$PATH:/usr/sbin:/sbin
if [[ $(id -u) -ne 0 ]]; then
    skip "needs root (the single-host cluster runs its daemons with SlurmUser=root)"
fi
if [[ -n $(missing) ]]; then
    command -v apt-get >/dev/null 2>&1 || skip "slurm-wlm/munge missing ($(missing)) and no apt-get"
    log "installing slurm-wlm and munge (missing: $(missing))"
    # Keep the packages' maintainer scripts from starting system daemons (this test starts its
    # own and must leave nothing running): a temporary policy-rc.d, unless one exists already.
    POLICY=/usr/sbin/policy-rc.d
    OWN_POLICY=0
    if [[ ! -e $POLICY ]]; then
        printf '#!/bin/sh\nexit 101\n' >"$POLICY" && chmod 755 "$POLICY" && OWN_POLICY=1
    fi
    install_ok=1
    { DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends slurm-wlm munge >/tmp/wlppm-slurm-apt.log 2>&1; } ||
        { DEBIAN_FRONTEND=noninteractive apt-get update -q >>/tmp/wlppm-slurm-apt.log 2>&1 &&
            DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends slurm-wlm munge >>/tmp/wlppm-slurm-apt.log 2>&1; } ||
        install_ok=0
    ((OWN_POLICY)) && rm -f "$POLICY"
    if ((!install_ok)) || [[ -n $(missing) ]]; then
        tail -5 /tmp/wlppm-slurm-apt.log >&2 || true
        skip "slurm-wlm/munge could not be installed (no network?); still missing: $(missing)"
    fi
    log "installed $(slurmd -V)"
fi
T_INSTALLED=$(elapsed)

# ---------------------------------------------------------------------------------------------
# The binary and the reference run (outside Slurm)
# ---------------------------------------------------------------------------------------------

if [[ -z ${WLPPM:-} ]]; then
    # The same build as tests/run.sh (`cargo test --release --locked`), so this is a no-op after
    # the suite: `cargo build` resolves the dev-dependencies' features differently and would
    # build (and link as target/release/wlppm) a second variant of every crate.
    log "cargo test --release --locked --no-run (a no-op after the test suite)"
    (cd "$ROOT" && cargo test --release --locked --no-run --quiet 2>/dev/null || cargo test --release --locked --no-run)
    WLPPM=$ROOT/target/release/wlppm
fi
T_BUILT=$(elapsed)
[[ -x $WLPPM ]] || die "no wlppm binary at $WLPPM"
STUDY=$ROOT/studies/smoke.toml

TMP=$(mktemp -d /tmp/wlppm-slurm-e2e.XXXXXX)
chmod 700 "$TMP"
mkdir -p "$TMP/munge" "$TMP/state" "$TMP/spool" "$TMP/logs"
PIDS=()   # daemons started here, in start order
NAMES=()
JOB=""

# Every process of this cluster, including job steps and the jobs' own processes, carries
# WLPPM_E2E_TAG=$TMP in its environment (the daemons get it at start, the job through
# --export); the trap uses it to find stragglers precisely, never by process name.
tagged_pids() {
    local p
    for p in /proc/[0-9]*; do
        p=${p#/proc/}
        [[ $p == "$$" || $p == "$BASHPID" ]] && continue
        if { tr '\0' '\n' <"/proc/$p/environ"; } 2>/dev/null | grep -qxF "WLPPM_E2E_TAG=$TMP"; then
            echo "$p"
        fi
    done
}

cleanup() {
    local rc=$?
    set +e
    trap - EXIT INT TERM
    if [[ -n $JOB ]] && [[ -n $(squeue -h -j "$JOB" 2>/dev/null) ]]; then
        log "cancelling job $JOB"
        scancel "$JOB" 2>/dev/null
        for _ in $(seq 1 50); do
            [[ -z $(squeue -h -j "$JOB" 2>/dev/null) ]] && break
            sleep 0.2
        done
    fi
    # Stop the daemons in reverse start order: TERM, up to 10 s, then KILL.
    local i pid
    for ((i = ${#PIDS[@]} - 1; i >= 0; i--)); do
        pid=${PIDS[i]}
        if kill -0 "$pid" 2>/dev/null; then
            kill -TERM "$pid" 2>/dev/null
            for _ in $(seq 1 100); do
                kill -0 "$pid" 2>/dev/null || break
                sleep 0.1
            done
            if kill -0 "$pid" 2>/dev/null; then
                log "${NAMES[i]} (pid $pid) ignored SIGTERM; killing it"
                kill -KILL "$pid" 2>/dev/null
            fi
            wait "$pid" 2>/dev/null
        fi
    done
    local left
    left=$(tagged_pids)
    if [[ -n $left ]]; then
        log "stopping leftover processes of this cluster: $(echo $left)"
        kill -KILL $left 2>/dev/null
        sleep 0.5
    fi
    left=$(tagged_pids)
    for pid in "${PIDS[@]}"; do
        kill -0 "$pid" 2>/dev/null && left="$left $pid"
    done
    if [[ -n ${left// /} ]]; then
        log "ERROR: processes still running after cleanup: $left"
        rc=1
    fi
    if ((rc != 0)); then
        for f in "$TMP"/munged.log "$TMP"/slurmctld.log "$TMP"/slurmd.log "$TMP"/logs/*; do
            [[ -f $f ]] || continue
            echo "----- $f (last 25 lines) -----" >&2
            tail -25 "$f" >&2
        done
    fi
    rm -rf "$TMP"
    if ((rc == 0)); then
        log "PASSED in $(elapsed) s (packages ready at +${T_INSTALLED}s, binary at +${T_BUILT}s," \
            "cluster up at +${T_UP:-?}s, job array done at +${T_JOB:-?}s); no daemon left running"
    else
        log "FAILED (exit $rc) after $(elapsed) s; cluster stopped, $TMP removed"
    fi
    exit "$rc"
}
trap cleanup EXIT
trap 'log "interrupted"; exit 130' INT TERM

# Runs a command tagged as this cluster's, in the background, and waits for it: bash runs a
# trap only between commands, and `wait` (unlike a foreground child) returns at once when a
# trapped signal arrives, so an interrupted script cleans up without waiting for the command;
# the command itself is then found by its tag and stopped.
run() {
    env WLPPM_E2E_TAG="$TMP" "$@" </dev/null &
    wait "$!"
}

log "reference: single-process run of $STUDY"
run "$WLPPM" -q run "$STUDY" --out "$TMP/whole" --no-report --threads 2

# ---------------------------------------------------------------------------------------------
# The cluster
# ---------------------------------------------------------------------------------------------

free_port() {
    local p
    for _ in $(seq 1 50); do
        p=$((20000 + RANDOM % 40000))
        if ! (exec 3<>"/dev/tcp/127.0.0.1/$p") 2>/dev/null && ! (exec 3<>"/dev/tcp/127.0.0.1/$((p + 1))") 2>/dev/null; then
            echo "$p"
            return
        fi
    done
    die "no free port pair found"
}
CTLD_PORT=$(free_port)
SLURMD_PORT=$((CTLD_PORT + 1))

HW=$(slurmd -C | head -1)
HW_CPUS=$(sed -n 's/.*CPUs=\([0-9]*\).*/\1/p' <<<"$HW")
HW_MEM=$(sed -n 's/.*RealMemory=\([0-9]*\).*/\1/p' <<<"$HW")
[[ -n $HW_CPUS && -n $HW_MEM ]] || die "cannot read CPUs/RealMemory from slurmd -C: $HW"
CPUS=$((HW_CPUS < 2 ? HW_CPUS : 2))
MARGIN=$((HW_MEM / 10 > 64 ? HW_MEM / 10 : 64))
REAL_MEMORY=$((HW_MEM - MARGIN))
((REAL_MEMORY > 0)) || die "slurmd -C reports RealMemory=$HW_MEM MB"

SOCKET=$TMP/munge/munge.socket
export SLURM_CONF=$TMP/slurm.conf
sed -e "s|@TMP@|$TMP|g" -e "s|@CTLD_PORT@|$CTLD_PORT|g" -e "s|@SLURMD_PORT@|$SLURMD_PORT|g" \
    -e "s|@MUNGE_SOCKET@|$SOCKET|g" -e "s|@CPUS@|$CPUS|g" -e "s|@REAL_MEMORY@|$REAL_MEMORY|g" \
    "$ROOT/tests/slurm/slurm.conf.in" >"$SLURM_CONF"
if grep -q '@[A-Z_]*@' "$SLURM_CONF"; then die "unfilled placeholder in slurm.conf: $(grep '@[A-Z_]*@' "$SLURM_CONF")"; fi
log "slurm.conf: node localhost CPUs=$CPUS RealMemory=$REAL_MEMORY MB (slurmd -C: $HW_CPUS CPUs, $HW_MEM MB), ports $CTLD_PORT/$SLURMD_PORT"

start() { # name, command…: starts a daemon in the background, records its PID
    local name=$1
    shift
    env WLPPM_E2E_TAG="$TMP" SLURM_CONF="$SLURM_CONF" "$@" </dev/null >>"$TMP/$name.log" 2>&1 &
    PIDS+=("$!")
    NAMES+=("$name")
    log "started $name (pid $!)"
}
wait_for() { # description, seconds, command…
    local what=$1 secs=$2
    shift 2
    local deadline=$((SECONDS + secs))
    until "$@" >/dev/null 2>&1; do
        for i in "${!PIDS[@]}"; do
            kill -0 "${PIDS[i]}" 2>/dev/null || die "${NAMES[i]} exited while waiting for $what"
        done
        ((SECONDS < deadline)) || die "timed out after ${secs}s waiting for $what"
        sleep 0.2
    done
}

dd if=/dev/urandom of="$TMP/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$TMP/munge/munge.key"
chmod 700 "$TMP/munge"
start munged munged --foreground --force --socket="$SOCKET" --key-file="$TMP/munge/munge.key" \
    --pid-file="$TMP/munge/munged.pid" --seed-file="$TMP/munge/munged.seed" --log-file="$TMP/munged.log"
munge_ok() { munge -n -S "$SOCKET" | unmunge -S "$SOCKET"; }
wait_for "munged" 20 munge_ok

start slurmctld slurmctld -D -c -f "$SLURM_CONF"
wait_for "slurmctld" 30 bash -c 'scontrol ping | grep -q UP'
start slurmd slurmd -D -N localhost -f "$SLURM_CONF"
node_idle() { [[ $(sinfo -h -N -n localhost -o %T 2>/dev/null) == idle ]]; }
wait_for "node localhost to be idle" 60 node_idle
T_UP=$(elapsed)
log "cluster up: $(sinfo -h -N -o '%N %T %c CPUs %m MB')"

# ---------------------------------------------------------------------------------------------
# The job array
# ---------------------------------------------------------------------------------------------

OUT=$TMP/sharded
: >"$TMP/sbatch.out" # exists before the background sbatch opens it (the loop below reads it)
log "sbatch --wait --array=0-3 deploy/slurm/wlppm-array.sbatch (wlppm run --shard 4)"
env WLPPM_E2E_TAG="$TMP" sbatch --wait --parsable --array=0-3 --cpus-per-task=1 --time=10 \
    --output="$TMP/logs/task-%a.out" --chdir="$ROOT" \
    --export="ALL,WLPPM=$WLPPM,WLPPM_STUDY=$STUDY,WLPPM_OUT=$OUT,WLPPM_SHARDS=4,WLPPM_E2E_TAG=$TMP" \
    "$ROOT/deploy/slurm/wlppm-array.sbatch" </dev/null >"$TMP/sbatch.out" 2>"$TMP/sbatch.err" &
SBATCH_PID=$!
deadline=$((SECONDS + 180))
while [[ -z $JOB ]]; do
    JOB=$(head -1 "$TMP/sbatch.out" | cut -d';' -f1) || true
    kill -0 "$SBATCH_PID" 2>/dev/null || break
    ((SECONDS < deadline)) || die "sbatch did not report a job id"
    sleep 0.1
done
[[ -n $JOB ]] || JOB=$(head -1 "$TMP/sbatch.out" | cut -d';' -f1) || true
[[ -n $JOB ]] || die "sbatch failed: $(cat "$TMP/sbatch.err")"
log "job array $JOB submitted"
while kill -0 "$SBATCH_PID" 2>/dev/null; do
    ((SECONDS < deadline)) || die "job array $JOB did not finish within 180 s: $(squeue -h -j "$JOB")"
    sleep 0.2
done
set +e
wait "$SBATCH_PID"
SBATCH_RC=$?
set -e
T_JOB=$(elapsed)
((SBATCH_RC == 0)) || die "sbatch --wait exited $SBATCH_RC (a task failed): $(cat "$TMP/sbatch.err")"
log "job array $JOB finished"

# Every task ran under Slurm as its own shard.
for i in 0 1 2 3; do
    f=$TMP/logs/task-$i.out
    [[ -f $f ]] || die "no output of array task $i"
    grep -q "wlppm shard $i/4 of " "$f" || die "task $i did not run shard $i/4: $(cat "$f")"
    m=$OUT/manifest-shard-000$i-of-0004.json
    [[ -f $m ]] || die "shard $i left no manifest"
    grep -q '"complete": true' "$m" || die "shard $i is not complete"
done
[[ ! -e $OUT/summary.json ]] || die "a shard aggregated on its own"

log "wlppm merge"
run "$WLPPM" -q merge "$OUT" --no-report

# ---------------------------------------------------------------------------------------------
# Byte-for-byte comparison with the single-process run
# ---------------------------------------------------------------------------------------------

list() { (cd "$1" && find . -type f \( -name '*.parquet' -o -name summary.json \) | LC_ALL=C sort); }
diff <(list "$TMP/whole") <(list "$OUT") >/dev/null || die "different files: $(diff <(list "$TMP/whole") <(list "$OUT"))"
n=0
while read -r f; do
    cmp -s "$TMP/whole/$f" "$OUT/$f" || die "$f differs between the sharded+merged and the single-process run"
    n=$((n + 1))
done < <(list "$TMP/whole")
((n > 20)) || die "only $n result files compared"
log "all $n result files (every Parquet part and table, summary.json) are byte-identical"
