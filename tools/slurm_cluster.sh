#!/bin/bash
# Stand up a one-node Slurm cluster on this machine and run twoview's Slurm paths on it for real.
#
#   sudo tools/slurm_cluster.sh [WORKDIR]          (as root; Debian 12: slurm-wlm 22.05 and munge)
#
# The cluster is Slurm as Debian ships it, with the settings a VM without systemd or cgroups needs: munged,
# slurmctld and slurmd started by hand, one node with this machine's CPUs, select/cons_tres with CR_Core,
# proctrack/linuxproc, task/none, and MpiDefault=none (Slurm's default: srun without --mpi starts no PMI).
# Then, each printed under a "== " heading:
#   1. twoview deck chain --np 2 --slurm, submitted from another folder: one LAMMPS run on 2 ranks;
#   2. the same job with SLURM_MPI_TYPE=none (a bare srun): two 1-rank copies, which collect reports as error;
#   3. the same job with SLURM_MPI_TYPE=pmix: MPI cannot start, the job fails with LAMMPS's own message;
#   4. sbatch --chdir=DIR DIR/job.slurm;
#   5. scontrol requeue of a running bare deck job: the requeued job starts clean and ends ok, both attempts'
#      output in one file (--open-mode=append);
#   6. a timestep study as a job array: one point failed on purpose, the rerun command study collect prints,
#      run as printed, then study collect in the study's folder;
#   7. the time of a 2-rank chain under srun --mpi=pmi2 and mpiexec -np 2 in one allocation, with CPU binding
#      and with a session per rank (setsid, as job.slurm runs them), and the sessions the ranks run in.
# Daemons stay up afterwards; `tools/slurm_cluster.sh --stop` ends them.
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
TWOVIEW=${TWOVIEW:-$here/.venv/bin/twoview}
BIN=$(dirname "$TWOVIEW")

stop_daemons() {
    for name in slurmd slurmctld munged; do
        pid=$(pgrep -x "$name" | head -n 1 || true)
        if [ -n "$pid" ]; then kill "$pid" && echo "stopped $name ($pid)"; fi
    done
}
if [ "${1:-}" = --stop ]; then stop_daemons; exit 0; fi
[ "$(id -u)" = 0 ] || { echo "run as root (it installs packages and starts daemons)" >&2; exit 2; }
W=${1:-/tmp/twoview-slurm}
[ -x "$TWOVIEW" ] || { echo "no twoview at $TWOVIEW (set TWOVIEW=...)" >&2; exit 2; }

echo "== install"
# libpmix-dev: the libpmix.so that srun --mpi=pmix loads (without it srun refuses pmix itself, before MPI is reached)
if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null \
        || [ ! -e /usr/lib/x86_64-linux-gnu/pmix2/lib/libpmix.so ]; then
    apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q slurm-wlm munge libpmix-dev
fi
slurmd -V

echo "== start munged, slurmctld, slurmd"
host=$(hostname -s)
node=$(slurmd -C | head -n 1 | sed 's/ UpTime=.*//')  # NodeName=HOST CPUs=... RealMemory=...
mkdir -p /etc/slurm /var/spool/slurmctld /var/spool/slurmd /var/log/slurm /run/munge
chown slurm: /var/spool/slurmctld /var/log/slurm
cat >/etc/slurm/slurm.conf <<EOF
ClusterName=twoview
SlurmctldHost=$host
SlurmUser=slurm
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldPidFile=/run/slurmctld.pid
SlurmdPidFile=/run/slurmd.pid
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
AuthType=auth/munge
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
JobRequeue=1
ReturnToService=2
MinJobAge=3600
$node State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
if [ ! -s /etc/munge/munge.key ]; then
    dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
fi
chown munge: /etc/munge/munge.key /run/munge && chmod 400 /etc/munge/munge.key
stop_daemons >/dev/null
sleep 1
runuser -u munge -- /usr/sbin/munged
slurmctld -i
slurmd
for _ in $(seq 60); do
    if sinfo -h -o %T 2>/dev/null | grep -q idle; then break; fi
    sleep 1
done
sinfo
grep -E '^(MpiDefault|TaskPlugin|SelectType)' /etc/slurm/slurm.conf

rm -rf "$W" && mkdir -p "$W/elsewhere"
cd "$W/elsewhere"

