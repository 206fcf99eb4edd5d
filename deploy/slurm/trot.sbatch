#!/usr/bin/env bash
# trot on Slurm: a study on one allocation, resumable across jobs (deploy/slurm/README.md).
#
#   mkdir -p FOLDER    # if --output points into it: Slurm opens that file before this runs
#   sbatch --nodes=4 --cpus-per-task=8 --time=2:00:00 --output=FOLDER/slurm-%j.out \
#       deploy/slurm/trot.sbatch FOLDER split --evaluations 1000 --candidates 1,2,4,8 --seeds 5
#
# FOLDER (on shared storage) holds the job's certificates, the copy of its store and, at the
# end, the study's report; the rest of the arguments are `trot study`'s, for the study the
# first job creates. Submitting the same command again resumes that study from its copy.
#
# The coordinator runs on the first node (this script's), its store on that node's local disk
# (SQLite's WAL does not work on network file systems); one worker per node runs through
# srun, its slots the job's --cpus-per-task. Workers start once the coordinator answers its
# health check. Before the time limit, Slurm sends USR1 to this script alone (--signal=B:...):
# it forwards it to the workers, which finish their episodes and exit, then stops the
# coordinator and copies the store to FOLDER with SQLite's online backup. SIGTERM (scancel,
# preemption, a requeue) does the same. A drained job exits 75, which Slurm shows as FAILED
# with ExitCode=75:0 (the study is not lost: its store is copied): resubmit it, or let Slurm
# requeue it, to carry on.
#
# Settings from the environment: TROT (the trot binary: trot on PATH), TROT_LOCAL (a folder on
# the first node's local disk, for the live store in TROT_LOCAL/trot-$SLURM_JOB_ID: $TMPDIR,
# or /tmp), TROT_HOST (the name workers
# dial the coordinator by, one the certificate names: this node's host name), TROT_PORT (0:
# any free one, written to FOLDER/coordinator), TROT_HTTP_PORT (the HTTP port, metrics and
# dashboard: 0, any free one, its URL written to FOLDER/http), TROT_GRACE (seconds a worker may take to
# finish its episodes on USR1: 30), TROT_READY_TIMEOUT (seconds for the coordinator to answer:
# 120).
#
#SBATCH --job-name=trot
#SBATCH --ntasks-per-node=1
#SBATCH --signal=B:USR1@120
#SBATCH --requeue
#SBATCH --open-mode=append
set -uo pipefail

# A drained job's exit status: the study is not finished, and carries on when resubmitted.
readonly DRAINED=75

log() { echo "trot-slurm $(date +%T): $*" >&2; }
die() {
    log "$*"
    exit 1
}
now() { date +%s.%N; }
alive() { [ -n "${1:-}" ] && kill -0 "$1" 2>/dev/null; }
# Waits until the process $1 has exited, through the signals that interrupt `wait`; returns
# its exit status (bash keeps it for a second `wait`).
reap() {
    while alive "$1"; do
        wait "$1"
    done
    wait "$1"
}
# Seconds since $1 (a time `now` gave), to the millisecond.
since() { awk -v from="$1" -v to="$(now)" 'BEGIN { printf "%.3f", to - from }'; }

