#!/usr/bin/env bash
# A real Slurm run of a sweep (eval/sweep.h): starts a private single-node Slurm
# cluster on this machine (Debian's slurm-wlm and munge, each daemon with its
# own key, socket, ports and state under a temporary folder; nothing system-wide
# is touched), submits a study's shards as a job array with the script that
# `hairlab sweep --emit-slurm` writes, merges them, runs the same study locally,
# and compares the two results point by point (same config_hash set, every
# metric equal to 1e-9). Both run each point with one thread (--threads-per-point 1):
# results are compared across the submission path, not across thread counts
# (those are tests/determinism_test.cc's; an early run of this script found
# GrabCut's per-thread OpenCV random state changing a mask with the thread count).
#
# Usage: tests/slurm/sweep_on_slurm.sh BUILD_DIR [STUDY_FILE]
#   STUDY_FILE defaults to tests/slurm/tiny_study.json (4 points on a tiny scene,
#   about a minute on 2 idle cores).
# Exit: 0 pass, 1 a difference or a failure; 0 with "SKIPPED: ..." when Slurm
# cannot be started here (not root, slurm-wlm or munge missing, daemons that do
# not come up), so a CI without Slurm passes with the message.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
[ $# -ge 1 ] || { echo "usage: $0 BUILD_DIR [STUDY_FILE]" >&2; exit 2; }
build="$(cd "$1" && pwd)"
study_arg="${2:-$here/tiny_study.json}"
study="$(cd "$(dirname "$study_arg")" && pwd)/$(basename "$study_arg")"
hairlab="$build/hairlab"
[ -x "$hairlab" ] || { echo "sweep_on_slurm: $hairlab not found (build the hairlab target)" >&2; exit 1; }

skip() {
  echo "sweep_on_slurm: SKIPPED: $*"
  exit 0
}
[ "$(id -u)" -eq 0 ] || skip "needs root (slurmd and munged run as root here)"
for tool in /usr/sbin/munged /usr/sbin/slurmctld /usr/sbin/slurmd sbatch sinfo squeue python3; do
  command -v "$tool" >/dev/null 2>&1 ||
    skip "$tool not found (Debian: apt-get install slurm-wlm munge)"
done

work="$(mktemp -d /tmp/hairlab-slurm.XXXXXX)"
host="$(hostname -s)"
cores="$(nproc)"
# Ports of our own, away from a system Slurm's 6817/6818.
ctld_port="${HAIRLAB_SLURM_PORT:-6917}"
mkdir -p "$work"/{state,spool,log,munge}
chmod 700 "$work" "$work/munge"

cleanup() {
  local code=$?
  for pidfile in "$work/slurmd.pid" "$work/slurmctld.pid" "$work/munge/pid"; do
    if [ -f "$pidfile" ]; then kill "$(cat "$pidfile")" 2>/dev/null || true; fi
  done
  sleep 1
  if [ "$code" -ne 0 ] && [ -d "$work/log" ]; then
    echo "sweep_on_slurm: logs:" >&2
    tail -n 20 "$work"/log/*.log "$work"/munge/log "$work"/slurm_sweep/slurm/*.log 2>/dev/null >&2 || true
  fi
  rm -rf "$work"
}
trap cleanup EXIT

# munge: a fresh key and our own socket, so a system munged (if any) is left alone.
dd if=/dev/urandom of="$work/munge/key" bs=1024 count=1 status=none
chmod 400 "$work/munge/key"
/usr/sbin/munged --force --key-file="$work/munge/key" --socket="$work/munge/socket" \
  --pid-file="$work/munge/pid" --log-file="$work/munge/log" --seed-file="$work/munge/seed" ||
  skip "munged did not start: $(tail -n 3 "$work/munge/log" 2>/dev/null)"

cat > "$work/slurm.conf" <<CONF
ClusterName=hairlab
SlurmctldHost=$host
AuthType=auth/munge
AuthInfo=socket=$work/munge/socket
CredType=cred/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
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
SlurmctldPort=$ctld_port
SlurmdPort=$((ctld_port + 1))
MpiDefault=none
MailProg=/bin/true
NodeName=$host CPUs=$cores State=UNKNOWN
PartitionName=main Nodes=$host Default=YES MaxTime=INFINITE State=UP OverSubscribe=NO
CONF
export SLURM_CONF="$work/slurm.conf"
/usr/sbin/slurmctld -f "$SLURM_CONF" || skip "slurmctld did not start"
/usr/sbin/slurmd -f "$SLURM_CONF" || skip "slurmd did not start"

up=""
for _ in $(seq 1 60); do
  if sinfo -h -o '%T' 2>/dev/null | grep -qE '^(idle|mixed)'; then up=1; break; fi
  sleep 1
done
if [ -z "$up" ]; then
  tail -n 5 "$work"/log/*.log 2>/dev/null || true
  skip "the Slurm node did not become idle within 60 s"
fi
sinfo

# The same study twice: as a Slurm job array of 2 shards, and locally.
start=$(date +%s)
"$hairlab" sweep --study "$study" --out "$work/slurm_sweep" --emit-slurm 2 --jobs 1 \
  --threads-per-point 1 --sbatch-options "--cpus-per-task=1"
timeout 900 sbatch --wait --quiet "$work/slurm_sweep/slurm/sweep.sbatch"
"$hairlab" sweep merge --out "$work/slurm_sweep" --no-plots
echo "sweep_on_slurm: slurm run $(( $(date +%s) - start )) s"
start=$(date +%s)
"$hairlab" sweep --study "$study" --out "$work/local_sweep" --jobs 2 --threads-per-point 1 --quiet --no-summary
echo "sweep_on_slurm: local run $(( $(date +%s) - start )) s"

python3 - "$work/slurm_sweep/rows.jsonl" "$work/local_sweep/rows.jsonl" <<'PY'
import json, math, sys
def load(p):
    rows = {}
    for line in open(p):
        if line.strip():
            r = json.loads(line)
            rows[r["config_hash"]] = r
    return rows
a, b = load(sys.argv[1]), load(sys.argv[2])
assert a and set(a) == set(b), f"different points: {sorted(set(a) ^ set(b))}"
bad = compared = 0
for h in sorted(a):
    ra, rb = a[h], b[h]
    assert ra["status"] == "ok" and rb["status"] == "ok", (ra.get("error"), rb.get("error"))
    keys = [k for k in ra if k.startswith(("strands.", "null_model.", "sensors.", "alignment."))]
    assert set(keys) == {k for k in rb if k.startswith(("strands.", "null_model.", "sensors.", "alignment."))}, h
    for k in keys:
        v, w = ra[k], rb[k]
        compared += 1
        if isinstance(v, (int, float)) and isinstance(w, (int, float)):
            same = math.isclose(v, w, rel_tol=1e-9, abs_tol=1e-12)
        else:
            same = v == w
        if not same:
            bad += 1
            print(f"{h} {k}: slurm {v} local {w}")
print(f"sweep_on_slurm: slurm vs local: {len(a)} points, {compared} metrics compared, {bad} differ")
sys.exit(1 if bad else 0)
PY
echo "sweep_on_slurm: PASSED"