# wait for a job (or an array's tasks) to end; print its state and exit code
finish() {
    local id=$1
    for _ in $(seq 600); do
        if ! squeue -h -j "$id" 2>/dev/null | grep -q .; then break; fi
        sleep 1
    done
    scontrol show job "$id" | grep -oE '(JobId|JobName|JobState|ExitCode)=[^ ]+' | paste -sd' ' -
}
submit() { sbatch --parsable "$@"; }
ranks_of() {  # what log.lammps says ran
    echo "log.lammps: $(grep -c '^LAMMPS (' "$1/log.lammps" 2>/dev/null || echo 0) banner(s);" \
         "$(grep -oE '[0-9]+ by [0-9]+ by [0-9]+ MPI processor grid' "$1/log.lammps" | sort | uniq -c | paste -sd';' -);" \
         "$(grep -oE 'on [0-9]+ procs' "$1/log.lammps" | sort | uniq -c | paste -sd';' -)"
}
summary_of() {
    "$BIN/python" -c 'import json, sys; s = json.load(open(sys.argv[1])); print("summary.json: status", s["status"], "ranks", s.get("ranks"), "|", s.get("message", "")[:300])' "$1/summary.json" 2>/dev/null || echo "no summary.json in $1"
}

echo "== 1. deck chain --np 2 --slurm, sbatch from another folder (MpiDefault=none)"
"$TWOVIEW" deck chain --np 2 --steps 2000 --slurm -o "$W/d1"
grep -E '^#SBATCH|srun "--mpi' "$W/d1/job.slurm"
id=$(submit ../d1/job.slurm); finish "$id"
ranks_of "$W/d1"; summary_of "$W/d1"
echo "job output: $(grep -h 'twoview job:\|wrote ./summary' "$W"/chain-d1-"$id".out "$W"/chain-d1-"$id".err | paste -sd'|' -)"

echo "== 2. the same deck with SLURM_MPI_TYPE=none (srun --mpi=none: no PMI for the wheel's MPICH)"
"$TWOVIEW" -q deck chain --np 2 --steps 2000 --slurm -o "$W/d2"
id=$(SLURM_MPI_TYPE=none submit "$W/d2/job.slurm"); finish "$id"
ranks_of "$W/d2"; summary_of "$W/d2"
echo "last line of the job's stderr: $(tail -n 1 "$W/chain-d2-$id.err")"

echo "== 3. the same deck with SLURM_MPI_TYPE=pmix"
"$TWOVIEW" -q deck chain --np 2 --steps 2000 --slurm -o "$W/d3"
id=$(SLURM_MPI_TYPE=pmix submit "$W/d3/job.slurm"); finish "$id"
echo "job stderr, twoview's lines:"; grep 'twoview job' "$W/chain-d3-$id.err" || true
ls "$W/d3"

echo "== 4. sbatch --chdir=DIR DIR/job.slurm, from another folder"
"$TWOVIEW" -q deck chain --np 2 --steps 2000 --slurm -o "$W/d4"
id=$(submit --chdir="$W/d4" "$W/d4/job.slurm"); finish "$id"
ranks_of "$W/d4"; summary_of "$W/d4"; ls "$W"/chain-d4-"$id".*

echo "== 5. scontrol requeue of a running bare deck job"
"$TWOVIEW" -q deck chain --np 2 --steps 400000 --thermo-every 1000 --dump-every 100000 --slurm -o "$W/d5"
id=$(submit "$W/d5/job.slurm")
for _ in $(seq 120); do
    if [ "$(wc -l <"$W/d5/thermo.csv" 2>/dev/null || echo 0)" -gt 20 ]; then break; fi
    sleep 1
done
echo "rows of thermo.csv before the requeue: $(wc -l <"$W/d5/thermo.csv")"
scontrol requeue "$id"
for _ in $(seq 60); do
    if scontrol show job "$id" | grep -q 'JobState=PENDING'; then break; fi
    sleep 1
done
scontrol show job "$id" | grep -oE '(JobState|Reason|Restarts)=[^ ]+' | paste -sd' ' -
scontrol update JobId="$id" StartTime=now || true  # a requeued job otherwise waits its begin time out
finish "$id"
summary_of "$W/d5"
echo "the job's output (one file, both attempts):"
grep -h 'twoview job\|wrote ./summary\|^Loop time\|Restarts' "$W/chain-d5-$id.out" "$W/chain-d5-$id.err" || true

