#!/usr/bin/env bash
# SIGINT / SIGTERM stop `maploc run` cleanly: exit 0, a final summary, the recording complete.
# usage: sigint_shutdown.sh MAPLOC_BIN WORK_DIR
set -euo pipefail
bin=$1 work=$2
rm -rf "$work" && mkdir -p "$work" && cd "$work"
cat > endless.yaml <<'YAML'
bus: {url: "memq://"}
modules:
  ping: {rate_hz: 50}          # count 0: never ends by itself
  hop:
    type: relay
    fifo: 4
    thread: {cpus: [0]}        # placement from config (pinning needs no privilege)
YAML
for sig in INT TERM; do
  "$bin" run --config endless.yaml --record "rec_$sig.lcm" >"out_$sig.txt" 2>"err_$sig.txt" &
  pid=$!
  sleep 1.5
  kill -"$sig" "$pid"
  rc=0
  wait "$pid" || rc=$?
  echo "SIG$sig: exit $rc"
  cat "out_$sig.txt"
  [ "$rc" -eq 0 ] || { cat "err_$sig.txt"; exit 1; }
  grep -q "^ping " "out_$sig.txt"               # the final summary table
  grep -q "stop requested" "err_$sig.txt"
  "$bin" top --log "rec_$sig.lcm" --once | grep -q "STATS_HOP"  # final stats were recorded
done
