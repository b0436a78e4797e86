#!/usr/bin/env bash
# A one-node Slurm cluster on this machine, for trying praxis's array recipe (run as root): `start` installs
# Debian's slurm-wlm and munge if missing, writes a one-node configuration and starts munged, slurmctld and slurmd;
# `stop` ends them. Not for production: no cgroups, no accounting, everything as root.
set -euo pipefail
cmd=${1:-start}
state=/var/lib/praxis-slurm
if [ "$cmd" = stop ]; then
    for pidfile in "$state"/slurmd.pid "$state"/slurmctld.pid /run/munge/munged.pid; do
        [ -f "$pidfile" ] && kill "$(cat "$pidfile")" 2>/dev/null || true
    done
    echo "slurm: stopped"
    exit 0
fi
if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends slurm-wlm munge >/dev/null
fi
host=$(hostname)
mkdir -p /etc/munge /run/munge /var/lib/munge /var/log/munge "$state"/spool "$state"/ctld /etc/slurm
if [ ! -s /etc/munge/munge.key ]; then
    head -c 1024 /dev/urandom > /etc/munge/munge.key
fi
chown -R munge:munge /etc/munge /run/munge /var/lib/munge /var/log/munge
chmod 400 /etc/munge/munge.key
pgrep -x munged >/dev/null || runuser -u munge -- munged --pid-file=/run/munge/munged.pid
cat > /etc/slurm/slurm.conf <<CONF
ClusterName=praxis
SlurmctldHost=$host
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SlurmUser=root
ReturnToService=2
StateSaveLocation=$state/ctld
SlurmdSpoolDir=$state/spool
SlurmctldPidFile=$state/slurmctld.pid
SlurmdPidFile=$state/slurmd.pid
SlurmctldLogFile=$state/slurmctld.log
SlurmdLogFile=$state/slurmd.log
JobRequeue=1
MaxArraySize=1001
NodeName=$host CPUs=$(nproc) RealMemory=8000 State=UNKNOWN
PartitionName=main Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
pgrep -x slurmctld >/dev/null || slurmctld
pgrep -x slurmd >/dev/null || slurmd
for _ in $(seq 1 30); do
    if sinfo -h -o %T 2>/dev/null | grep -q idle; then
        echo "slurm: one node ($host) idle"
        exit 0
    fi
    sleep 1
done
echo "slurm: the node did not come up; see $state/slurmctld.log and $state/slurmd.log" >&2
exit 1
