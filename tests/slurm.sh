#!/usr/bin/env bash
# A sweep through a real SLURM cluster (docs/cluster.md), called by .ci/run.
#
# Brings up a single-node cluster on this machine (munged, slurmctld and
# slurmd from Debian's packages, installed with apt-get when missing; a
# minimal slurm.conf and a fresh munge key in a temporary directory; the
# daemons run as root and are stopped, by their PID, on exit), then:
#   1. runs a 3-run sweep locally and the same sweep with `--slurm`, and
#      checks that every output is byte-identical (the exclusions of
#      tests/golden.rs: wall clock, host, command and thread fields of the
#      JSON files, timing.json, checkpoints);
#   2. submits it again into a new directory, stops one array task in
#      mid-run with `scancel --batch --signal=TERM` (the signal a time limit
#      sends), resubmits, and checks the outputs are still identical;
#   3. submits a sweep whose settle job fails, and checks that the run
#      array and the aggregate job are cancelled (not left pending) and
#      that the settle log says why.
# Needs root (apt-get, daemons). BEDLOAD_SKIP_SLURM=1 skips it;
# BEDLOAD_KEEP_SLURM=1 keeps the temporary directory.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD

if [ "${BEDLOAD_SKIP_SLURM:-}" = 1 ]; then
    echo "tests/slurm.sh: skipped (BEDLOAD_SKIP_SLURM=1)"
    exit 0
fi
say() { echo "tests/slurm.sh: $*"; }
fail() {
    echo "tests/slurm.sh: FAILED: $*" >&2
    exit 1
}

# ---------------------------------------------------------------- install
missing=0
for c in munged slurmctld slurmd sbatch python3; do
    command -v "$c" >/dev/null || missing=1
done
if [ "$missing" = 1 ]; then
    [ "$(id -u)" = 0 ] || fail "needs root to install slurm (or BEDLOAD_SKIP_SLURM=1)"
    say "installing slurmctld slurmd slurm-client munge python3 with apt-get"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends \
        slurmctld slurmd slurm-client munge python3 >/dev/null
fi
[ "$(id -u)" = 0 ] || fail "needs root to run the SLURM daemons (or BEDLOAD_SKIP_SLURM=1)"

# the binary `cargo test` uses (a no-op right after `cargo test`)
cargo test --no-run --quiet
BIN=$ROOT/target/debug/bedload
[ -x "$BIN" ] || fail "no $BIN"

# ---------------------------------------------------------------- cluster
T=$(mktemp -d /tmp/bedload-slurm.XXXXXX)
cleanup() {
    local f pid
    for f in slurmd.pid slurmctld.pid munge/munged.pid; do
        if [ -s "$T/$f" ]; then
            pid=$(cat "$T/$f")
            kill "$pid" 2>/dev/null || true
            for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
            kill -9 "$pid" 2>/dev/null || true
        fi
    done
    if [ "${BEDLOAD_KEEP_SLURM:-}" = 1 ]; then
        say "kept $T"
    else
        rm -rf "$T"
    fi
}
trap cleanup EXIT

mkdir -p "$T/munge" "$T/spool" "$T/state" "$T/log"
chmod 0700 "$T/munge"
head -c 1024 /dev/urandom >"$T/munge/munge.key"
chmod 0400 "$T/munge/munge.key"
munged --force --socket="$T/munge/munge.sock" --key-file="$T/munge/munge.key" \
    --pid-file="$T/munge/munged.pid" --log-file="$T/munge/munged.log" \
    --seed-file="$T/munge/munged.seed"