[ $# -ge 2 ] || die "usage: sbatch [options] trot.sbatch FOLDER STUDY-KIND [trot study options]"
[ -n "${SLURM_JOB_ID:-}" ] || die "run this script with sbatch"
folder=$(realpath -m "$1")
shift
trot=$(command -v "${TROT:-trot}") || die "no trot binary (${TROT:-trot}): set TROT or PATH"
host=${TROT_HOST:-$(hostname)}
port=${TROT_PORT:-0}
http_port=${TROT_HTTP_PORT:-0}
grace=${TROT_GRACE:-30}
ready_timeout=${TROT_READY_TIMEOUT:-120}
slots=${SLURM_CPUS_PER_TASK:-1}
nodes=${SLURM_JOB_NUM_NODES:-1}
local_folder=${TROT_LOCAL:-${TMPDIR:-/tmp}}/trot-$SLURM_JOB_ID
certs=$folder/certs
backup=$folder/store
report=$folder/report
data=$local_folder/data

coordinator="" workers="" follower=""
# Stops everything, the workers first (they drain: episodes in progress finish and are
# reported), copies the store to FOLDER and exits with status $2; $1 says why.
stop() {
    local why=$1 status=$2
    trap 'log "also got a signal; still stopping"' USR1 TERM
    local started
    started=$(now)
    if alive "$follower"; then
        kill -TERM "$follower" 2>/dev/null
        reap "$follower"
    fi
    if alive "$workers"; then
        log "$why: draining the workers"
        # srun forwards the signal to every worker of the step.
        kill -USR1 "$workers" 2>/dev/null
        reap "$workers"
        local exited=$?
        log "workers drained in $(since "$started") s (exit status $exited) after $why"
    fi
    if alive "$coordinator"; then
        kill -TERM "$coordinator" 2>/dev/null
        reap "$coordinator"
        log "coordinator stopped (exit status $?)"
    fi
    if [ -e "$data/trot.sqlite" ]; then
        if "$trot" store backup --data "$data" --to "$backup" >&2; then
            rm -rf "$local_folder"
        else
            log "copying the store to $backup failed: it stays in $data on $host"
            status=1
        fi
    fi
    exit "$status"
}

mkdir -p "$folder" || die "cannot make $folder"
# One job at a time on FOLDER: two would resume the same study and overwrite each other's copy.
exec 9>>"$folder/job.lock"
flock -n 9 || die "another job uses $folder (it holds $folder/job.lock)"
# From here on a signal stops the job cleanly, whatever it has started.
trap 'stop USR1 $DRAINED' USR1
trap 'stop TERM $DRAINED' TERM
log "job $SLURM_JOB_ID (restart ${SLURM_RESTART_COUNT:-0}) on $SLURM_JOB_NODELIST: $nodes nodes, $slots slots each"
if [ -e "$report/report.md" ]; then
    log "the study is done: its report is $report/report.md"
    exit 0
fi

# TLS and tokens: the coordinator listens beyond loopback, where other users' jobs reach it.
# Made once, naming every node of the partition, since the next job may start on another.
if [ ! -e "$certs/ca.pem" ]; then
    partition=()
    [ -n "${SLURM_JOB_PARTITION:-}" ] && partition=(-p "$SLURM_JOB_PARTITION")
    names=$( (echo "$host"; sinfo -h -N "${partition[@]}" -o %n 2>/dev/null) | awk '!seen[$0]++')
    # shellcheck disable=SC2046 # one --server-name per name, and names have no spaces
    "$trot" certs --out "$certs" $(printf -- '--server-name %s ' $names) >/dev/null ||
        die "trot certs failed"
    log "made TLS certificates and tokens in $certs for:" $names
fi
client=(--tls-ca "$certs/ca.pem" --token-file "$certs/client-token")

# A store left here by an earlier start of this job whose copy failed is newer than the copy.
if [ -e "$data/trot.sqlite" ]; then
    "$trot" store backup --data "$data" --to "$backup" >&2 ||
        die "copying the store left in $data to $backup failed; it stays there"
fi
rm -rf "$local_folder"
mkdir -p -m 0700 "$local_folder" || die "cannot make $local_folder"
if [ -e "$backup/trot.sqlite" ]; then
    "$trot" store restore --from "$backup" --data "$data" >&2 || die "restoring $backup failed"
fi


"$trot" coordinator --listen "0.0.0.0:$port" --listen-file "$local_folder/listen" \
    --http-listen "0.0.0.0:$http_port" --http-listen-file "$local_folder/http" \
    --data "$data" --tls-cert "$certs/server.pem" --tls-key "$certs/server-key.pem" \
    --worker-token-file "$certs/worker-token" --client-token-file "$certs/client-token" &
coordinator=$!

# Ready: the coordinator wrote the address it bound (its store open, its runs resumed), and
# answers its health check by the name and certificate the workers will use.
deadline=$((SECONDS + ready_timeout))
url=""
until [ -n "$url" ] && "$trot" health --coordinator "$url" --tls-ca "$certs/ca.pem" \
    --timeout 2 >/dev/null 2>"$local_folder/health"; do
    alive "$coordinator" || stop "the coordinator's exit at start" 1
    if [ "$SECONDS" -ge "$deadline" ]; then
        log "the coordinator did not answer within $ready_timeout s: $(cat "$local_folder/health" 2>/dev/null)"
        stop "no readiness" 1
    fi
    if [ -z "$url" ] && [ -s "$local_folder/listen" ]; then
        address=$(cat "$local_folder/listen")
        url="https://$host:${address##*:}"
    fi
    sleep 0.2
done
echo "$url" >"$folder/coordinator.partial" && mv "$folder/coordinator.partial" "$folder/coordinator"
http_address=$(cat "$local_folder/http")
http_url="https://$host:${http_address##*:}"
echo "$http_url" >"$folder/http.partial" && mv "$folder/http.partial" "$folder/http"
log "coordinator ready at $url (trot study list --coordinator $url ${client[*]}); metrics and dashboard at $http_url/"

srun --nodes="$nodes" --ntasks="$nodes" --ntasks-per-node=1 --cpus-per-task="$slots" \
    "$trot" worker --coordinator "$url" --tls-ca "$certs/ca.pem" \
    --token-file "$certs/worker-token" --slots "$slots" --grace "$grace" &
workers=$!

# Runs "$@" beside the coordinator and the workers until it ends, and returns its status;
# stops everything if the coordinator or the workers end first.
follow() {
    "$@" &
    follower=$!
    while :; do
        wait -n
        if ! alive "$follower"; then
            wait "$follower"
            return
        fi
        alive "$workers" || stop "the workers' step ended before the study" 1
        alive "$coordinator" || stop "the coordinator ended before the study" 1
    done
}

# The study the restored store holds, if any: this job folder's one study.
study=$("$trot" study list --coordinator "$url" "${client[@]}" | awk 'NR == 2 { print $1 }') ||
    stop "listing the studies failed" 1
if [ -z "$study" ]; then
    follow "$trot" study "$@" --coordinator "$url" "${client[@]}" --out "$report"
else
    # The robot, for the report's filmstrip, as the study's own options name it.
    robot=()
    previous=""
    for arg in "$@"; do
        case $previous in --robot) robot=(--robot "$arg") ;; esac
        case $arg in --robot=*) robot=(--robot "${arg#--robot=}") ;; esac
        previous=$arg
    done
    log "resuming study $study"
    follow "$trot" study watch "$study" --coordinator "$url" "${client[@]}" &&
        follow "$trot" study report "$study" --coordinator "$url" "${client[@]}" \
            --out "$report" "${robot[@]}"
fi
finished=$?
log "the study's follower ended (exit status $finished)"
stop "the study's end" "$finished"
