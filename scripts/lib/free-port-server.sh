# Sourced by the scripts that need the service running: starts it on a free port and waits
# until it listens.
#   start_server BINARY WORKDIR [NAME=VALUE ...]
# runs `BINARY serve` with SDMC_ADDR=127.0.0.1:0 (the kernel picks the port), its jobs under
# WORKDIR/data, JSON logs to WORKDIR/server.log, and the extra environment given; then sets
# `server` (its pid), `port` and `base` (http://127.0.0.1:PORT). It fails, printing the log,
# when the server exits or has not reported its port within 10 s. The caller stops it
# (`kill $server`), usually from its EXIT trap.
start_server() {
  local binary=$1 workdir=$2
  shift 2
  local log="$workdir/server.log"
  env SDMC_ADDR=127.0.0.1:0 SDMC_DATA_DIR="$workdir/data" SDMC_LOG_JSON=1 "$@" \
    "$binary" serve >"$log" 2>&1 &
  server=$!
  port=""
  for _ in $(seq 1 200); do
    port=$(grep -o '"addr":"127.0.0.1:[0-9]*"' "$log" | head -n 1 | grep -o '[0-9]*"$' | tr -d '"' || true)
    [ -n "$port" ] && break
    kill -0 "$server" 2>/dev/null || { cat "$log"; echo "the server exited" >&2; return 1; }
    sleep 0.05
  done
  [ -n "$port" ] || { cat "$log"; echo "the server did not report its port" >&2; return 1; }
  base="http://127.0.0.1:$port"
}
