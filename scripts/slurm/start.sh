#!/usr/bin/env bash
# Install Slurm (Debian's slurm-wlm, with munge) and start a single-node cluster on this
# machine: slurmctld and slurmd both here, one partition `local` with every core.
#
#   scripts/slurm/start.sh          # install if needed, write the config, start the daemons
#   scripts/slurm/start.sh --stop   # stop the daemons this script started
#
# Needs root (it writes /etc/slurm/slurm.conf and starts daemons). The config is written only
# when /etc/slurm/slurm.conf does not exist or was written by this script; a cluster configured
# by someone else is never touched.
set -euo pipefail

MARK="# written by rockdem scripts/slurm/start.sh"
CONF=/etc/slurm/slurm.conf
STATE=/var/lib/rockdem-slurm

if [[ "${1:-}" == "--stop" ]]; then
    for d in slurmd slurmctld munged; do
        if [[ -f "$STATE/$d.pid" ]]; then
            kill "$(cat "$STATE/$d.pid")" 2>/dev/null || true
            rm -f "$STATE/$d.pid"
        fi
    done
    exit 0
fi

if [[ $(id -u) -ne 0 ]]; then
    echo "scripts/slurm/start.sh must run as root (it installs packages and starts daemons)" >&2
    exit 1
fi

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
    echo "installing slurm-wlm and munge from Debian ..." >&2
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq >/dev/null
    apt-get install -y -qq slurm-wlm munge >/dev/null
fi

mkdir -p "$STATE" /var/spool/slurmctld /var/spool/slurmd /var/log/slurm /run/munge /var/lib/munge /var/log/munge /etc/slurm

# munge: a key, then the daemon (as root: this is a throw-away single-node cluster).
if [[ ! -s /etc/munge/munge.key ]]; then
    dd if=/dev/urandom bs=1 count=1024 of=/etc/munge/munge.key status=none
fi
chmod 400 /etc/munge/munge.key
if ! munge -n >/dev/null 2>&1; then
    munged --force --pid-file="$STATE/munged.pid" 2>/dev/null || munged --force
    for _ in $(seq 50); do munge -n >/dev/null 2>&1 && break; sleep 0.1; done
fi

HOST=$(hostname -s)
CPUS=$(nproc)
MEM_MB=$(( $(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 - 512 ))

if [[ -f "$CONF" ]] && ! grep -qF "$MARK" "$CONF"; then
    echo "using the existing $CONF (not written by this script; left unchanged)" >&2
else
    cat > "$CONF" <<CONF
$MARK
ClusterName=rockdem-local
SlurmctldHost=$HOST
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldPidFile=$STATE/slurmctld.pid
SlurmdPidFile=$STATE/slurmd.pid
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
ReturnToService=2
SchedulerType=sched/backfill
InactiveLimit=0
KillWait=5
MinJobAge=30
SlurmctldTimeout=30
SlurmdTimeout=30
NodeName=$HOST CPUs=$CPUS RealMemory=$MEM_MB State=UNKNOWN
PartitionName=local Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
CONF
fi

if ! pgrep -x slurmctld >/dev/null; then
    slurmctld
fi
if ! pgrep -x slurmd >/dev/null; then
    slurmd
fi

for _ in $(seq 100); do
    if sinfo -h -o %T 2>/dev/null | grep -qE '^(idle|mixed|allocated)'; then
        echo "slurm: single-node cluster up ($HOST, $CPUS CPUs, partition local)" >&2
        exit 0
    fi
    scontrol update nodename="$HOST" state=resume >/dev/null 2>&1 || true
    sleep 0.3
done
echo "slurm did not come up; see /var/log/slurm/slurmctld.log and slurmd.log:" >&2
tail -n 20 /var/log/slurm/slurmctld.log /var/log/slurm/slurmd.log >&2 || true
exit 1
