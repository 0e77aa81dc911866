#!/usr/bin/env bash
# Multi-process test over udpm://...?ttl=0 inside a private network namespace:
#   process 1: `maploc run` (camera from the bundled KITTI folder, ping source, relay)
#   process 2: LCM 1.5.3's lcm-logger, subscribed to everything, records the session
# then the recording is replayed in lockstep (sources replaced by the log; the relay re-run on
# the logged PING) and the replayed messages must equal the recorded ones; a second lockstep
# replay must be byte-identical to the first.
# usage: multiprocess_udpm.sh MAPLOC_BIN SOURCE_DIR WORK_DIR VENV LCMTYPES_PY_DIR
# Exit 77 (ctest: skipped) when no network namespace can be created (unprivileged CI).
set -euo pipefail
bin=$1 src=$2 work=$3 venv=$4 pytypes=$5
source "$(dirname "${BASH_SOURCE[0]}")/netns.sh"
maploc_enter_netns "$@"
maploc_netns_multicast
maploc_netns_big_buffers
url="udpm://239.255.76.67:7667?ttl=0&recv_buf_size=33554432"
rm -rf "$work" && mkdir -p "$work" && cd "$work"
cat > live.yaml <<YAML
bus: {url: "$url"}
modules:
  camera: {kitti: "$src/data/kitti_06", max_frames: 15, rate_hz: 10}
  ping: {count: 30, rate_hz: 20}
  hop: {type: relay, input: PING, output: PING_OUT, fifo: 8}
YAML

# The wheel's bin/lcm-logger is a Python wrapper that does not forward signals: run the binary.
logger_bin=$(ls "$venv"/lib/python3*/site-packages/bin/lcm-logger | head -n1)
"$logger_bin" -q -f -l "$url" --flush-interval=20 recorded.lcm &
logger=$!
trap 'kill "$logger" 2>/dev/null || true' EXIT
sleep 1
"$bin" run --config live.yaml --quiet
sleep 1
kill -INT "$logger"
wait "$logger" || true

# Replay only the sensor channels: PING_OUT must come out of the relay again.
for i in 1 2; do
  "$bin" run --config live.yaml --replay recorded.lcm --replay-channels 'CAMERA_STEREO|GROUND_TRUTH|PING' \
    --lockstep --no-progress --quiet --record "replayed_$i.lcm"
done
cmp replayed_1.lcm replayed_2.lcm
echo "lockstep replays are byte-identical"

PYTHONPATH="$pytypes" "$venv/bin/python" - <<'PY'
import sys
import lcm
from maploc import bench_ping_t

def read(path):
    out = {}
    for ev in lcm.EventLog(path, "r"):
        out.setdefault(ev.channel, []).append(ev.data)
    return out

rec, rep = read("recorded.lcm"), read("replayed_1.lcm")
ok = True
def check(cond, msg):
    global ok
    print(("ok   " if cond else "FAIL ") + msg)
    ok = ok and cond

check(len(rec.get("CAMERA_STEREO", [])) == 15, "lcm-logger (another process) recorded 15 stereo frames over udpm")
check(len(rec.get("PING", [])) == 30 and len(rec.get("PING_OUT", [])) == 30, "30 PING and 30 PING_OUT recorded")
check(any(c.startswith("STATS_") for c in rec), "STATS_* recorded")
check(rec["CAMERA_STEREO"] == rep.get("CAMERA_STEREO"), "replayed CAMERA_STEREO bytes identical to the recording")
check(rec["PING"] == rep.get("PING"), "replayed PING bytes identical to the recording")
live = [bench_ping_t.decode(d) for d in rec["PING_OUT"]]
again = [bench_ping_t.decode(d) for d in rep.get("PING_OUT", [])]
# The relay's own hop stamp is a clock reading (steady live, log time in lockstep): compare the rest.
key = lambda m: (m.utime, m.seq, m.hop, m.hop_utime[0])
check([key(m) for m in live] == [key(m) for m in again], "relay output re-created in lockstep matches the live one")
sys.exit(0 if ok else 1)
PY
