#!/usr/bin/env bash
# CPU of `maploc view` while the KITTI chain runs in real time: inside a private network
# namespace, `maploc run --config config/pathmap.yaml --replay S07 --param
# bus.url=udpm://...` plays the scenario at speed 1 while `maploc view --url udpm://...` watches
# the bus with one page open in headless Chromium (so frames are really built and sent).
# CPU = (utime + stime) / wall over the chain's run, from /proc/PID/stat; 100 % = one core.
# usage: tools/view/bench_view_cpu.sh [MAPLOC_BIN] [SCENARIO_LOG]   (run from the project root)
#   default SCENARIO_LOG out/s07.lcm, generated from ../shared/data when missing.
#   MAPLOC_VIEW_CHAIN=stereo: instead, the stereo car's chain with its images on the bus: camera
#   (the bundled KITTI 06 frames, looped, 10 Hz) -> vo -> mcl -> graph, live for 60 s, so the
#   view's socket also receives the ~0.9 MB stereo frames it does not draw.
# Prints a table and a last line `RESULT {json}`.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
bin=${1:-$root/build/bin/maploc}
scenario=${2:-out/s07.lcm}
if [ "${MAPLOC_IN_NETNS:-}" != 1 ]; then
  if ! unshare --net true 2>/dev/null; then
    echo "error: cannot create a network namespace (needs root or unprivileged user namespaces)" >&2
    exit 1
  fi
  exec unshare --net env MAPLOC_IN_NETNS=1 MAPLOC_VIEW_CHAIN="${MAPLOC_VIEW_CHAIN:-}" bash "$0" "$bin" "$scenario"
fi
chain=${MAPLOC_VIEW_CHAIN:-scenario}
command -v chromium >/dev/null || { echo "error: chromium is not installed (scripts/setup installs it)" >&2; exit 1; }
cd "$root"
osm=../shared/data/kitti_gps_osm_karlsruhe/osm/kitti_07.osm
[ "$chain" = stereo ] && osm=data/kitti_06/kitti_06.osm
if [ ! -f "$osm" ]; then
  echo "error: $osm not found: this benchmark needs the KITTI/OSM data in ../shared/data (see README)" >&2
  exit 1
fi
if [ "$chain" = scenario ] && [ ! -f "$scenario" ]; then
  mkdir -p "$(dirname "$scenario")"
  "$bin" scenario --seq 07 --features data/sim_features/07.csv --out "$scenario"
fi
ip link set lo up
ip link set lo multicast on
ip route add 224.0.0.0/4 dev lo
# PARTICLES are ~20 kB (fragmented datagrams): raise the namespace's receive buffers as
# tests/multiprocess_udpm.sh does, so the count of POSE_MCL seen measures the view, not the kernel.
sysctl -q -w net.core.rmem_max=33554432 net.core.rmem_default=33554432 2>/dev/null ||
  echo "note: cannot raise net.core.rmem_* in this namespace; messages may be lost"
url="udpm://239.255.76.67:7667?ttl=0&recv_buf_size=33554432"
work=$(mktemp -d)
pids=()
cleanup() { for p in "${pids[@]+"${pids[@]}"}"; do kill "$p" 2>/dev/null || true; done; rm -rf "$work"; }
trap cleanup EXIT

ticks() { awk '{print $14 + $15}' "/proc/$1/stat" 2>/dev/null || echo -1; }  # utime + stime [clock ticks]
hz=$(getconf CLK_TCK)

"$bin" view --url "$url" --map "$osm" --port 0 > "$work/view.out" 2>&1 &
view=$!; pids+=($view)
port=""
for _ in $(seq 1 100); do
  port=$(sed -n 's|.*serving http://127.0.0.1:\([0-9]*\)/.*|\1|p' "$work/view.out"); [ -n "$port" ] && break; sleep 0.1
done
[ -n "$port" ] || { echo "error: maploc view did not start"; cat "$work/view.out"; exit 1; }
python3 "$root/tests/view_browser.py" "http://127.0.0.1:$port/" --min-poses 100000000 --timeout 400 \
  > "$work/browser.out" 2>&1 &
browser=$!; pids+=($browser)
for _ in $(seq 1 600); do
  python3 - "$port" <<'PY' && break
import json, sys, urllib.request
s = json.load(urllib.request.urlopen(f"http://127.0.0.1:{sys.argv[1]}/api/status", timeout=2))
sys.exit(0 if s["clients"] >= 1 else 1)
PY
  sleep 0.1
done

v0=$(ticks "$view"); t0=$(date +%s.%N)
if [ "$chain" = stereo ]; then
  label="maploc run (KITTI 06 stereo, live)"
  cat > "$work/chain.yaml" <<EOF
bus: {url: "$url"}
modules:
  camera: {kitti: data/kitti_06, rate_hz: 10, loop: true, stamp: clock}
  vo: {calib: data/kitti_06/calib.txt}
  mcl: {osm: data/kitti_06/kitti_06.osm, filter: road, phase_ms: 50}
  graph: {optimize_hz: 2}
EOF
  "$bin" run --config "$work/chain.yaml" --duration 60 --no-progress --quiet > "$work/run.out" 2>&1 &
else
  label="maploc run (KITTI 07 chain, 1x)"
  "$bin" run --config config/pathmap.yaml --param "bus.url=$url" --replay "$scenario" --no-progress \
    --quiet > "$work/run.out" 2>&1 &
fi
run=$!; pids+=($run)
r_last=0
while kill -0 "$run" 2>/dev/null; do
  r=$(ticks "$run"); [ "$r" -ge 0 ] && r_last=$r
  sleep 0.5
done
wait "$run" || { echo "error: maploc run failed"; cat "$work/run.out"; exit 1; }
v1=$(ticks "$view"); t1=$(date +%s.%N)
status=$(python3 -c "import urllib.request,sys; print(urllib.request.urlopen('http://127.0.0.1:$port/api/status').read().decode())")
rss_kb=$(awk '/VmHWM/ {print $2}' "/proc/$view/status")

python3 - "$v0" "$v1" "$t0" "$t1" "$r_last" "$hz" "$rss_kb" "$status" "$label" "$chain" <<'PY'
import json, sys
v0, v1, t0, t1, r, hz, rss = (float(x) for x in sys.argv[1:8])
status = json.loads(sys.argv[8])
label, chain = sys.argv[9], sys.argv[10]
wall = t1 - t0
view_pct = (v1 - v0) / hz / wall * 100
chain_pct = r / hz / wall * 100
print(f"{'process':<34} {'CPU s':>8} {'CPU %':>8}")
print(f"{'maploc view (+1 page, 10 Hz)':<34} {(v1 - v0) / hz:8.2f} {view_pct:8.1f}")
print(f"{label:<34} {r / hz:8.2f} {chain_pct:8.1f}")
print(f"wall {wall:.1f} s over udpm in a network namespace; view peak RSS {rss / 1024:.1f} MB; "
      f"POSE_MCL seen by the view {status['pose_mcl']}")
print("RESULT " + json.dumps({"bench": "view_cpu", "chain": chain, "wall_s": round(wall, 1), "view_cpu_pct": round(view_pct, 2),
                              "chain_cpu_pct": round(chain_pct, 1), "view_rss_mb": round(rss / 1024, 1),
                              "pose_mcl_seen": status["pose_mcl"]}))
PY
