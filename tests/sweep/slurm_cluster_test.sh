#!/usr/bin/env bash
# The Slurm backend against a real single-node cluster: starts munged, slurmctld and
# slurmd on this machine with a generated slurm.conf (their own ports, state and socket
# under a temporary folder), submits a 20-run sweep as one job array, waits, collects, and
# checks every run finished; stops everything it started. Exit 77 (skipped, with the
# reason) where it cannot run: not root, or Slurm and munge not installed.
# Usage: slurm_cluster_test.sh ENCLOSE_BINARY SOURCE_DIR
set -euo pipefail
enclose=$1
src=$2
if [ "$(id -u)" != 0 ]; then echo "SKIP: needs root to start munged, slurmctld and slurmd"; exit 77; fi
for b in munged slurmctld slurmd sbatch squeue sinfo; do
  command -v "$b" >/dev/null || { echo "SKIP: $b not installed (apt-get install slurm-wlm munge)"; exit 77; }
done

work=$(mktemp -d /tmp/enclose_slurm.XXXXXX)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
  rm -rf "$work"
}
trap cleanup EXIT
host=$(hostname -s)
port=$((20000 + RANDOM % 20000))

mkdir -p "$work/munge" "$work/state" "$work/spool"
dd if=/dev/urandom of="$work/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$work/munge/munge.key"
munged --force --foreground --key-file="$work/munge/munge.key" --socket="$work/munge/munge.socket" \
  --pid-file="$work/munge/munged.pid" --log-file="$work/munge/munged.log" --seed-file="$work/munge/seed" \
  >"$work/munged.out" 2>&1 &
pids+=($!)

cat > "$work/slurm.conf" <<CONF
ClusterName=enclose-test
SlurmctldHost=$host
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$work/munge/munge.socket
CredType=cred/munge
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
MpiDefault=none
ReturnToService=2
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MailProg=/bin/true
NodeName=$host NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=test Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF=$work/slurm.conf
for i in $(seq 50); do [ -S "$work/munge/munge.socket" ] && break; sleep 0.1; done
slurmctld -D -c -f "$SLURM_CONF" >"$work/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" >"$work/slurmd.out" 2>&1 &
pids+=($!)
up=0
for i in $(seq 150); do
  if sinfo -h -o %t 2>/dev/null | grep -qE '^(idle|mix|alloc)'; then up=1; break; fi
  sleep 0.2
done
if [ "$up" != 1 ]; then
  echo "FAIL: the test cluster did not come up"; tail -5 "$work/slurmctld.log" "$work/slurmd.log" 2>/dev/null; exit 1
fi

cat > "$work/study.yaml" <<YAML
name: slurm_test
base: $src/datasets/scenarios/paper_matlab.yaml
set: {duration: 60}
seeds: 20
YAML
start=$(date +%s%N)
"$enclose" sweep "$work/study.yaml" --out "$work/out" --backend slurm --slurm-option=--partition=test \
  --max-parallel "$(nproc)" --wait --wait-timeout 240 --no-plots
end=$(date +%s%N)
rows=$(grep -c ',ok,' "$work/out/sweep.csv" || true)
finished=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['finished'])" "$work/out/sweep_summary.json")
echo "slurm: 20-run job array submitted, finished and collected in $(( (end - start) / 1000000 )) ms; $rows rows ok"
[ "$rows" = 20 ] && [ "$finished" = 20 ] || { echo "FAIL: $rows of 20 runs ok"; exit 1; }
grep -q '^#SBATCH --array=0-19%' "$work/out/slurm/array.sbatch"
grep -q '^#SBATCH --partition=test' "$work/out/slurm/array.sbatch"
# collect again, as a user would after the fact: the same 20 runs, exit 0.
"$enclose" sweep collect "$work/out" --no-plots -q

# The error budget's steps as a job array: seven cases of a vision scenario.
"$enclose" budget "$src/datasets/scenarios/paper_gazebo_vision.yaml" --duration 3 --out "$work/budget" \
  --backend slurm --slurm-option=--partition=test --wait-timeout 240 --no-plots -q
steps=$(python3 -c "import json,sys; print(sum(s['state'] == 'ok' for s in json.load(open(sys.argv[1]))['steps']))" \
  "$work/budget/budget.json")
echo "slurm: enclose budget ran $steps of 7 steps as a job array"
[ "$steps" = 7 ] || { echo "FAIL: $steps of 7 budget steps ok on slurm"; exit 1; }
grep -q '^#SBATCH --array=0-6' "$work/budget/slurm/array.sbatch"

# A controller that does not answer at first: squeue fails its first 6 calls as it does
# while slurmctld is busy or restarting ("Socket timed out", exit 1), which says nothing
# about the job. The sweep still waits for every run and collects it (it used to read the
# failure as "the array is gone" and report the runs missing).
mkdir -p "$work/flaky"
real_squeue=$(command -v squeue)
cat > "$work/flaky/squeue" <<SH
#!/bin/bash
n=\$(cat "$work/flaky/calls" 2>/dev/null || echo 0)
echo \$((n + 1)) > "$work/flaky/calls"
if [ "\$n" -lt 6 ]; then
  echo "squeue: error: slurm_load_jobs error: Socket timed out on send/recv operation" >&2
  exit 1
fi
exec "$real_squeue" "\$@"
SH
chmod +x "$work/flaky/squeue"
cat > "$work/flaky.yaml" <<YAML
name: slurm_flaky
base: $src/datasets/scenarios/paper_matlab.yaml
set: {duration: 20}
seeds: 4
YAML
PATH="$work/flaky:$PATH" "$enclose" sweep "$work/flaky.yaml" --out "$work/flaky_out" --backend slurm \
  --slurm-option=--partition=test --wait --wait-timeout 240 --no-plots -q
rows=$(grep -c ',ok,' "$work/flaky_out/sweep.csv" || true)
calls=$(cat "$work/flaky/calls")
echo "slurm: with squeue failing its first 6 calls ($calls calls in all), $rows of 4 runs ok"
[ "$rows" = 4 ] || { echo "FAIL: $rows of 4 runs ok with a flaky squeue"; exit 1; }
[ "$calls" -ge 2 ] || { echo "FAIL: squeue was called $calls times: its failure was not retried"; exit 1; }
echo "1 passed, 0 failed"