echo "== 6. a timestep study as a job array: a failed point and its rerun"
"$TWOVIEW" study timestep chain --dt 0.04,0.08 --time 10.24 --slurm -o "$W/arr1"
grep -E '^#SBATCH' "$W/arr1/study.slurm"
id=$(submit ../arr1/study.slurm)
sleep 2
echo "task names while they run: $(squeue -h -r -j "$id" -o '%i=%j' | paste -sd' ' -)"
finish "$id" >/dev/null
sacct_like=$(scontrol show job "$id" | grep -oE '(JobId|JobName|JobState|ExitCode)=[^ ]+' | paste -sd' ' - | head -c 2000)
echo "$sacct_like" | tr ' ' '\n' | paste -d' ' - - - - | head -n 8
cd "$W/arr1"
point=runs/lammps-verlet-dt0.04
"$BIN/python" - "$point/summary.json" <<'EOF'
import json, sys
p = sys.argv[1]
s = json.load(open(p))
s["status"], s["message"] = "error", "marked failed by slurm_cluster.sh"
json.dump(s, open(p, "w"), indent=2)
EOF
collect_err=$("$TWOVIEW" study collect . 2>&1 >/dev/null || true)
echo "study collect: $collect_err"
rerun=$(printf '%s\n' "$collect_err" | grep -oE 'sbatch --array=[0-9,-]+ --chdir=[^ ]+ [^ ;]+' | head -n 1)
echo "running, in $PWD, as printed: $rerun"
id2=$(sbatch --parsable ${rerun#sbatch }); finish "$id2"
grep -h 'failed before\|twoview study task' "$W"/arr1/logs/*-"$id2"_*.out || true
"$TWOVIEW" study collect . | tail -n 3
cd "$W/elsewhere"

echo "== 7. a 2-rank chain in one allocation: srun --mpi=pmi2 against mpiexec -np 2 (LAMMPS's Loop time)"
echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg); kernel.sched_autogroup_enabled=$(cat /proc/sys/kernel/sched_autogroup_enabled 2>/dev/null || echo n/a)"
"$TWOVIEW" -q deck chain --np 2 --steps 20000 --thermo-every 1000 --dump-every 20000 -o "$W/d7"
cat >"$W/d7/timing.sh" <<EOF
#!/bin/bash
#SBATCH --ntasks=2 --cpus-per-task=1 --chdir=$W/d7 --output=$W/timing-%j.out --job-name=timing
loop() { grep -oE '^Loop time of [0-9.]+' log.lammps | awk '{print \$4}'; }
run() { local what=\$1; shift; "\$@" -in in.lmp >/dev/null 2>&1; echo "\$what: \$(loop) s"; }
sessions() { sleep 1.5; for p in \$(pgrep -f "lammps/lmp -in in.lmp"); do
    if [ "\$(readlink /proc/\$p/cwd)" = "$W/d7" ]; then echo -n " session \$(ps -o sid= -p \$p | tr -d ' ') \$(cut -d' ' -f1 /proc/\$p/autogroup);"; fi; done; echo; }
for k in 1 2 3; do
    run "mpiexec -np 2" $BIN/mpiexec -np 2 $BIN/lmp
    run "srun --mpi=pmi2" srun --mpi=pmi2 -n 2 $BIN/lmp
    run "srun --mpi=pmi2 --cpu-bind=cores" srun --mpi=pmi2 -n 2 --cpu-bind=cores $BIN/lmp
    run "srun --mpi=pmi2 setsid -w (as job.slurm)" srun --mpi=pmi2 -n 2 setsid -w $BIN/lmp
done
echo -n "ranks under mpiexec:"; $BIN/mpiexec -np 2 $BIN/lmp -in in.lmp >/dev/null 2>&1 & sessions; wait
echo -n "ranks under srun:"; srun --mpi=pmi2 -n 2 $BIN/lmp -in in.lmp >/dev/null 2>&1 & sessions; wait
echo -n "ranks under srun setsid -w:"; srun --mpi=pmi2 -n 2 setsid -w $BIN/lmp -in in.lmp >/dev/null 2>&1 & sessions; wait
EOF
id=$(submit "$W/d7/timing.sh"); finish "$id"
cat "$W/timing-$id.out"
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
echo "== done"
