#!/usr/bin/env bash
# slurm_local.sh - bring up a real single-node Slurm on this machine (localhost)
# so that tests can submit jobs with sbatch/srun. Meant for a root shell in a
# container without systemd (Debian/Ubuntu, Slurm 22.05 from Debian bookworm).
#
# Usage:
#   tools/slurm_local.sh start    install (only if missing), configure, start, wait for an idle node
#   tools/slurm_local.sh status   exit 0 if sinfo shows a usable (idle/mix/alloc) node; quiet
#   tools/slurm_local.sh stop     stop slurmd, slurmctld, munged (via their pid files)
#
# `start` is idempotent: packages are installed only when sbatch/slurmctld/munged
# are missing, /etc/slurm/slurm.conf is written only if absent or written by this
# script (marker line below), and each daemon is started only if not running.
#
# Settings (and why):
#   SlurmctldHost=localhost, NodeName=localhost NodeAddr=127.0.0.1, slurmd -N localhost
#                      independent of the container's hostname
#   CPUs=$(nproc), RealMemory = 90% of MemTotal (MiB); a larger value than the
#                      hardware has would drain the node
#   SlurmUser=root     we run as root; no slurm user/permissions to set up
#   ProctrackType=proctrack/linuxproc, TaskPlugin=task/none
#                      no cgroup/systemd needed (cgroup.conf not required)
#   SelectType=select/cons_tres + CR_CPU
#                      several jobs share the node by CPU; memory is not a consumable
#                      resource, so jobs need no --mem
#   DependencyParameters=kill_invalid_depend
#                      a job whose dependency can never be satisfied (afterok on a failed
#                      job) is cancelled instead of pending forever
#   ReturnToService=2  a node that went DOWN comes back as soon as slurmd registers
#   MinJobAge=300      finished jobs stay visible in `scontrol show job` for 5 min
#                      (there is no slurmdbd, so sacct does not work)
#   munged --force     munged runs as root (it refuses to by default); its warning
#                      "Logfile is insecure: invalid ownership of /var/log/munge" is harmless
# Logs: /var/log/slurm/{slurmctld,slurmd}.log, /var/log/munge/munged.log
set -euo pipefail

CONF=/etc/slurm/slurm.conf
MARK="# written by tools/slurm_local.sh"
CTLD_PID=/run/slurm/slurmctld.pid
SLURMD_PID=/run/slurm/slurmd.pid
MUNGE_PID=/run/munge/munged.pid

log() { echo "slurm_local: $*" >&2; }
die() { log "ERROR: $*"; exit 1; }
# running PIDFILE NAME: the pid file names a live process called NAME
running() { [[ -s $1 && $(cat "/proc/$(cat "$1")/comm" 2>/dev/null) == "$2" ]]; }
node_state() { timeout 5 sinfo -h -N -n localhost -o %t 2>/dev/null | head -n1; }
usable() { [[ $(node_state) =~ ^(idle|mix|alloc|comp)$ ]]; }

install_packages() {
    command -v sbatch >/dev/null && command -v slurmctld >/dev/null &&
        command -v slurmd >/dev/null && command -v munged >/dev/null && return 0
    log "installing slurmctld slurmd slurm-client munge with apt-get ..."
    export DEBIAN_FRONTEND=noninteractive
    { apt-get update -q && apt-get install -y -q --no-install-recommends \
        slurmctld slurmd slurm-client munge; } >&2 || die "apt-get install failed"
}

write_conf() {
    if [[ -e $CONF ]] && ! grep -qxF "$MARK" "$CONF"; then
        log "keeping existing $CONF (not written by this script)"; return 0
    fi
    local mem tmp
    mem=$(awk '/^MemTotal:/ {print int($2 / 1024 * 0.9)}' /proc/meminfo)
    tmp=$(mktemp)
    cat >"$tmp" <<EOF
$MARK
ClusterName=local
SlurmctldHost=localhost
SlurmUser=root
AuthType=auth/munge
CredType=cred/munge
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
DependencyParameters=kill_invalid_depend
ReturnToService=2
MinJobAge=300
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
StateSaveLocation=/var/spool/slurm/ctld
SlurmdSpoolDir=/var/spool/slurm/d
SlurmctldPidFile=$CTLD_PID
SlurmdPidFile=$SLURMD_PID
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$(nproc) RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF
    if cmp -s "$tmp" "$CONF"; then rm -f "$tmp"; return 0; fi
    mkdir -p /etc/slurm
    mv "$tmp" "$CONF"; chmod 644 "$CONF"
    log "wrote $CONF"
    if running "$CTLD_PID" slurmctld; then log "config changed; run '$0 stop' then '$0 start' to apply"; fi
}

start() {
    install_packages
    write_conf
    mkdir -p /var/spool/slurm/ctld /var/spool/slurm/d /var/log/slurm /run/slurm \
        /etc/munge /run/munge /var/lib/munge /var/log/munge
    if [[ ! -s /etc/munge/munge.key ]]; then
        log "creating /etc/munge/munge.key"
        dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
    fi
    chown root:root /etc/munge/munge.key && chmod 400 /etc/munge/munge.key
    if ! running "$MUNGE_PID" munged; then log "starting munged"; munged --force; fi
    if ! running "$CTLD_PID" slurmctld; then log "starting slurmctld"; slurmctld; fi
    if ! running "$SLURMD_PID" slurmd; then log "starting slurmd"; slurmd -N localhost; fi
    local state
    for _ in $(seq 60); do
        usable && { log "slurm is up: node localhost is $(node_state)"; return 0; }
        state=$(node_state)
        if [[ $state =~ ^(down|drain|drng|fail)$ ]]; then
            scontrol update NodeName=localhost State=RESUME || true
        fi
        sleep 1
    done
    die "node localhost not idle after 60 s (state: '${state:-no answer}');" \
        "see /var/log/slurm/*.log and 'scontrol show node localhost'"
}

stop_one() { # NAME PIDFILE
    running "$2" "$1" || return 0
    local pid; pid=$(cat "$2")
    log "stopping $1 (pid $pid)"; kill "$pid"
    for _ in $(seq 20); do kill -0 "$pid" 2>/dev/null || return 0; sleep 0.5; done
    kill -9 "$pid" 2>/dev/null || true
}

case "${1:-}" in
    start) start ;;
    status) # fast path: our config points at a local slurmctld that is not running
        if grep -qxF "$MARK" "$CONF" 2>/dev/null && ! running "$CTLD_PID" slurmctld; then exit 1; fi
        usable ;;
    stop) stop_one slurmd "$SLURMD_PID"; stop_one slurmctld "$CTLD_PID"; stop_one munged "$MUNGE_PID" ;;
    *) echo "usage: $0 start|status|stop" >&2; exit 2 ;;
esac
