#!/usr/bin/env bash
# The workers' side of the job path alone: how fast replicas drain a queue of N worked co-design
# jobs that is already full, with no submissions competing for the cores.
#   benches/jobs/drain.sh "BINARY [BINARY...]" [REPLICAS] [N] [ROUNDS]
# Fills a throwaway PostgreSQL (scripts/postgres) once through the first binary (wrk, as
# benches/jobs/throughput.py submits), then for each round and each binary in turn: every job and
# task set back to queued (their answers and counts cleared), REPLICAS (2) replicas started, the
# time until no job is open, and the transactions PostgreSQL committed meanwhile. Binaries
# alternate, so that a change of the machine's speed falls on all of them. Loopback only; each
# drain waits at most 300 s.
set -euo pipefail
cd "$(dirname "$0")/../.."
bins=$1
replicas=${2:-2}
n=${3:-2000}
rounds=${4:-3}
export OPENBLAS_NUM_THREADS=1
source scripts/lib/free-port-server.sh
work=$(mktemp -d)
pgdir=$(mktemp -d)
servers=()
trap 'kill "${servers[@]}" 2>/dev/null || true; scripts/postgres stop "$pgdir" >/dev/null 2>&1 || true; rm -rf "$work"' EXIT
pg_url=$(scripts/postgres start "$pgdir")
psql -q "$pg_url" -c "CREATE DATABASE drain" >/dev/null
db="${pg_url%/*}/drain"
sql() { psql -Atq "$db" -c "$1"; }
start() {
  bases=()
  for r in $(seq 1 "$replicas"); do
    start_server "$1" "$(mktemp -d -p "$work")" RUST_LOG=warn,sdmc_codesign=info SDMC_REPLICA_ID="r$r" \
      SDMC_MAX_OPEN_JOBS=$((n + 100)) SDMC_DATABASE_URL="$db"
    servers+=("$server")
    bases+=("$base")
  done
}
stop() { kill "${servers[@]}" 2>/dev/null || true; wait "${servers[@]}" 2>/dev/null || true; servers=(); }
start "${bins%% *}"
sleep 1
python3 benches/jobs/throughput.py "$n" "${bases[@]}" >/dev/null
stop
jobs=$(sql "SELECT count(*) FROM jobs")
for _ in $(seq 1 "$rounds"); do
  for bin in $bins; do
    sql "UPDATE tasks SET state = 'queued', attempts = 0, lease_owner = NULL, lease_until_ms = NULL, \
           result = NULL, progress = NULL; \
         UPDATE jobs SET state = 'queued', tasks_done = 0, points_done = 0, started_ms = NULL, \
           finished_ms = NULL, result = NULL, progress = NULL; \
         UPDATE job_counts SET n = (SELECT count(*) FROM jobs) WHERE name = 'submitted'; \
         UPDATE job_counts SET n = 0 WHERE name = 'ended'" >/dev/null
    sql "VACUUM ANALYZE" >/dev/null
    commits=$(sql "SELECT xact_commit FROM pg_stat_database WHERE datname = 'drain'")
    started=$(date +%s.%N)
    start "$bin"
    deadline=$(($(date +%s) + 300))
    while [ "$(sql "SELECT count(*) FROM jobs WHERE state IN ('queued', 'running')")" != 0 ]; do
      [ "$(date +%s)" -lt "$deadline" ] || { echo "$bin: the queue was not drained within 300 s" >&2; exit 1; }
      sleep 0.2
    done
    ended=$(date +%s.%N)
    commits=$(($(sql "SELECT xact_commit FROM pg_stat_database WHERE datname = 'drain'") - commits))
    stop
    [ "$(sql "SELECT count(*) FROM jobs WHERE state <> 'succeeded'")" = 0 ] || { echo "$bin: a job did not succeed" >&2; exit 1; }
    python3 -c "import sys; j, t, c = int(sys.argv[2]), float(sys.argv[4]) - float(sys.argv[3]), int(sys.argv[5]); \
print(f'{sys.argv[1]}: {j} jobs drained by $replicas replicas in {t:.2f} s: {j / t:.0f} jobs/s, {c / j:.2f} commits per job')" \
      "$bin" "$jobs" "$started" "$ended" "$commits"
  done
done
