#!/usr/bin/env bash
# A real Slurm run of a sweep (issue 8): starts a single-node Slurm cluster on
# this machine (Debian's slurm-wlm and munge; REFERENCE.md), submits a study's
# shards as a job array with `hairlab sweep --emit-slurm`, merges them, runs
# the same study locally, and compares the two results point by point.
# Usage: tests/slurm/sweep_on_slurm.sh BUILD_DIR STUDY_FILE
# Needs root (munged and slurmd run as root here). Exits non-zero on any difference.
set -euo pipefail
build="$(cd "$1" && pwd)"
study="$(cd "$(dirname "$2")" && pwd)/$(basename "$2")"
hairlab="$build/hairlab"
work="$(mktemp -d /tmp/hairlab-slurm.XXXXXX)"
host="$(hostname -s)"
cores="$(nproc)"
mkdir -p "$work"/{state,spool,log}

cleanup() {
  for pidfile in "$work"/slurmctld.pid "$work"/slurmd.pid; do
    [ -f "$pidfile" ] && kill "$(cat "$pidfile")" 2>/dev/null || true
  done
  [ -n "${munge_pid:-}" ] && kill "$munge_pid" 2>/dev/null || true
  sleep 1
  rm -rf "$work"
}
trap cleanup EXIT

# munge: a key exists after install; run our own daemon on its own socket.
mkdir -p "$work/munge"
/usr/sbin/munged --force --socket="$work/munge/socket" --pid-file="$work/munge/pid" \
  --log-file="$work/munge/log" --seed-file="$work/munge/seed"
munge_pid="$(cat "$work/munge/pid")"

cat > "$work/slurm.conf" <<CONF
ClusterName=hairlab
SlurmctldHost=$host
AuthType=auth/munge
AuthInfo=socket=$work/munge/socket
CredType=cred/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
ReturnToService=2
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/log/slurmctld.log
SlurmdLogFile=$work/log/slurmd.log
SlurmctldPort=6917
SlurmdPort=6918
MpiDefault=none
NodeName=$host CPUs=$cores State=UNKNOWN
PartitionName=main Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$work/slurm.conf"
/usr/sbin/slurmctld -f "$SLURM_CONF"
/usr/sbin/slurmd -f "$SLURM_CONF"

for _ in $(seq 1 60); do
  if sinfo -h -o '%T' 2>/dev/null | grep -qE '^(idle|mixed)'; then break; fi
  sleep 1
done
sinfo

# The same study twice: as a Slurm job array of 2 shards, and locally.
"$hairlab" sweep --study "$study" --out "$work/slurm_sweep" --emit-slurm 2 --jobs 1
sbatch --wait "$work/slurm_sweep/slurm/sweep.sbatch"
"$hairlab" sweep merge --out "$work/slurm_sweep"
"$hairlab" sweep --study "$study" --out "$work/local_sweep" --jobs 2 --quiet

python3 - "$work/slurm_sweep/rows.jsonl" "$work/local_sweep/rows.jsonl" <<'PY'
import json, math, sys
def load(p):
    rows = {}
    for line in open(p):
        r = json.loads(line)
        rows[r["config_hash"]] = r
    return rows
a, b = load(sys.argv[1]), load(sys.argv[2])
assert set(a) == set(b), f"different points: {sorted(set(a) ^ set(b))}"
bad = 0
for h in a:
    ra, rb = a[h], b[h]
    assert ra["status"] == "ok" and rb["status"] == "ok", (ra.get("error"), rb.get("error"))
    for k, v in ra.items():
        if k.startswith(("strands.", "null_model.", "sensors.", "alignment.")):
            w = rb.get(k)
            same = (v is None and w is None) or (v is not None and w is not None and math.isclose(v, w, rel_tol=1e-9, abs_tol=1e-12))
            if not same:
                bad += 1
                print(f"{h} {k}: slurm {v} local {w}")
print(f"slurm vs local: {len(a)} points, {bad} differing metrics")
sys.exit(1 if bad else 0)
PY