# two free TCP ports for slurmctld and slurmd
read -r PCTL PD < <(python3 -c '
import socket
s = [socket.socket() for _ in range(2)]
for x in s: x.bind(("127.0.0.1", 0))
print(*[x.getsockname()[1] for x in s])')
NODE=$(slurmd -C | head -1) # NodeName=<this host> CPUs=... RealMemory=...
HOST=$(echo "$NODE" | sed -n 's/^NodeName=\([^ ]*\).*/\1/p')
[ -n "$HOST" ] || fail "slurmd -C printed no node name: $NODE"
CPUS=$(nproc)
cat >"$T/slurm.conf" <<EOF
ClusterName=bedloadtest
SlurmctldHost=$HOST(127.0.0.1)
SlurmctldPort=$PCTL
SlurmdPort=$PD
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$T/munge/munge.sock
StateSaveLocation=$T/state
SlurmdSpoolDir=$T/spool
SlurmctldPidFile=$T/slurmctld.pid
SlurmdPidFile=$T/slurmd.pid
SlurmctldLogFile=$T/log/slurmctld.log
SlurmdLogFile=$T/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
ReturnToService=2
MinJobAge=3600
KillWait=10
$NODE NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$T/slurm.conf
slurmctld -f "$SLURM_CONF"
slurmd -f "$SLURM_CONF"
for _ in $(seq 60); do
    [ "$(sinfo -h -o %T 2>/dev/null)" = idle ] && break
    sleep 1
done
[ "$(sinfo -h -o %T)" = idle ] || fail "the node did not come up: $(sinfo 2>&1); see $T/log"
say "cluster up: node $HOST, $CPUS CPUs (slurm $(sinfo --version))"

# ---------------------------------------------------------------- the sweep
# the golden scene (tests/golden.rs): 300 grains, settles in ~1 s; a 0.4 s
# window so that a task can be stopped in mid-run
W=$T/work
mkdir -p "$W"
cat >"$W/scene.toml" <<'EOF'
version = 1
name = "scene"
seed = 11
[domain]
lx = 0.06
ly = 0.04
[particles]
n = 300
[flow]
tau_star = 0.2
[time]
spinup = 0.02
duration = 0.4
output_interval = 0.01
[settle]
min_time = 0.1
max_time = 2.0
ke_threshold = 1e-8
[output]
precision = "f64"
checkpoint_interval = 0.02
EOF
cat >"$W/three.toml" <<'EOF'
version = 1
name = "three"
base = "scene.toml"
[[run]]
label = "hi"
set = { "flow.tau_star" = 0.2 }
[[run]]
label = "mid"
set = { "flow.tau_star" = 0.17 }
[[run]]
label = "lo"
set = { "flow.tau_star" = 0.15 }
[slurm]
cpus_per_task = 1
time = "10:00"
signal_lead = 60
EOF
cd "$W"
ARGS=(three.toml --entrain-dt 0.02 --set 'time.integrator="verlet"')

job_of() { # KEY DIR: a job id of DIR/slurm/submission.json
    python3 -c 'import json,sys; print(json.load(open(sys.argv[2]+"/slurm/submission.json"))[sys.argv[1]] or "")' "$1" "$2"
}
wait_jobs() { # JOB...: until SLURM runs none of them any more (3 min at most)
    local ids
    ids=$(IFS=,; echo "$*")
    for _ in $(seq 900); do
        [ -z "$(squeue -h -j "$ids" -t PD,R,CG,CF,S 2>/dev/null)" ] && return 0
        sleep 0.2
    done
    squeue
    fail "jobs $ids still queued after 3 minutes"
}
state_of() { scontrol show job "$1" | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p' | sort -u | tr '\n' ' '; }

# the comparison of tests/golden.rs: every file, sweep paths replaced by
# <SWEEP>; JSON without the wall clock / host / command / threads fields
# nor the manifest's record of resumptions (how the run was executed: the
# SLURM run of the bed's owner resumes from its settle job's checkpoint);
# not timing.json nor checkpoints (nor slurm/, the job scripts and logs)
compare() { # A B [SKIP...]
    python3 - "$@" <<'EOF'
import json, os, sys
a, b, skip = sys.argv[1], sys.argv[2], set(sys.argv[3:])
VOLATILE = {"started", "ended", "git_revision", "wall_seconds", "command",
            "threads", "version", "revision", "program", "resumed"}
def strip(v):
    if isinstance(v, dict):
        return {k: strip(x) for k, x in v.items() if k not in VOLATILE}
    if isinstance(v, list):
        return [strip(x) for x in v]
    return v
def files(root):
    out = set()
    for d, subdirs, fs in os.walk(root):
        rel = os.path.relpath(d, root)
        if rel.split(os.sep)[0] == "slurm":
            continue
        for f in fs:
            if f == "timing.json" or f.endswith(".bin") or f.endswith(".tmp"):
                continue
            out.add(os.path.normpath(os.path.join(rel, f)))
    return out - skip
def content(root, rel):
    data = open(os.path.join(root, rel), "rb").read()
    if rel.endswith(".json"):
        data = json.dumps(strip(json.loads(data)), indent=1).encode()
    if not rel.endswith((".npy", ".png")):
        data = data.replace(os.path.abspath(root).encode(), b"<SWEEP>")
    return data
fa, fb = files(a), files(b)
bad = [f"only in {a}: {f}" for f in sorted(fa - fb)]
bad += [f"only in {b}: {f}" for f in sorted(fb - fa)]
same = sorted(fa & fb)
bad += [f"differs: {f}" for f in same if content(a, f) != content(b, f)]
if bad or not same:
    print("\n".join(bad) or "no files", file=sys.stderr)
    sys.exit(1)
print(f"{len(same)} files identical")
EOF
}

say "1. the sweep locally"
"$BIN" sweep "${ARGS[@]}" --out "$W/local" --threads 1 >"$W/local.log" 2>&1 ||
    { cat "$W/local.log"; fail "local sweep"; }

say "1. the same sweep through SLURM"
"$BIN" sweep "${ARGS[@]}" --out "$W/s1" --slurm | tee "$W/s1.log"
for k in settle_job run_job aggregate_job; do
    [ -n "$(job_of $k "$W/s1")" ] || fail "no $k in the submission"
done
S=$(job_of settle_job "$W/s1") R=$(job_of run_job "$W/s1") A=$(job_of aggregate_job "$W/s1")
wait_jobs "$S" "$R" "$A"
for j in "$S" "$R" "$A"; do
    st=$(state_of "$j")
    [ "$st" = "COMPLETED " ] || { tail -n 30 "$W"/s1/slurm/logs/*; fail "job $j ended $st"; }
done
grep -q "3 of 3 runs analysed" "$W"/s1/slurm/logs/aggregate-"$A".out ||
    fail "the aggregate log does not say the runs were analysed"
compare "$W/local" "$W/s1" || fail "the SLURM sweep's outputs differ from the local sweep's"
# the bed's owner settled in the settle job and continued in its array task:
# its manifest records that one resumption, at the first step of the flow
python3 -c 'import json,sys; r=json.load(open(sys.argv[1])).get("resumed",[]); sys.exit(len(r)!=1 or r[0]["step"]==0)' "$W/s1/hi/manifest.json" ||
    fail "run hi's manifest does not record its one resumption after the settle job"

say "2. a task stopped in mid-run by SIGTERM, then a resubmission"
"$BIN" sweep "${ARGS[@]}" --out "$W/s2" --slurm >"$W/s2.log" 2>&1
S=$(job_of settle_job "$W/s2") R=$(job_of run_job "$W/s2") A=$(job_of aggregate_job "$W/s2")
rows() { [ -f "$1" ] && echo $(($(wc -l <"$1") - 1)) || echo 0; }
for _ in $(seq 2400); do
    [ "$(rows "$W/s2/mid/series.csv")" -ge 3 ] && break
    sleep 0.05
done
[ "$(rows "$W/s2/mid/series.csv")" -ge 3 ] || fail "run mid never got going"
grep -q '"status": "running"' "$W/s2/mid/manifest.json" || fail "run mid ended before it could be stopped"
scancel --batch --signal=TERM "${R}_1"
wait_jobs "$S" "$R" "$A"
grep -q '"status": "interrupted"' "$W/s2/mid/manifest.json" ||
    fail "run mid is not interrupted: $(grep status "$W/s2/mid/manifest.json")"
[ -f "$W/s2/mid/checkpoint.bin" ] || fail "run mid has no checkpoint"
grep -q "checkpoint written" "$W"/s2/slurm/logs/run-"${R}"_1.out || fail "the task's log does not say it checkpointed"
[ "$(state_of "$A")" = "FAILED " ] || fail "the aggregate job should fail with an unfinished run: $(state_of "$A")"
grep -q "mid: not run to its end: interrupted" "$W"/s2/slurm/logs/aggregate-"$A".out ||
    fail "the aggregate log does not name the unfinished run"
"$BIN" sweep "${ARGS[@]}" --out "$W/s2" --slurm 2>&1 | tee "$W/s2b.log"
grep -q "continues from its checkpoint" "$W/s2b.log" || fail "the resubmission does not resume run mid"
[ -z "$(job_of settle_job "$W/s2")" ] || fail "the resubmission settles again"
grep -q "^#SBATCH --array=1$" "$W/s2/slurm/run.sh" || fail "the resubmission does not run only run mid"
R2=$(job_of run_job "$W/s2") A2=$(job_of aggregate_job "$W/s2")
wait_jobs "$R2" "$A2"
[ "$(state_of "$A2")" = "COMPLETED " ] || fail "the second aggregate job ended $(state_of "$A2")"
python3 -c 'import json,sys; r={x["label"]:x["outcome"] for x in json.load(open(sys.argv[1]))["runs"]}; sys.exit(r!={"hi":"kept","mid":"resumed","lo":"kept"})' "$W/s2/sweep.json" ||
    fail "sweep.json of the resubmission: $(cat "$W/s2/sweep.json")"
# sweep.json records what the latest submission did (kept, resumed)
compare "$W/local" "$W/s2" sweep.json || fail "the resumed sweep's outputs differ from the local sweep's"

say "3. a settle job that fails"
# the bed cannot come to rest within settle.max_time: a failure found only
# when the settle job runs, after planning
"$BIN" sweep "${ARGS[@]}" --out "$W/s3" --slurm \
    --set settle.max_time=0.05 --set settle.min_time=0.01 --set settle.ke_threshold=1e-30 >"$W/s3.log" 2>&1
S=$(job_of settle_job "$W/s3") R=$(job_of run_job "$W/s3") A=$(job_of aggregate_job "$W/s3")
wait_jobs "$S" "$R" "$A"
[ "$(state_of "$S")" = "FAILED " ] || fail "settle job: $(state_of "$S")"
for j in "$R" "$A"; do
    [ "$(state_of "$j")" = "CANCELLED " ] || fail "job $j should be cancelled: $(state_of "$j")"
    scontrol show job "$j" | grep -q "Reason=DependencyNeverSatisfied" || fail "job $j: $(scontrol show job "$j" | grep Reason)"
done
grep -q "settle stage FAILED: SLURM cancels the run tasks and the aggregate job" \
    "$W"/s3/slurm/logs/settle-"$S".out || { cat "$W"/s3/slurm/logs/settle-"$S".out; fail "no clear message in the settle log"; }
[ -z "$(squeue -h)" ] || fail "jobs left in the queue: $(squeue)"

say "all passed"
