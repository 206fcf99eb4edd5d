#!/usr/bin/env bash
# A one-node Slurm cluster on this machine, for tests/slurm.rs (and .ci/run): Debian's
# slurm-wlm and munge installed if missing, a slurm.conf for this host written (only where
# none exists, or where this script wrote it), munged, slurmctld and slurmd started, and a
# wait until a job step runs. Run as root; a cluster that already answers with this
# configuration is left as it is, one of ours with another is restarted.
#
#   deploy/slurm/ci-setup.sh
#
# Settings that work in a container without cgroups: proctrack/linuxproc, task/none.
# cred_expire=20: a requeued job waits this long (default 120 s) before it starts again.
set -euo pipefail

MARK="# Written by trot's deploy/slurm/ci-setup.sh"
CONF=/etc/slurm/slurm.conf
PATIENCE=60

say() { echo "slurm ci-setup: $*" >&2; }
answers() { timeout 30 srun --immediate=20 -n1 true >/dev/null 2>&1; }

host=$(hostname)
config="$MARK
ClusterName=trot-ci
SlurmctldHost=$host
SlurmUser=root
AuthType=auth/munge
AuthInfo=cred_expire=20
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
MpiDefault=none
ReturnToService=2
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldPidFile=/run/slurmctld.pid
SlurmdPidFile=/run/slurmd.pid
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
NodeName=$host CPUs=$(nproc) State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP"

current=$(cat "$CONF" 2>/dev/null || true)
if [ "$current" = "$config" ] && scontrol ping >/dev/null 2>&1 && answers; then
    say "a Slurm cluster already answers"
    exit 0
fi
if [ "$(id -u)" != 0 ]; then
    say "must run as root (it installs packages and starts the daemons)"
    exit 1
fi
if [ -n "$current" ] && [ "$(head -n1 <<<"$current")" != "$MARK" ]; then
    say "$CONF exists and was not written by this script: leaving it, and this machine, alone"
    exit 1
fi
if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
    say "installing slurm-wlm and munge"
    apt-get update -q
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q slurm-wlm munge
fi

mkdir -p /etc/slurm /var/spool/slurmctld /var/spool/slurmd /var/log/slurm
if [ "$current" != "$config" ]; then
    echo "$config" >"$CONF"
    # Daemons this script started with another configuration, stopped by their pid files.
    for daemon in slurmd slurmctld; do
        pid=$(cat "/run/$daemon.pid" 2>/dev/null || true)
        if [ -n "$pid" ] && kill "$pid" 2>/dev/null; then
            say "stopping $daemon to start it with the new configuration"
            while kill -0 "$pid" 2>/dev/null; do sleep 0.1; done
        fi
    done
fi

if [ ! -s /etc/munge/munge.key ]; then
    dd if=/dev/urandom of=/etc/munge/munge.key bs=1 count=1024 status=none
fi
chown munge:munge /etc/munge/munge.key
chmod 400 /etc/munge/munge.key
install -d -o munge -g munge -m 0755 /run/munge
if ! pgrep -x munged >/dev/null; then
    say "starting munged"
    runuser -u munge -- /usr/sbin/munged
fi
if ! pgrep -x slurmctld >/dev/null; then
    say "starting slurmctld"
    slurmctld
fi
if ! pgrep -x slurmd >/dev/null; then
    say "starting slurmd"
    slurmd
fi

deadline=$((SECONDS + PATIENCE))
until answers; do
    if [ "$SECONDS" -ge "$deadline" ]; then
        say "no job step ran within $PATIENCE s; sinfo says:"
        sinfo -N -l >&2 || true
        tail -n 20 /var/log/slurm/slurmctld.log /var/log/slurm/slurmd.log >&2 || true
        exit 1
    fi
    # A node that registered before its controller came up may be marked down: let it serve.
    scontrol update nodename="$host" state=resume >/dev/null 2>&1 || true
    sleep 1
done
say "Slurm answers: $(sinfo -h -o '%P %D nodes %C cpus (allocated/idle/other/total)')"
