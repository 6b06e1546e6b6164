#!/usr/bin/env bash
# A throwaway one-node Slurm cluster in a folder (this machine, all its CPUs, partition "debug"),
# for trying agad --executor slurm on one machine and for the tests. Everything lives in DIR: the
# configuration (slurm.conf), a munge key and its own munged on its own socket, slurmctld's state,
# slurmd's spool, the logs and the pid files; nothing under /etc or /run is read or changed.
#
#   scripts/slurm-local.sh start DIR    write the configuration (once) and start munged, slurmctld,
#                                       slurmd; waits until the node is idle; prints the path to
#                                       export as SLURM_CONF for sbatch, squeue, scancel, agad
#   scripts/slurm-local.sh stop DIR     stop the three daemons (running jobs are killed with them)
#   scripts/slurm-local.sh conf DIR     print that SLURM_CONF path of a started cluster
#   scripts/slurm-local.sh destroy DIR  stop and delete the folder
#
# No cgroups (ProctrackType=proctrack/linuxproc, TaskPlugin=task/none), so it runs in a container
# as well; the daemons run as the calling user (root in a container): jobs run as that user too.
# For a trial, not for production (docs/scale.md).
set -euo pipefail

cmd="${1:-}"
dir="${2:-}"
if [ -z "$cmd" ] || [ -z "$dir" ]; then
  sed -n '2,16p' "$0" >&2
  exit 2
fi
mkdir -p "$dir"
dir="$(cd "$dir" && pwd)"
conf="$dir/slurm.conf"
sock="$dir/munge/munge.socket"

for p in munged mungekey slurmctld slurmd; do
  if ! command -v "$p" >/dev/null 2>&1 && [ ! -x "/usr/sbin/$p" ]; then
    echo "slurm-local: $p not found (scripts/setup.sh installs slurm-wlm and munge)" >&2
    exit 1
  fi
done
PATH="$PATH:/usr/sbin"

free_port() {
  python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}

# stop_pid FILE: ends the daemon whose pid FILE holds, waiting up to 10 s for it to go.
stop_pid() {
  local f="$1" pid
  [ -f "$f" ] || return 0
  pid="$(cat "$f")"
  if [ -n "$pid" ] && kill -0 "$pid" 2>/dev/null; then
    kill "$pid" 2>/dev/null || true
    for _ in $(seq 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -0 "$pid" 2>/dev/null && kill -9 "$pid" 2>/dev/null || true
  fi
  rm -f "$f"
}

write_conf() {
  local user node cpus mem ctld_port d_port
  user="$(id -un)"
  node="$(hostname -s)"
  cpus="$(nproc)"
  # Memory in MB as slurmd reports it, less a little, so --mem requests up to it are accepted.
  mem="$(awk '/MemTotal/ {print int($2 / 1024 * 0.95)}' /proc/meminfo)"
  ctld_port="$(free_port)"
  d_port="$(free_port)"
  mkdir -p "$dir/state" "$dir/spool" "$dir/log"
  cat >"$conf" <<EOF
# Written by scripts/slurm-local.sh: a one-node trial cluster, not for production.
ClusterName=aga-local
SlurmctldHost=$node(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$d_port
SlurmUser=$user
SlurmdUser=$user
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$sock
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
MailProg=/bin/true
SwitchType=switch/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
# Scheduling passes often, so a trial's array elements start within a second of a slot freeing.
SchedulerParameters=sched_min_interval=100000,batch_sched_delay=0
ReturnToService=2
KillWait=5
MinJobAge=30
MaxArraySize=100001
MaxJobCount=100000
NodeName=$node NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=$node Default=YES MaxTime=INFINITE State=UP
EOF
}

case "$cmd" in
  start)
    [ -f "$conf" ] || write_conf
    node="$(awk -F'[ =]' '/^NodeName=/ {print $2}' "$conf")"
    # munged: its own key, socket, pid, log and seed, all in DIR. The key is made once.
    mkdir -p "$dir/munge"
    chmod 700 "$dir/munge"
    if [ ! -f "$dir/munge/munge.key" ]; then
      mungekey --create --keyfile="$dir/munge/munge.key" --bits=1024 >/dev/null 2>&1 ||
        dd if=/dev/urandom of="$dir/munge/munge.key" bs=1 count=128 status=none
      chmod 600 "$dir/munge/munge.key"
    fi
    stop_pid "$dir/munge/munged.pid"
    # --force: DIR may sit under a folder others can write (a build tree in /tmp), which munged
    # otherwise refuses; the key itself stays readable by its owner only.
    munged --force --socket="$sock" --key-file="$dir/munge/munge.key" --pid-file="$dir/munge/munged.pid" \
      --log-file="$dir/log/munged.log" --seed-file="$dir/munge/munged.seed" >"$dir/log/munged.out" 2>&1 ||
      { cat "$dir/log/munged.out" "$dir/log/munged.log" >&2 2>/dev/null; exit 1; }
    export SLURM_CONF="$conf"
    stop_pid "$dir/slurmd.pid"
    stop_pid "$dir/slurmctld.pid"
    # -i: a fresh start ignores any state left by an earlier run (queued jobs of a killed test).
    slurmctld -i -f "$conf" >"$dir/log/slurmctld.out" 2>&1 ||
      { cat "$dir/log/slurmctld.out" >&2; tail -n 20 "$dir/log/slurmctld.log" >&2 2>/dev/null; exit 1; }
    slurmd -f "$conf" -N "$node" >"$dir/log/slurmd.out" 2>&1 ||
      { cat "$dir/log/slurmd.out" >&2; tail -n 20 "$dir/log/slurmd.log" >&2 2>/dev/null; exit 1; }
    # Ready when the node answers idle (slurmd registered with slurmctld).
    for _ in $(seq 300); do
      state="$(sinfo -h -N -n "$node" -o '%t' 2>/dev/null || true)"
      case "$state" in idle* | mix* | alloc*) break ;; esac
      sleep 0.1
    done
    case "$state" in
      idle* | mix* | alloc*) ;;
      *)
        echo "slurm-local: node $node did not become idle (state '${state:-none}')" >&2
        tail -n 20 "$dir/log/slurmctld.log" "$dir/log/slurmd.log" >&2 2>/dev/null || true
        exit 1
        ;;
    esac
    echo "$conf"
    ;;
  stop)
    stop_pid "$dir/slurmd.pid"
    stop_pid "$dir/slurmctld.pid"
    stop_pid "$dir/munge/munged.pid"
    ;;
  conf)
    echo "$conf"
    ;;
  destroy)
    "$0" stop "$dir"
    rm -rf "$dir"
    ;;
  *)
    echo "slurm-local: unknown command '$cmd' (start, stop, conf, destroy)" >&2
    exit 2
    ;;
esac
