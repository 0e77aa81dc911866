#!/usr/bin/env bash
# `maploc view` in headless Chromium, on the bundled KITTI 06 micro drive (data/kitti_06):
#   maploc scenario (40 frames, simulated sensors from the real poses, GPS and OSM)
#   -> the localisation chain (mcl, landmarks, graph)
#   log:  the chain in lockstep, recorded; `maploc view --log` plays the recording
#   udpm: inside a private network namespace, `maploc view --url udpm://...?ttl=0` watches a
#         `maploc run --replay` at speed 1, another process on the bus
# The page must count pose updates itself (#pose-updates, read over the DevTools protocol by
# view_browser.py), and a screenshot is saved in WORK_DIR.
# usage: view_browser.sh log|udpm MAPLOC_BIN SOURCE_DIR WORK_DIR
# Exit 77 (ctest: skipped) without Chromium, or (udpm) when no network namespace can be made.
set -euo pipefail
mode=$1 bin=$2 src=$3 work=$4
if ! command -v chromium >/dev/null 2>&1; then
  echo "SKIP: chromium is not installed (apt-get install chromium; scripts/setup installs it)"
  exit 77
fi
source "$(dirname "${BASH_SOURCE[0]}")/netns.sh"
[ "$mode" = udpm ] && maploc_enter_netns "$@"
rm -rf "$work" && mkdir -p "$work" && cd "$work"

# The layout `maploc scenario --data` reads, made of the bundled files.
d=data
mkdir -p $d/kitti_odometry_ground_truth/poses $d/kitti_odometry_ground_truth/times \
  $d/kitti_gps_osm_karlsruhe/gps_per_odometry_frame $d/kitti_gps_osm_karlsruhe/osm
ln -s "$src/data/kitti_06/poses.txt" $d/kitti_odometry_ground_truth/poses/06.txt
ln -s "$src/data/kitti_06/times.txt" $d/kitti_odometry_ground_truth/times/06.txt
ln -s "$src/data/kitti_06/gps.csv" $d/kitti_gps_osm_karlsruhe/gps_per_odometry_frame/06.csv
ln -s "$src/data/kitti_06/kitti_06.osm" $d/kitti_gps_osm_karlsruhe/osm/kitti_06.osm
"$bin" scenario --data $d --seq 06 --out s06.lcm

url="memq://"
if [ "$mode" = udpm ]; then
  maploc_netns_multicast
  url="udpm://239.255.76.67:7667?ttl=0"
fi
cat > chain.yaml <<YAML
bus: {url: "$url"}
modules:
  mcl: {osm: "$src/data/kitti_06/kitti_06.osm", filter: road}
  landmarks: {}
  graph: {optimize_hz: 2, osm: "$src/data/kitti_06/kitti_06.osm"}
YAML

pids=()
cleanup() { for p in "${pids[@]+"${pids[@]}"}"; do kill "$p" 2>/dev/null || true; done; }
trap cleanup EXIT

start_view() {  # start_view ARGS...: starts `maploc view`, sets $port
  "$bin" view --port 0 "$@" > view.out 2> view.err &
  pids+=($!)
  for _ in $(seq 1 100); do
    port=$(sed -n 's|.*serving http://127.0.0.1:\([0-9]*\)/.*|\1|p' view.out)
    [ -n "$port" ] && return 0
    sleep 0.1
  done
  echo "FAIL: maploc view did not start"; cat view.out view.err; exit 1
}

# 39 POSE_MCL at 10 Hz, frames to the page at 10 Hz: two poses can fall into one frame when the
# two clocks beat, so the page sees at least half of them.
min_poses=20
if [ "$mode" = log ]; then
  "$bin" run --config chain.yaml --replay s06.lcm --lockstep --no-progress --quiet --record run06.lcm
  start_view --log run06.lcm --map "$src/data/kitti_06/kitti_06.osm"
  cat view.out
  # The log starts playing when the page connects, so the page sees it from its start.
  python3 "$src/tests/view_browser.py" "http://127.0.0.1:$port/" --min-poses $min_poses --timeout 60 \
    --screenshot view_log.png
else
  start_view --url "$url" --map "$src/data/kitti_06/kitti_06.osm"
  cat view.out
  python3 "$src/tests/view_browser.py" "http://127.0.0.1:$port/" --min-poses $min_poses --timeout 90 \
    --min-health 1 --screenshot view_udpm.png &
  browser=$!
  # The chain starts once the page is connected (its stream counts as a client).
  for _ in $(seq 1 600); do
    python3 - "$port" <<'PY' && break
import json, sys, urllib.request
s = json.load(urllib.request.urlopen(f"http://127.0.0.1:{sys.argv[1]}/api/status", timeout=2))
sys.exit(0 if s["clients"] >= 1 else 1)
PY
    sleep 0.1
  done
  "$bin" run --config chain.yaml --replay s06.lcm --no-progress --quiet
  wait "$browser"
fi
